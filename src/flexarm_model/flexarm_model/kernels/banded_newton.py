"""The Newton matrices of RADAU5 on the banded path (:func:`.banded_radau5.radau5_banded`):
the dense path's forward-difference Jacobian, condensed
LU and solve (:func:`.radau5._radau_jacobian`, ``_radau_factor``, ``_radau_solve``) in
the banded augmented form of :mod:`.banded_eom`.

(mu I - J) on y = [q, q_dot] reduces to (mu^2 Mbar + mu Cbar + Kbar) dq = r, the Schur
complement of the augmented matrix with M_x -> mu^2 M_x + A_eps^T (mu C + K) A_eps (Kbar,
Cbar: the elastic stiffness and damping; the geometric and convective terms are left out
of the iteration matrix, which changes the convergence rate of the simplified Newton
iteration, not its solution). Its "Jacobian" is the element blocks at a state (one
right-hand side), so RADAU5's ``njev`` counts those.
"""
import numpy as np

from .banded_eom import _add_constraints, _add_elastic, _add_mass_pattern
from .banded_lu import band_factor, band_ldl, band_solve
from .codes import kernel
from .structs import BandedModel, BandedPlant


@kernel
def banded_newton_storage(plant):
    """The Jacobian's data Jb and the real and complex banded LU storage and pivots of the
    Newton matrices: (Jb, Sr, Sc, pr, pc). Jb = (DB, MB, Mb, Cb, Kb): the deformation and
    mass-coordinate Jacobian blocks at the Jacobian's state and, in the band storage of the
    augmented matrix, its mass-and-constraint part Mb = [[M_x, -A_k^T], [A_k, 0]] and the
    elastic parts Cb = A_e^T C A_e and Kb = A_e^T K A_e (:func:`banded_keep_blocks`)."""
    bm = BandedModel(*BandedPlant(*plant).model)
    kg, n_g = bm.kg, bm.n_g
    Jb = (bm.DB.copy(), bm.MB.copy(), np.zeros((n_g, 3 * kg + 1)), np.zeros((n_g, 3 * kg + 1)),
          np.zeros((n_g, 3 * kg + 1)))
    Sr = np.empty((n_g, 3 * kg + 1))
    Sc = np.empty((n_g, 3 * kg + 1), dtype=np.complex128)
    pr = np.empty(n_g, dtype=np.int64)
    pc = np.empty(n_g, dtype=np.int64)
    return Jb, Sr, Sc, pr, pc


@kernel
def banded_keep_blocks(Jb, plant):
    """Copy the element blocks of the last plant evaluation (the model's scratch DB, MB)
    into Jb and assemble from them the bands Mb, Cb, Kb (:func:`banded_newton_storage`):
    the data of the Newton matrices at that state. Every factorization of a Jacobian (one
    per step size) then only combines the three bands."""
    bm = BandedModel(*BandedPlant(*plant).model)
    Jb[0][:, :, :] = bm.DB
    Jb[1][:, :, :] = bm.MB
    DB, MB, Mb, Cb, Kb = Jb
    Mb[:, :] = 0.0
    _add_mass_pattern(Mb, 1.0, MB, bm.mpat, False)
    _add_constraints(Mb, bm.kg, DB, bm.tab, bm.def_el, bm.def_loc, bm.sel, bm.gcon, bm.gx)
    Cb[:, :] = 0.0
    _add_elastic(Cb, bm.kg, bm.cidx, bm.cval, 1.0, DB, bm.tab, bm.def_el, bm.def_loc, bm.sel,
                 bm.eps_sel, bm.gx)
    Kb[:, :] = 0.0
    _add_elastic(Kb, bm.kg, bm.kidx, bm.kval, 1.0, DB, bm.tab, bm.def_el, bm.def_loc, bm.sel,
                 bm.eps_sel, bm.gx)


@kernel
def banded_factor(Jb, mu, S, piv, plant):
    """Banded LU of the augmented Newton matrix [[M_x + A_e^T (C / mu + K / mu^2) A_e,
    -A_k^T], [A_k, 0]] (mu real or complex; the first block row of mu^2 M_x + ... divided by
    mu^2, which keeps the constraint rows on the scale of the mass, as in the evaluation)
    as Mb + Cb / mu + Kb / mu^2 from the bands of Jb (:func:`banded_keep_blocks`); False if
    singular.

    A symmetric matrix (``sym`` of :class:`.structs.BandedModel`: no constraint rows, K and
    C symmetric) is factored from its lower band by :func:`.banded_lu.band_ldl` (no
    pivoting: a quarter of the LU's work, half of its solve), marked by piv[0] = -1 for
    :func:`.banded_lu.band_solve`; should its pivot test fail, by the LU."""
    bm = BandedModel(*BandedPlant(*plant).model)
    Mb, Cb, Kb = Jb[2], Jb[3], Jb[4]
    a = 1.0 / mu
    b = a * a
    kg = bm.kg
    if bm.sym and S.shape[0] > 0:
        for i in range(S.shape[0]):
            for d in range(kg + 1):
                S[i, d] = Mb[i, d] + a * Cb[i, d] + b * Kb[i, d]
        if band_ldl(S, kg):
            piv[0] = -1
            return True
    for i in range(S.shape[0]):
        for d in range(S.shape[1]):
            S[i, d] = Mb[i, d] + a * Cb[i, d] + b * Kb[i, d]
    return band_factor(S, kg, kg, piv)


@kernel
def banded_solve(S, piv, Jb, mu, free_q, plant, r):
    """Solve (mu I - J) x = r, r = [r_1; r_2] (2 n_q,) overwritten, with J = [[0, P], [-Mbar^-1
    Kbar, -Mbar^-1 Cbar]]: x_2 = r_2 / mu - (mu^2 Mbar + mu Cbar + Kbar)^-1 (Cbar r_2 +
    Kbar (r_2 / mu + r_1)) (the Schur complement solved by the augmented matrix of
    :func:`banded_factor`), x_1 = (r_1 + P x_2) / mu."""
    bm = BandedModel(*BandedPlant(*plant).model)
    tab, sel, n_o, kidx, kval, cidx, cval, n_m, idx_d = (bm.tab, bm.sel, bm.n_o, bm.kidx,
                                                          bm.kval, bm.cidx, bm.cval, bm.n_m,
                                                          bm.idx_d)
    def_el, def_loc, gx, kg = bm.def_el, bm.def_loc, bm.gx, bm.kg
    cols, ncols = tab[1], tab[2]
    DB = Jb[0]
    nq = free_q.shape[0]
    imu = 1.0 / mu
    imu2 = imu * imu
    x2 = np.empty_like(r[:nq])
    for i in range(nq):
        x2[i] = r[nq + i] * imu
    g = np.zeros_like(x2)
    for t in range(kval.shape[0]):
        a, b = kidx[t, 0], kidx[t, 1]
        g[n_m + a] += kval[t] * (x2[n_m + b] + r[n_m + b])
    for t in range(cval.shape[0]):
        a, b = cidx[t, 0], cidx[t, 1]
        g[n_m + a] += cval[t] * r[nq + n_m + b]
    rhs = np.zeros_like(S[:, 0])
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        v = g[iq] * imu2
        if v != 0.0:
            for j in range(ncols[k]):
                p = gx[cols[k, j]]
                if p >= 0:
                    rhs[p] += DB[k, i, j] * v
    band_solve(S, kg, kg, piv, rhs)
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        acc = rhs[0] * 0.0
        for j in range(ncols[k]):
            p = gx[cols[k, j]]
            if p >= 0:
                acc += DB[k, i, j] * rhs[p]
        x2[iq] -= acc
    for i in range(nq):
        r[nq + i] = x2[i]
        if free_q[i]:
            r[i] = (r[i] + x2[i]) * imu
        else:
            r[i] = r[i] * imu
