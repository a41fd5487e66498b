"""Evaluation of all elements of a table and scatter into the global arrays.

The entry points of :class:`flexarm_model.compiled.CompiledElements` and KIN:
:func:`evaluate_values` (e), :func:`evaluate_jacobian` (e, D_x), :func:`evaluate_curvature`
((D^2 e) a) a) and :func:`evaluate_all` (all three, deformations or mass coordinates).
"""
import numpy as np

from .codes import kernel
from .element_formulas import _c_element, _j_element, _m_element, _v_element
from .jet_elements import _e_element, _e_mass
from .jet_rows import W


@kernel
def evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_D):
    """e = D(x) and D_x of every deformation element (KIN's Newton matrix and DF).

    out_D (n_e, n_x) must be zero outside the elements' columns (it is only written there).
    """
    S = np.empty((40, W))
    V = np.empty((6, 3))
    G = np.empty((6, 3, 4))
    E = np.empty((3, 3))
    g = np.empty((6, 14))
    ev = np.empty(6)
    xe = np.empty(14)
    ae = np.zeros(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        nr = _j_element(V, G, E, g, types[k], xe, dim, par, bases, k, ev)
        if nr >= 0:
            for i in range(nr):
                out_v[r0 + i] = ev[i]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = g[i, j]
        else:
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], True)
            for i in range(nrows[k]):
                out_v[r0 + i] = S[o + i, 0]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = S[o + i, 3 + j]


@kernel
def evaluate_curvature(x, a, dim, types, cols, ncols, rows, nrows, par, bases, out_s):
    """((D^2 D) a) a of every deformation element at x (KIN's convective term, eq. 8)."""
    S = np.empty((40, W))
    V = np.empty((6, 3))
    Dd = np.empty((6, 3))
    Cc = np.empty((6, 3))
    xe = np.empty(14)
    ae = np.empty(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        r0 = rows[k]
        if not _c_element(V, Dd, Cc, types[k], xe, ae, dim, par, bases, k, out_s, r0):
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], False)
            for i in range(nrows[k]):
                out_s[r0 + i] = S[o + i, 2]


@kernel
def evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v):
    """e = D(x) of every deformation element (no derivatives)."""
    S = np.empty((40, W))
    V = np.empty((6, 3))
    xe = np.empty(14)
    ae = np.zeros(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        if not _v_element(V, types[k], xe, dim, par, bases, k, out_v, r0):
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], False)
            for i in range(nrows[k]):
                out_v[r0 + i] = S[o + i, 0]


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
    S = np.empty((40, W))
    xe = np.empty(14)
    ae = np.empty(14)
    mv = np.empty(24)
    mg = np.empty((24, 14))
    ms = np.empty(24)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        if mass and _m_element(types[k], xe, ae, dim, par, bases, k, nrows[k], nc, mv, mg, ms):
            r0 = rows[k]
            for i in range(nrows[k]):
                out_v[r0 + i] = mv[i]
                out_s[r0 + i] = ms[i]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = mg[i, j]
            continue
        if mass:
            o = _e_mass(S, types[k], xe, ae, dim, par[k], bases[k])
        else:
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], True)
        r0 = rows[k]
        for i in range(nrows[k]):
            out_v[r0 + i] = S[o + i, 0]
            out_s[r0 + i] = S[o + i, 2]
            for j in range(nc):
                out_D[r0 + i, cols[k, j]] = S[o + i, 3 + j]
