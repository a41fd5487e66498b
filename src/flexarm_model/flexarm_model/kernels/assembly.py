"""Evaluation of all elements of a table and scatter into the global arrays.

The entry points of :class:`flexarm_model.compiled.CompiledElements` and KIN:
:func:`evaluate_values` (e), :func:`evaluate_jacobian` (e, D_x), :func:`evaluate_curvature`
((D^2 e) a) a) and :func:`evaluate_all` (all three, deformations or mass coordinates).
"""
import numpy as np

from .codes import kernel
from .element_kernels import (MAX_COORDS, MAX_DIRECTORS, MAX_ROWS, element_all,
                              element_curvature, element_jacobian, element_values, mass_all)


@kernel
def evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_D):
    """e = D(x) and D_x of every deformation element (KIN's Newton matrix and DF).

    out_D (n_e, n_x) must be zero outside the elements' columns (it is only written there).
    """
    g = np.empty((MAX_ROWS, MAX_COORDS))
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        element_jacobian(types[k], dim, xe, par, bases, k, out_v, r0, g, Q)
        for i in range(nrows[k]):
            for j in range(nc):
                out_D[r0 + i, cols[k, j]] = g[i, j]


@kernel
def evaluate_curvature(x, a, dim, types, cols, ncols, rows, nrows, par, bases, out_s):
    """((D^2 D) a) a of every deformation element at x (KIN's convective term, eq. 8)."""
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    ae = np.empty(MAX_COORDS)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        element_curvature(types[k], dim, xe, ae, par, bases, k, out_s, rows[k], Q)


@kernel
def evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v):
    """e = D(x) of every deformation element (no derivatives)."""
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        element_values(types[k], dim, xe, par, bases, k, out_v, rows[k], Q)


@kernel
def evaluate_all(x, a, dim, types, cols, ncols, rows, nrows, par, bases, mass, out_v, out_D, out_s):
    """Evaluate every element at x along direction a; scatter into global arrays.

    Parameters
    ----------
    x, a : (n_x,) coordinates and direction (x_dot)
    types, cols (n_el, 14), ncols, rows (start of the element's outputs), nrows
    par (n_el, 4), bases (n_el, 6, 3, 4, 4)
    mass : bool, evaluate mass coordinates instead of deformations
    out_v (n_out,), out_D (n_out, n_x) zeroed by the caller, out_s (n_out,)
    """
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    ae = np.empty(MAX_COORDS)
    g = np.empty((MAX_ROWS, MAX_COORDS))
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        r0 = rows[k]
        if mass:
            mass_all(types[k], dim, xe, ae, par, bases, k, out_v, r0, g, out_s, Q)
        else:
            element_all(types[k], dim, xe, ae, par, bases, k, out_v, r0, g, out_s, Q)
        for i in range(nrows[k]):
            for j in range(nc):
                out_D[r0 + i, cols[k, j]] = g[i, j]
