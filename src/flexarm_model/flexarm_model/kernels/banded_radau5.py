"""Compiled RADAU5 over a whole run of the plant on the banded path (:mod:`.banded_eom`).

:func:`radau5_banded` is :func:`.radau5.radau5_plant`'s source compiled with the banded
plant's right-hand side, Newton matrices and error norm (:func:`.codes.specialize`): the
step control is written once, in :mod:`.radau5`.
"""
import numpy as np

from .banded_eom import banded_plant_rhs
from .banded_lu import band_solve_many
from .banded_newton import banded_factor, banded_keep_blocks, banded_newton_storage, banded_solve
from .codes import kernel, specialize
from .structs import BandedModel, BandedPlant
from .radau5 import _radau_f, _radau_initial_step, _radau_rms, _newton_norm, radau5_plant


#: :func:`.radau5._radau_f` on the banded plant: banded_plant_rhs with continuation from the
#: last successful call (status, f, evaluations)
_banded_f = specialize(_radau_f, "_banded_f", plant_rhs=banded_plant_rhs)

#: :func:`.radau5._radau_initial_step` on the banded plant
_banded_initial_step = specialize(_radau_initial_step, "_banded_initial_step",
                                  plant_rhs=banded_plant_rhs)


@kernel
def banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, plant):
    """The element blocks (Jacobian blocks of the deformations and mass coordinates) at
    (t, y) into Jb: the data of the Newton matrices. Returns (status, evaluations)."""
    st, f, ne = _banded_f(t, y, t_ok, y_ok, u, ws, plant)
    if st != 0:
        return st, ne
    banded_keep_blocks(Jb, plant)
    return 0, ne


@kernel
def _dx_fill(X, col, v, off, n_q, fac, arow_sel, n_o):
    """Column ``col`` of X (n_sel, m) = [0; fac v[off:off + n_q]] in A's row order (the
    right-hand side of DF dq = A^-1 [0; dq], eq. 6-7; zero on the rigid rows 0..n_o-1)."""
    for i in range(n_o):
        X[arow_sel[i], col] = 0.0
    for i in range(n_q):
        X[arow_sel[n_o + i], col] = fac * v[off + i]


@kernel
def _dx_sumsq(X, scale_x, pos_a, AB, apiv, kla, kua, ablk):
    """Sum over the columns of X (filled by :func:`_dx_fill`) and the positions norm's
    nodal coordinates of ((A^-1 X)_k / scale_x_k)^2, the columns solved at once by the
    banded LU of A in the KIN workspace (:func:`.banded_lu.band_solve_many`)."""
    band_solve_many(AB, kla, kua, apiv, ablk, X)
    total = 0.0
    for c in range(X.shape[1]):
        acc = 0.0
        for k in range(pos_a.shape[0]):
            z = X[pos_a[k], c] / scale_x[k]
            acc += z * z
        total += acc
    return total


@kernel
def _pos_norm(err, nq, h, m_pos, scale_x, pos_a, X2, AB, apiv, bm):
    """The positions norm of a local error estimate err = [dq, dq_dot] (:func:`_dx_sumsq`;
    X2: scratch (n_sel, 2))."""
    _dx_fill(X2, 0, err, 0, nq, 1.0, bm.arow_sel, bm.n_o)
    _dx_fill(X2, 1, err, nq, nq, h, bm.arow_sel, bm.n_o)
    return np.sqrt(_dx_sumsq(X2, scale_x, pos_a, AB, apiv, bm.kla, bm.kua, bm.ablk)
                   / (2 * m_pos))


@kernel
def _scale_x(x_start, x_now, pos_x, atol_x, rtol, scale_x):
    """atol_x + rtol max(|x|, |x_now|) on the positions norm's nodal coordinates."""
    for k in range(pos_x.shape[0]):
        j = pos_x[k]
        scale_x[k] = atol_x + rtol * max(abs(x_start[j]), abs(x_now[j]))

# ---------------------------------------------------------------- the hooks of radau5_plant
@kernel(inline=True)
def _banded_storage(n, plant):
    """The banded Newton matrices' storage (:func:`.banded_newton.banded_newton_storage`);
    no MJ (the banded path has no Jacobian refresh)."""
    J, Sr, Sc, pr, pc = banded_newton_storage(plant)
    return J, Sr, Sc, pr, pc, np.zeros((0, n))


@kernel(inline=True)
def _banded_radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, MJ, ws, plant):
    """:func:`banded_jacobian` as radau5_plant's Jacobian: (status, evaluations, False: no
    MJ for a refresh)."""
    st, ne = banded_jacobian(t, y, t_ok, y_ok, u, J, ws, plant)
    return st, ne, False


@kernel(inline=True)
def _no_refresh(t, y, frozen, J, MJ, ws, plant):
    """The banded path carries no Jacobian to a new configuration (never called: its
    Jacobian reports no MJ)."""
    return False


@kernel(inline=True)
def _banded_factor(J, mu, free_q, S, piv, plant):
    """:func:`.banded_newton.banded_factor` as radau5_plant's factorization."""
    return banded_factor(J, mu, S, piv, plant)


@kernel(inline=True)
def _positions_data(y, ws, plant, norm):
    """The positions norm's data (``norm`` = (pos_x, pos_a, atol_x); pos_x empty: the
    state norm): its coordinates and tolerance, the scale, the KIN positions at the step's
    start, and the scratch of :func:`_dx_sumsq` (the Newton increments' six columns and the
    error estimate's two)."""
    pos_x, pos_a, atol_x = norm
    bm = BandedModel(*BandedPlant(*plant).model)
    m_pos = pos_x.shape[0]
    n_sel = bm.arow_sel.shape[0]
    return (m_pos, pos_x, pos_a, atol_x, np.empty(m_pos), ws[0].copy(), np.zeros((n_sel, 6)),
            np.zeros((n_sel, 2)), bm)


@kernel(inline=True)
def _positions_step(nw, ws, rtol):
    """The positions norm's scale at the start of a step (from the KIN positions there)."""
    m_pos, pos_x, pos_a, atol_x, scale_x, x_start = nw[0], nw[1], nw[2], nw[3], nw[4], nw[5]
    if m_pos > 0:
        _scale_x(x_start, x_start, pos_x, atol_x, rtol, scale_x)


@kernel(inline=True)
def _positions_accept(nw, ws):
    """After an accepted step: its KIN positions (ws, the evaluation at y_new) start the next."""
    nw[5][:] = ws[0]


@kernel(inline=True)
def _positions_newton_norm(g1, gc, scale, h, nw, ws):
    """The positions norm of a Newton increment (g1 real, gc the complex pair), both parts
    of each (:func:`_dx_sumsq`); the state norm when the positions norm is off."""
    m_pos, pos_a, scale_x, X6, bm = nw[0], nw[2], nw[4], nw[6], nw[8]
    if m_pos == 0:
        return _newton_norm(g1, gc, scale, h, nw, ws)
    n = g1.shape[0]
    nq = n // 2
    arow_sel, n_o = bm.arow_sel, bm.n_o
    _dx_fill(X6, 0, g1, 0, nq, 1.0, arow_sel, n_o)
    _dx_fill(X6, 1, g1, nq, nq, h, arow_sel, n_o)
    for i in range(n_o):
        for c in range(2, 6):
            X6[arow_sel[i], c] = 0.0
    for i in range(nq):
        r = arow_sel[n_o + i]
        X6[r, 2] = gc[i].real
        X6[r, 3] = h * gc[nq + i].real
        X6[r, 4] = gc[i].imag
        X6[r, 5] = h * gc[nq + i].imag
    return np.sqrt(_dx_sumsq(X6, scale_x, pos_a, ws[3], ws[4], bm.kla, bm.kua, bm.ablk)
                   / (6 * m_pos))


@kernel(inline=True)
def _positions_error_norm(err, scale, h, nw, ws, rtol, rescale):
    """The positions norm of the local error estimate (``rescale``: its scale from the
    step's start and the KIN positions now, at the end of the step); the state norm when
    the positions norm is off."""
    m_pos, pos_x, pos_a, atol_x, scale_x, x_start = nw[0], nw[1], nw[2], nw[3], nw[4], nw[5]
    X2, bm = nw[7], nw[8]
    if m_pos == 0:
        return _radau_rms(err, scale)
    if rescale:
        _scale_x(x_start, ws[0], pos_x, atol_x, rtol, scale_x)
    return _pos_norm(err, err.shape[0] // 2, h, m_pos, scale_x, pos_a, X2, ws[3], ws[4], bm)


_DOC = """RADAU5 of :func:`.radau5.radau5_plant` on the banded path: d/dt y =
    :func:`.banded_eom.banded_plant_rhs`, the Newton systems by the banded augmented matrix
    (:mod:`.banded_newton`), the same source and step control (:func:`.codes.specialize`).

    The arguments and results are radau5_plant's, with

    ws : BandedWorkspace
        The banded KIN workspace (:class:`.structs.BandedWorkspace`, updated in place).
    plant : BandedPlant
        The plant's data (:class:`.structs.BandedPlant`, built by
        :class:`flexarm_model.sparse.SparsePath`). Its "Jacobian" is the element blocks at
        a state (one right-hand side, :func:`banded_jacobian`), so ``njev`` counts those;
        there is no Jacobian refresh (``thet_refresh`` has no effect).
    norm : tuple (pos_x, pos_a, atol_x)
        The positions norm (pos_x.shape[0] = m > 0; m = 0: the state norm): the point
        nodes' free coordinates x_k (m) it measures, their columns in A, and its absolute
        tolerance atol_x (m). The local error estimate and the Newton increments are
        measured by the node displacements they cause, dx = DF dq of the q part and
        h DF dq_dot of the rate part (the displacement a rate error makes over the step):
        RMS of dx_k / (atol_x + rtol max(|x_k|, |x_k,new|)) over both parts. A finely
        meshed beam's deformations weight its mesh modes about like its lowest ones; its
        node displacements weight each mode by the displacement it makes, so modes below
        the tolerance are left to the method's damping (docs/formulation.md, the error
        norm).
    """

#: RADAU5 over a whole run of the banded plant (see ``_DOC``)
radau5_banded = specialize(
    radau5_plant, "radau5_banded", doc=_DOC, plant_rhs=banded_plant_rhs, _radau_f=_banded_f,
    _radau_initial_step=_banded_initial_step, _radau_jacobian=_banded_radau_jacobian,
    _radau_refresh=_no_refresh, _newton_storage=_banded_storage, _newton_factor=_banded_factor,
    _newton_solve=banded_solve, _norm_data=_positions_data, _norm_step=_positions_step,
    _norm_accept=_positions_accept, _newton_norm=_positions_newton_norm,
    _error_norm=_positions_error_norm)
