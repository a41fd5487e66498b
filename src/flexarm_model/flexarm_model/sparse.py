"""The banded structure of a mechanism for :mod:`flexarm_model.kernels.banded_eom`.

:class:`SparseStructure` numbers the free nodal coordinates x^c and the constraint rows
(rigid deformations, prescribed actuators) of the augmented system of eq. 13 in nodal
coordinates by reverse Cuthill-McKee (``scipy.sparse.csgraph``) on its structural pattern
(every output of an element may depend on every coordinate of the element), so that the
matrix is banded with the smallest half-bandwidth that ordering finds; the same for A =
D^(o,m,eps)_x^c of KIN (rows and columns ordered together on the bipartite graph).
:func:`use_sparse` decides between this path and the dense one.
"""
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .kernels import PLANT_SLOW, BandedModel, BandedPlant, BandedScratch, BandedWorkspace, plain

#: the banded path is chosen (``structure="auto"``) from this many generalized coordinates on,
#: when its bandwidths are small; below, the dense path is as fast or faster
#: (bench/bench_scaling.py: the planar cantilever's right-hand side costs the same on both at
#: N = 4 elements, n_q = 12, and is 15 % cheaper banded at N = 8, n_q = 24)
AUTO_MIN_NQ = 20


def _rcm(n, rows, cols):
    """Reverse Cuthill-McKee order of the symmetric pattern (rows, cols) on n nodes."""
    r = np.concatenate((rows, cols, np.arange(n)))
    c = np.concatenate((cols, rows, np.arange(n)))
    P = coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)).tocsr()
    return np.asarray(reverse_cuthill_mckee(P, symmetric_mode=True), dtype=np.int64)


def _mass_pattern(m, mtab, M_wb, MB, gx, kg, samples=3, seed=20261220):
    """The nodal mass matrix M_x = W_x^T M_w W_x as precomputed products
    (:class:`flexarm_model.kernels.MassPattern`).

    The entries of the mass elements' Jacobian blocks W that can be nonzero are those
    nonzero at any of ``samples`` random configurations and rates near x0 (the blocks are
    analytic in x: an entry that is not identically zero vanishes at a random point with
    probability zero); every product of two of them with a nonzero M_w entry is a term,
    those on or below the diagonal of the augmented matrix first."""
    from .kernels import MassPattern, mass_blocks
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mtab
    rng = np.random.default_rng(seed)
    nz = np.zeros(MB.shape, dtype=bool)
    B = np.zeros_like(MB)
    v, s = np.empty(n_w), np.empty(n_w)
    x0 = np.asarray(m.x0, float)
    for _ in range(samples):
        x = x0 + 0.3 * rng.standard_normal(x0.shape)
        mass_blocks(x, rng.standard_normal(x0.shape), m.dim, mtypes, mcols, mncols, mrows,
                    mnrows, mpar, mbases, v, B, s)
        nz |= B != 0.0
    n_el, R, C = MB.shape
    # the entries of W that can be nonzero, on coordinates of the augmented system (gx >= 0;
    # -1 marks the padding past an element's own columns): element by element, rows i, then
    # columns j (np.nonzero's C order)
    w = min(C, mcols.shape[1])
    used = np.arange(w)[None, :] < mncols[:, None]                     # (n_el, w)
    gxk = np.full((n_el, C), -1, dtype=np.asarray(gx).dtype)           # gx of each column
    gxk[:, :w][used] = gx[mcols[:, :w][used]]
    rows = np.arange(R)[None, :] < mnrows[:, None]                     # (n_el, R)
    ek, ei, ej = np.nonzero(nz & rows[:, :, None] & (gxk >= 0)[:, None, :])
    ep = gxk[ek, ej]
    n_k = np.bincount(ek, minlength=n_el)
    first = np.concatenate(([0], np.cumsum(n_k)))
    # every ordered pair (e1, e2) of one element's entries, e1 major, with M_w[i1, i2] != 0
    cnt = n_k[ek]
    e1 = np.repeat(np.arange(ek.size), cnt)
    e2 = first[ek[e1]] + np.arange(e1.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    k = ek[e1]
    mw = M_wb[k, ei[e1], ei[e2]]
    keep = mw != 0.0
    e1, e2, k, mw = e1[keep], e2[keep], k[keep], mw[keep]
    lo = ep[e2] <= ep[e1]
    # per element the terms on or below the diagonal first, each group in pair order
    order = np.argsort(2 * k + (~lo), kind="stable")
    e1, e2, k, mw, lo = e1[order], e2[order], k[order], mw[order], lo[order]
    i64 = np.int64
    fa = np.stack((((k * R + ei[e1]) * C + ej[e1]), ((k * R + ei[e2]) * C + ej[e2])), axis=1)
    at = np.stack((ep[e1], ep[e2] - ep[e1] + kg), axis=1)
    ptr = np.concatenate(([0], np.cumsum(np.bincount(k, minlength=n_el))))
    nlo = np.bincount(k[lo], minlength=n_el)
    wij = np.stack((ei, ej, ep), axis=1)
    return plain(MassPattern(ptr.astype(i64), nlo.astype(i64), fa.astype(i64).reshape(-1, 2),
                             mw.astype(float), at.astype(i64).reshape(-1, 2),
                             first.astype(i64), wij.astype(i64).reshape(-1, 3)))


def _matching(m, ctab, sel, c, n_sel, n_c):
    """Row of A matched to each column (c position): the maximum-product matching of |A| at
    the reference configuration x0 (the entries scaled by their column's largest, as MC64
    does), or None where A has no full matching there or is not square."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching
    from .kernels import evaluate_jacobian
    if n_sel != n_c or n_c == 0:
        return None
    types, cols, ncols, rows, nrows, par, bases, n_e = ctab
    e = np.empty(n_e)
    D = np.zeros((n_e, m.n_x))
    evaluate_jacobian(np.asarray(m.x0, float), m.dim, types, cols, ncols, rows, nrows, par,
                      bases, e, D)
    A = np.abs(D[np.ix_(sel, c)])
    if not np.all(np.isfinite(A)):
        return None
    colmax = A.max(axis=0)
    if not np.all(colmax > 0):
        return None
    i, j = np.nonzero(A)
    # weights >= 1 (a zero weight would be a missing edge): 1 + log(colmax_j / |a_ij|)
    W = csr_matrix((1.0 + np.log(colmax[j] / A[i, j]), (i, j)), shape=(n_sel, n_c))
    try:
        r, col = min_weight_full_bipartite_matching(W)
    except ValueError:
        return None
    row_of = np.empty(n_c, dtype=np.int64)
    row_of[col] = r
    return row_of


def _order_A(m, ctab, sel, c, n_sel, n_c, ar, ac):
    """Row and column positions of A (arow_sel, acol_c) for its banded LU.

    A row matched to each column (:func:`_matching`) shares that column's position, so the
    matched entries form the diagonal and the LU's partial pivoting keeps them (no row
    interchanges, no fill above the upper band) while the configuration stays near x0; the
    positions are the reverse Cuthill-McKee order of the pattern of A with its rows so
    permuted (symmetrized). Without a matching: RCM on the bipartite graph of rows and
    columns."""
    row_of = _matching(m, ctab, sel, c, n_sel, n_c)
    if row_of is not None:
        col_of = np.empty(n_sel, dtype=np.int64)
        col_of[row_of] = np.arange(n_c)
        order = _rcm(n_c, col_of[ar], ac)
        acol_c = np.empty(n_c, dtype=np.int64)
        acol_c[order] = np.arange(n_c)
        return acol_c[col_of], acol_c
    # A: RCM on the bipartite graph rows 0..n_sel-1, columns n_sel..n_sel+n_c-1
    order = _rcm(n_sel + n_c, ar, ac + n_sel)
    rank = np.empty(n_sel + n_c, dtype=np.int64)
    rank[order] = np.arange(n_sel + n_c)
    arow_sel = np.argsort(np.argsort(rank[:n_sel], kind="stable"), kind="stable")
    acol_c = np.argsort(np.argsort(rank[n_sel:], kind="stable"), kind="stable")
    return arow_sel, acol_c


def _block_ends(n, rows, cols):
    """The finest block lower triangular form of an n x n pattern (entries at rows, cols) in
    its given order: for each row the end (exclusive) of its diagonal block, the blocks
    being the contiguous ranges with no entry right of them (a split after row i where no
    row up to i has an entry past column i). A chain of beams gives one block per element
    (its node's coordinates); a closed loop, one block over the loop."""
    reach = np.arange(n, dtype=np.int64)
    np.maximum.at(reach, rows, cols)
    reach = np.maximum.accumulate(reach) if n else reach
    ends = np.flatnonzero(reach == np.arange(n)) + 1
    return np.repeat(ends, np.diff(np.r_[0, ends])).astype(np.int64)


class SparseStructure:
    """Orderings, bandwidths and index maps of the banded path for one mechanism and one
    set of prescribed actuators (q indices ``idx_p``; the others ``idx_d`` are force driven).

    Parameters
    ----------
    mech : Mechanism
        Finalized.
    ctab, mtab : tuple
        Deformation and mass tables (:attr:`flexarm_model.compiled.CompiledElements.table`).
    idx_d, idx_p : ndarray of int
    """

    def __init__(self, mech, ctab, mtab, idx_d, idx_p):
        m = mech
        types, cols, ncols, rows, nrows = ctab[:5]
        mtypes, mcols, mncols, mrows, mnrows = mtab[:5]
        sel, c = np.asarray(m.idx_sel, dtype=np.int64), np.asarray(m.idx_c, dtype=np.int64)
        n_sel, n_c, n_x, n_e = len(sel), len(c), m.n_x, m.n_e
        self.n_c = n_c
        # deformation d -> (table element, local row)
        def_el = -np.ones(n_e, dtype=np.int64)
        def_loc = -np.ones(n_e, dtype=np.int64)
        for k in range(len(types)):
            for i in range(nrows[k]):
                def_el[rows[k] + i] = k
                def_loc[rows[k] + i] = i
        sel_pos = -np.ones(n_e, dtype=np.int64)
        sel_pos[sel] = np.arange(n_sel)
        c_pos = -np.ones(n_x, dtype=np.int64)
        c_pos[c] = np.arange(n_c)
        # structural entries of A: (sel position, c position)
        ar, ac = [], []
        for k in range(len(types)):
            cc = c_pos[cols[k, :ncols[k]]]
            cc = cc[cc >= 0]
            for i in range(nrows[k]):
                p = sel_pos[rows[k] + i]
                if p >= 0:
                    ar.extend([p] * len(cc))
                    ac.extend(cc.tolist())
        ar, ac = np.array(ar, dtype=np.int64), np.array(ac, dtype=np.int64)
        arow_sel, acol_c = _order_A(m, ctab, sel, c, n_sel, n_c, ar, ac)
        if len(ar):
            dif = arow_sel[ar] - acol_c[ac]
            self.kla, self.kua = int(max(dif.max(), 0)), int(max(-dif.min(), 0))
        else:
            self.kla = self.kua = 0
        self.ablk = _block_ends(n_c, arow_sel[ar], acol_c[ac])
        arow = -np.ones(n_e, dtype=np.int64)
        arow[sel] = arow_sel
        acol = -np.ones(n_x, dtype=np.int64)
        acol[c] = acol_c
        # the augmented matrix: free coordinates 0..n_c-1, constrained rows after them
        idx_p = np.asarray(idx_p, dtype=np.int64)
        idx_d = np.asarray(idx_d, dtype=np.int64)
        con = np.concatenate((np.arange(m.n_o), m.n_o + idx_p)).astype(np.int64)
        n_g = n_c + len(con)
        con_of = -np.ones(n_sel, dtype=np.int64)
        con_of[con] = n_c + np.arange(len(con))
        gr, gc = [], []
        for k in range(len(mtypes)):
            cc = c_pos[mcols[k, :mncols[k]]]
            cc = cc[cc >= 0]
            gr.append(np.repeat(cc, len(cc)))
            gc.append(np.tile(cc, len(cc)))
        isc = con_of[ar] >= 0
        gr.append(ac[isc])
        gc.append(con_of[ar[isc]])
        # elastic coupling A_e^T (K, C) A_e of the Newton matrices
        eps_sel = (m.n_o + m.n_m + np.arange(m.n_eps)).astype(np.int64)
        KC = (m.K_eps != 0) | (m.C_eps != 0)
        ka, kb = np.nonzero(KC)
        el_cc = [c_pos[cols[k, :ncols[k]]] for k in range(len(types))]
        el_cc = [cc[cc >= 0] for cc in el_cc]
        pairs = set()
        for a, b in zip(ka, kb):
            e1, e2 = def_el[sel[eps_sel[a]]], def_el[sel[eps_sel[b]]]
            pairs.add((int(e1), int(e2)))
        for e1, e2 in pairs:
            gr.append(np.repeat(el_cc[e1], len(el_cc[e2])))
            gc.append(np.tile(el_cc[e2], len(el_cc[e1])))
        gr = np.concatenate(gr).astype(np.int64) if gr else np.zeros(0, dtype=np.int64)
        gc = np.concatenate(gc).astype(np.int64) if gc else np.zeros(0, dtype=np.int64)
        gorder = _rcm(n_g, gr, gc)
        grank = np.empty(n_g, dtype=np.int64)
        grank[gorder] = np.arange(n_g)
        self.kg = int(np.abs(grank[gr] - grank[gc]).max()) if len(gr) else 0
        gx = -np.ones(n_x, dtype=np.int64)
        gx[c] = grank[:n_c]
        gcon = -np.ones(n_sel, dtype=np.int64)
        gcon[con] = grank[con_of[con]]
        self.n_g = n_g
        # C order whatever the pattern (argwhere gives Fortran order for two or more
        # entries): a layout is part of a kernel's signature, and a model with damping
        # would otherwise compile the whole banded path again
        kidx = np.ascontiguousarray(np.argwhere(m.K_eps != 0).reshape(-1, 2), dtype=np.int64)
        kval = m.K_eps[kidx[:, 0], kidx[:, 1]].copy() if len(kidx) else np.zeros(0)
        cidx = np.ascontiguousarray(np.argwhere(m.C_eps != 0).reshape(-1, 2), dtype=np.int64)
        cval = m.C_eps[cidx[:, 0], cidx[:, 1]].copy() if len(cidx) else np.zeros(0)
        DB = np.zeros((len(types), max(int(nrows.max()) if len(types) else 1, 1), 14))
        MB = np.zeros((len(mtypes), max(int(mnrows.max()) if len(mtypes) else 1, 1), 14))
        # A's structural entries: flat positions in DB and in A's band storage
        aw = 2 * self.kla + self.kua + 1
        am = [((k * DB.shape[1] + i) * DB.shape[2] + j,
               arow[rows[k] + i] * aw + acol[cols[k, j]] - arow[rows[k] + i] + self.kla)
              for k in range(len(types)) for i in range(nrows[k]) if arow[rows[k] + i] >= 0
              for j in range(ncols[k]) if acol[cols[k, j]] >= 0]
        amap = np.array(am, dtype=np.int64).reshape(-1, 2)
        # M_w is block diagonal, one block per mass element (its own mass coordinates): the
        # kernels read the blocks, contiguous, not the (n_w, n_w) matrix (33 MB at N = 256)
        M_wb = np.zeros((len(mtypes), MB.shape[1], MB.shape[1]))
        for k in range(len(mtypes)):
            r0, nr = mrows[k], mnrows[k]
            M_wb[k, :nr, :nr] = m.M_w[r0:r0 + nr, r0:r0 + nr]
        #: the augmented matrix is symmetric (its Newton matrices factored by LDL^T)
        self.sym = bool(n_g == n_c and np.array_equal(m.K_eps, m.K_eps.T)
                        and np.array_equal(m.C_eps, m.C_eps.T)
                        and np.array_equal(M_wb, M_wb.transpose(0, 2, 1)))
        n_w = int(mtab[7])

        def constants():
            scr = BandedScratch(
                np.zeros(n_x), np.zeros(n_sel), np.zeros(n_sel), np.zeros(n_sel), np.zeros(n_x),
                np.zeros(n_e), np.zeros(n_e), np.zeros(n_w), np.zeros(n_w),
                np.zeros((n_g, self.kg + 1)), np.zeros((n_g, 3 * self.kg + 1)),
                np.zeros(n_g, dtype=np.int64), np.zeros(n_g), np.zeros(MB.shape[1]),
                np.zeros(m.n_q), np.zeros(m.n_q), np.zeros(m.n_q), np.zeros(m.n_q),
                np.zeros(m.n_m), np.zeros(len(idx_p)))
            return BandedModel(
                m.dim, plain(ctab), sel, c, m.n_o, None, None, None, plain(mtab), M_wb, m.f_w,
                m.f_x, kidx, kval, cidx, cval, m.n_m, idx_d, idx_p, self.kla, self.kua, self.ablk, acol,
                arow_sel, acol_c, amap, def_el, def_loc, gx, gcon, self.kg, n_g, eps_sel, DB,
                MB, _mass_pattern(m, mtab, M_wb, MB, gx, self.kg), self.sym, scr)

        # the constants (with the mass pattern, which runs the compiled mass_blocks) only when
        # the banded path is used: a dense model that is only asked use_sparse skips them
        self._constants = constants
        self.arow_sel, self.acol_c = arow_sel, acol_c

    @cached_property
    def constants(self):
        """:class:`flexarm_model.kernels.BandedModel` without KIN's settings (:meth:`with_kin`),
        built at the first use."""
        return self._constants()

    def with_kin(self, ang, tol, max_iter):
        """The constants with KIN's angular mask and Newton settings filled in, as the plain
        tuple the kernels take (:func:`flexarm_model.kernels.plain`)."""
        return plain(self.constants._replace(ang=ang, tol=float(tol), max_iter=int(max_iter)))

    def new_factors(self):
        """Band storage and pivots of A (the KIN factors of the banded path)."""
        return (np.zeros((self.n_c, 2 * self.kla + self.kua + 1)),
                np.zeros(self.n_c, dtype=np.int64))



def use_sparse(structure, n_q):
    """The automatic choice: the banded path for models of AUTO_MIN_NQ coordinates and more
    whose bands are narrow (half-bandwidths below a quarter of the size)."""
    s = structure
    return (n_q >= AUTO_MIN_NQ and 4 * s.kg < s.n_g and 4 * (s.kla + s.kua) < max(s.n_c, 1))


class SparsePath:
    """The banded evaluation of :meth:`flexarm_model.dynamics.Dynamics.rhs` (one compiled
    call: KIN with the banded LU of A, then the augmented system), sharing the KIN
    workspace's last solution with the dense path (its slope DF is not formed here; a
    dense call after a banded one starts its Newton iteration from the last x)."""

    def __init__(self, dyn, structure=None):
        m, kin = dyn.mech, dyn.kin
        self.dyn = dyn
        self.structure = structure or SparseStructure(
            m, kin.compiled_elements.table, dyn.compiled_mass.table, dyn.idx_d, dyn.idx_p)
        self._kin_settings = (kin.angular_mask, kin.tol, kin.max_iter)
        self.AB, self.apiv = self.structure.new_factors()
        self.have = False
        self.x_last = self.q_last = self._seen = None

    @cached_property
    def consts(self):
        """The banded kernels' constants with KIN's settings as they were at construction
        (:meth:`SparseStructure.with_kin`), built at the first use."""
        return self.structure.with_kin(*self._kin_settings)

    def _base(self):
        kin = self.dyn.kin
        if kin.x_last is not self._seen:   # KIN moved elsewhere (a dense call): start from there
            self.x_last, self.q_last = kin.x_last.copy(), kin.q_last.copy()
            self.have = False
            self._seen = kin.x_last

    def accelerations(self, q, qd, u, qdd_p):
        """q_dd (q, qd with their prescribed entries set; u the inputs, qdd_p prescribed)."""
        from . import kernels as sk
        from .errors import ModelError, massless_message
        dyn, kin = self.dyn, self.dyn.kin
        self._base()
        dq = q - self.q_last
        jump = float(np.abs(dq).max()) if q.size else 0.0
        s = self.structure
        if jump <= kin.max_jump:
            x = sk.predict_banded(self.x_last, self.q_last, q, self.AB, self.apiv, s.kla, s.kua,
                                  s.ablk, s.arow_sel, s.acol_c, kin.mech.idx_c, kin.mech.n_o,
                                  self.have)
            have = self.have
        else:
            x = kin.predict(q)       # continuation steps (dense; rare)
            have = False
        self.have = False
        status, it, res, worst, e, qdd = sk.banded_accelerations(
            x, q, qd, u, qdd_p, have, self.AB, self.apiv, self.consts)
        e, qdd = e.copy(), qdd.copy()   # the structure's scratch (BandedScratch)
        if status == sk.MASSLESS:
            T = dyn.terms(q, qd)
            d = dyn.idx_d
            raise ModelError(massless_message(T.Mbar[dyn._ix_dd], q,
                                               [dyn.mech.q_names[i] for i in d]))
        if status != 0:
            kin.raise_failure(status, it, res, worst, q, x)
        self.have = True
        self.x_last, self.q_last = x, q.copy()
        kin.unwrap(e, q)
        kin.x_last, kin.q_last, kin.e_last, kin.DF_last = x, q.copy(), e, None
        kin.lu_valid = False
        self._seen = x
        return qdd

    def position_coordinates(self):
        """The positions norm's coordinates (:func:`flexarm_model.kernels.radau5_banded`):
        x indices of the point nodes' free coordinates and their columns in A."""
        from .elements import POINT
        m = self.dyn.mech
        acol = self.structure.constants.acol
        xs = [j for nd in m.nodes.values() if nd.kind == POINT for j in nd.index
              if acol[j] >= 0]
        pos_x = np.array(sorted(xs), dtype=np.int64)
        return pos_x, acol[pos_x].astype(np.int64)

    def radau(self, state0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step, max_steps,
              frozen, thet, kappa, u, tableau, atol_x=None):
        """:func:`flexarm_model.kernels.radau5_banded` from state0 (the arguments and
        results of :func:`flexarm_model.kernels.radau5_plant`); the last successful
        evaluation becomes the predictor's base. ``atol_x`` (m): the positions norm with
        this absolute tolerance; None: the state norm."""
        from . import kernels as sk
        dyn, kin = self.dyn, self.dyn.kin
        n = dyn.n_q
        # seat the banded KIN at q0 (continuation for a far start in Python)
        q0, qd0 = state0[:n].copy(), state0[n:].copy()
        self.accelerations(q0, qd0, np.asarray(u, float), np.zeros(len(dyn.idx_p)))
        ws = plain(BandedWorkspace(self.x_last.copy(), self.q_last.copy(), kin.e_last.copy(),
                                   self.AB, self.apiv, np.array([self.have])))
        plant = plain(BandedPlant(float(kin.max_jump), dyn.idx_p, dyn.profile_table(),
                                  self.consts))
        if atol_x is None:
            pos_x = pos_a = np.zeros(0, dtype=np.int64)
        else:
            pos_x, pos_a = self.position_coordinates()
        norm = (pos_x, pos_a, 0.0 if atol_x is None else float(atol_x))
        # thet_refresh 1.0: the banded path has no Jacobian refresh
        out = sk.radau5_banded(state0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step,
                               max_steps, frozen, thet, 1.0, kappa, np.asarray(u, float),
                               tableau, ws, plant, norm)
        self.commit(ws)
        return out

    def commit(self, ws):
        """A banded kernel's last KIN solution (its workspace ``ws``) back into this path
        and KIN, so that the next call starts from it."""
        x, q, e, _, _, have = ws
        kin = self.dyn.kin
        self.have = bool(have[0])
        self.x_last, self.q_last = x, q
        kin.unwrap(e, q)
        kin.x_last, kin.q_last, kin.e_last, kin.DF_last = x, q.copy(), e, None
        kin.lu_valid = False
        self._seen = x


class BandedCompiledPlant:
    """The compiled TR-BDF2 plant on the banded path (the interface of
    :class:`flexarm_model.dynamics.CompiledPlant`, for
    :class:`flexarm_model.integrators.TRBDF2`): both stages of a step in one call of
    :func:`flexarm_model.kernels.banded_trbdf2`, the Newton matrix I - d h J kept as the
    banded LU of RADAU5's (:func:`flexarm_model.kernels.banded_factor`) from the element
    blocks at the Jacobian's state, never a dense n_q x n_q matrix.

    The banded right-hand side gives no input map: :attr:`mb` stays zero and a step's end
    derivative carries over only to the same held input.
    """

    SLOW = PLANT_SLOW
    #: the Newton matrix is banded (:meth:`keep_jacobian`, :meth:`factor`)
    banded = True

    def __init__(self, dyn):
        from . import kernels as sk
        path, kin = dyn.banded, dyn.kin
        self.dyn, self.path, self.kin = dyn, path, kin
        n_q, n_m = dyn.n_q, dyn.n_m
        self.u = np.zeros(n_m)
        self.f1 = np.zeros(2 * n_q)
        self.mb = np.zeros((n_q, n_m))
        self._controls = (None, None, None)
        self.constants = plain(BandedPlant(float(kin.max_jump), dyn.idx_p, dyn.profile_table(),
                                           path.consts))
        Jb, S, _, piv, _ = sk.banded_newton_storage(self.constants)
        free_q = np.ones(n_q, dtype=bool)
        free_q[dyn.idx_p] = False
        self._Jb, self._S, self._piv, self._free_q = Jb, S, piv, free_q
        #: the factors (Jb, S, piv, free_q, mu) the kernel takes; None before :meth:`factor`
        self.newton_matrix = None
        #: factorizations of the banded Newton matrix (for reports and tests)
        self.n_factor = 0

    def set_input(self, u):
        self.u = self.u * 0.0 if u is None else np.asarray(u, float)

    def workspace(self):
        """The banded KIN workspace (:class:`flexarm_model.kernels.BandedWorkspace`, plain),
        from the path's last solution (or KIN's, where a dense call moved it)."""
        p = self.path
        p._base()
        return (p.x_last.copy(), p.q_last.copy(), self.kin.e_last.copy(), p.AB, p.apiv,
                np.array([p.have]))

    def commit(self, ws):
        """The kernel's last solution back into the path and KIN (:meth:`SparsePath.commit`)."""
        self.path.commit(ws)

    def f(self, t, y):
        """(status, [q_dot, q_dd]) at (t, y) with the held input (zero at prescribed entries);
        the element blocks of this evaluation stay in the model's scratch (:meth:`keep_jacobian`)."""
        from . import kernels as sk
        ws = self.workspace()
        st, f = sk.banded_plant_rhs(float(t), y, self.u, ws, self.constants)
        self.commit(ws)
        return st, f

    def keep_jacobian(self):
        """The element blocks of the last :meth:`f` as the Newton matrix's data (J at that
        state)."""
        from . import kernels as sk
        sk.banded_keep_blocks(self._Jb, self.constants)

    def factor(self, h):
        """Banded LU of mu I - J, mu = 1 / (d h) (I - d h J = d h (mu I - J)); False if
        singular."""
        from . import kernels as sk
        from .integrators import D
        mu = 1.0 / (D * h)
        ok = sk.banded_factor(self._Jb, mu, self._S, self._piv, self.constants)
        self.n_factor += 1
        self.newton_matrix = (self._Jb, self._S, self._piv, self._free_q, mu) if ok else None
        return bool(ok)

    def trbdf2(self, t, y, f0, h, consts, Minv, eta_io, f_prev, atol, rtol, max_iter,
               carry=None):
        """Both TR-BDF2 stages from time t (:func:`flexarm_model.kernels.banded_trbdf2`) with
        the factors of :meth:`factor` (``Minv`` is not used); otherwise as
        :meth:`flexarm_model.dynamics.CompiledPlant.trbdf2`."""
        from . import kernels as sk
        ws = self.workspace()
        key = (consts, atol, rtol, max_iter)
        if key != self._controls[0]:
            self._controls = (key, tuple(map(float, consts)),
                              (float(atol), float(rtol), int(max_iter)))
        if carry is not None:
            _, y_end, f_end, u_end, _ = carry
            f0, have_f0 = f_end, False
        else:
            y_end, u_end = y, self.u
            have_f0 = f0 is not None
        use_prev = f_prev is not None
        out = sk.banded_trbdf2(
            float(t), y, f0 if f0 is not None else y, have_f0, h, self._controls[1],
            self.newton_matrix, eta_io, f_prev if use_prev else y, use_prev,
            self._controls[2], self.u, ws, self.constants, self.f1, self.mb, carry is not None,
            y_end, u_end, self.mb)
        self.commit(ws)
        return out
