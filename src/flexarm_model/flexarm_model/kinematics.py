"""KIN: the geometric transfer function x = F(q) and its derivatives (paper eq. 3-8).

Newton corrections on D^(o,m,eps)(x) = (0, q) from a first-order Taylor
predictor; with one LU factorization of A = dD^(o,m,eps)/dx^c per
configuration:

* DF = A^-1 [0; I] on x^c, zero on the fixed coordinates x^o (eq. 6-7);
* (D^2F q_dot) q_dot from A z = -((D^2 D) x_dot) x_dot (eq. 8);
* released deformations e^c and their rates follow from D^(c)(x) and D^(c)_x DF.
"""
import numpy as np
from scipy.linalg import lu_factor, lu_solve, LinAlgWarning
import warnings

from . import kernels
from .errors import ConvergenceError, SingularConfigurationError, fmt_array

TWO_PI = 2.0 * np.pi


class KinematicResult:
    """Result of one kinematic analysis at (q, q_dot).

    Attributes
    ----------
    x : ndarray (n_x,)
        Nodal coordinates F(q).
    DF : ndarray (n_x, n_q)
        First-order transfer function.
    x_dot : ndarray (n_x,) or None
        DF q_dot.
    D2F_qdqd : ndarray (n_x,) or None
        (D^2F q_dot) q_dot, the convective part of x_dd (eq. 8).
    e : ndarray (n_e,)
        All deformations at x (released ones unwrapped).
    De : ndarray (n_e, n_x)
    jets : list or None
        Element jets with Hessians (python backend with second derivatives only).
    lu : tuple
        LU factorization of A.
    iterations : int
    residual : float
        Max abs constraint residual at x.
    """

    __slots__ = ("x", "DF", "x_dot", "D2F_qdqd", "e", "De", "jets", "lu", "iterations", "residual", "q")

    def accelerations(self, q_dd):
        """x_dd = DF q_dd + (D^2F q_dot) q_dot (eq. 8)."""
        return self.DF @ q_dd + self.D2F_qdqd


class Kinematics:
    """Workspace for KIN on one mechanism: keeps the last solution as predictor.

    Parameters
    ----------
    mech : Mechanism
        A finalized mechanism (never modified here).
    tol : float
        Newton tolerance on the constraint residual (m or rad).
    max_iter : int
    """

    #: largest change of any q entry (m or rad) that one Newton solve is asked to bridge;
    #: larger jumps are split into equal continuation steps, so that the predictor stays in
    #: the basin of the current assembly branch (a beam's chord reversed through 180 degrees
    #: satisfies the same constraints: a far jump could land on that mirrored branch).
    max_jump = 0.25
    #: most continuation steps one solve may take (a jump of 100 m or rad)
    max_continuation = 400

    def __init__(self, mech, tol=1e-11, max_iter=25, backend="compiled"):
        self.mech = mech
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.backend = _check_backend(backend)
        self.compiled_elements = mech.compiled(mass=False) if self.backend == "compiled" else None
        self.angular_mask = np.zeros(mech.n_e, dtype=np.bool_)
        self.angular_mask[mech.idx_angular] = True
        # where each angular deformation takes its turn count from: q index, -1 rigid (0), -2 last value
        qpos = {int(k): i for i, k in enumerate(np.concatenate((mech.idx_m, mech.idx_eps)))}
        rigid = set(int(k) for k in mech.idx_o)
        self._ang_src = [(int(k), qpos.get(int(k), -1 if int(k) in rigid else -2))
                         for k in mech.idx_angular]
        # the same as arrays, for kernels.unwrap_angles
        self._ang_k = np.array([k for k, _ in self._ang_src], dtype=np.int64)
        self._ang_from = np.array([src for _, src in self._ang_src], dtype=np.int64)
        self._zero = np.zeros(mech.n_x)
        self.reset()
        n_sel = len(mech.idx_sel)
        self._rhs_DF = np.zeros((n_sel, mech.n_q))
        self._rhs_DF[mech.n_o:, :] = np.eye(mech.n_q)
        self._target = np.zeros(n_sel)

    def reset(self, x=None, q=None):
        """Restart the predictor from x (default: the nodes' positions x0, at q = mech.q_x0)."""
        m = self.mech
        self.x_last = (m.x0 if x is None else np.asarray(x, float)).copy()
        if q is not None:
            self.q_last = np.asarray(q, float).copy()
        else:   # the nodes' positions are q_x0 (zero but for springs off their free length)
            self.q_last = (m.q_x0 if x is None else np.zeros(m.n_q)).copy()
        self.DF_last = None
        self.e_last = np.zeros(m.n_e)
        if self.compiled_elements is not None:
            if getattr(self, "_pattern", None) is None:
                self._pattern = constraint_pattern(m)
            # the plain twin of kernels.LUFactors (what the kernels are passed)
            self.lu_factors = kernels.plain(kernels.new_factors(len(m.idx_c), *self._pattern))
        self.lu_valid = False
        #: whether DF_last and the LU factors both belong to x_last (a full solve's commit):
        #: what :meth:`predictor_state` tells the compiled plant, which keeps DF over tiny
        #: moves only from such a solution (``kernels.plant_rhs_map``'s ``kept_df``)
        self.factors_at_last = False

    def solve(self, q, q_dot=None, second=True, positions_only=False):
        """Solve x = F(q); DF; and, with ``q_dot``, x_dot and (D^2F q_dot) q_dot.

        ``positions_only=True`` returns x (and e) only, with DF = None: the cheap
        call for monitoring outputs (compiled backend; the python backend ignores it).

        Raises
        ------
        ConvergenceError
            Newton did not converge; names q, the iterations and the worst deformation.
        SingularConfigurationError
            A is singular at the configuration.
        """
        m = self.mech
        q = np.asarray(q, float)
        if q.shape != (m.n_q,):
            raise ValueError(f"q has shape {q.shape}, expected ({m.n_q},) = mechanism.n_q")
        x = self.predict(q)
        if self.compiled_elements is not None:
            return self._solve_compiled(x, q, q_dot, positions_only)
        target = self._target
        target[m.n_o:] = q
        idx_sel, idx_c = m.idx_sel, m.idx_c
        it = 0
        want_second = second and q_dot is not None
        ce = self.compiled_elements
        while True:
            if ce is not None:
                e, De, _ = ce(x, self._zero)
                jets = None
            else:
                e, De, jets = m.deformations(x, second=False)
            self.unwrap(e, q)
            r = e[idx_sel] - target
            res = float(np.max(np.abs(r))) if r.size else 0.0
            A = De[np.ix_(idx_sel, idx_c)]
            lu = self._factor(A, q, x)
            if res <= self.tol:
                break
            if it >= self.max_iter or not np.isfinite(res):
                k = idx_sel[int(np.argmax(np.abs(r)))]
                raise ConvergenceError(
                    f"kinematics did not converge after {it} Newton iterations at q = "
                    f"{fmt_array(q)}; largest residual {res:.3e} in "
                    f"deformation {m.def_name[k]!r}")
            x[idx_c] -= lu_solve(lu, r, check_finite=False)
            it += 1
        if want_second and ce is None:
            # recompute with Hessians at the converged configuration
            e, De, jets = m.deformations(x, second=True)
            self.unwrap(e, q)
        res_ = KinematicResult()
        res_.q = q.copy()
        res_.x, res_.e, res_.De, res_.jets, res_.lu = x, e, De, jets, lu
        res_.iterations, res_.residual = it, res
        DF = np.zeros((m.n_x, m.n_q))
        DF[idx_c] = lu_solve(lu, self._rhs_DF, check_finite=False)
        res_.DF = DF
        if q_dot is not None:
            xd = DF @ q_dot
            res_.x_dot = xd
            if want_second:
                if ce is not None:
                    b = ce(x, xd)[2][idx_sel]
                else:
                    b = m.deformation_curvature(jets, xd)[idx_sel]
                z = np.zeros(m.n_x)
                z[idx_c] = -lu_solve(lu, b, check_finite=False)
                res_.D2F_qdqd = z
            else:
                res_.D2F_qdqd = None
        else:
            res_.x_dot = res_.D2F_qdqd = None
        self.x_last, self.q_last, self.DF_last = x, q.copy(), DF
        self.e_last = e
        self.factors_at_last = False     # the compiled factors were not made here
        return res_

    def seed_from(self, other):
        """Take another workspace's last solution as this one's predictor (read only)."""
        self.x_last, self.q_last = other.x_last.copy(), other.q_last.copy()
        self.DF_last = other.DF_last
        self.e_last = other.e_last.copy()
        self.factors_at_last = False

    def predictor_state(self):
        """The workspace as the compiled plant kernels take it (copies, but the LU factors).

        Returns
        -------
        KinWorkspace
            ``(x_last, q_last, DF_last, e_last, lu_factors, [valid])``: the last
            solution that predicts the next one, the sparse LU factors of A and whether
            they and DF_last belong to that solution (a one-element bool array the kernel
            updates; false after a positions-only solve or a seed, whose factors serve
            chord iterations but are not at x_last).
        """
        if self.DF_last is None:
            self.solve(self.q_last.copy(), second=False)
        return kernels.KinWorkspace(self.x_last.copy(), self.q_last.copy(), self.DF_last.copy(),
                                    self.e_last.copy(), self.lu_factors,
                                    np.array([self.lu_valid and self.factors_at_last]))

    def kin_model(self, plain=False):
        """The mechanism as the compiled KIN takes it (:class:`~flexarm_model.kernels.KinModel`;
        built again only when one of its parts was replaced, e.g. ``tol``); ``plain``: its
        plain-tuple twin (:func:`flexarm_model.kernels.plain`), what the kernels are passed."""
        m = self.mech
        # identities of the parts (the cache holds the parts, so their ids stay theirs)
        key = (id(self.compiled_elements), id(m.idx_sel), id(m.idx_c), id(m.n_o),
               id(self.angular_mask), id(self.tol), id(self.max_iter))
        cached = getattr(self, "_kin_model", None)
        if cached is None or cached[0] != key:
            km = kernels.KinModel(m.dim, self.compiled_elements.table, m.idx_sel, m.idx_c,
                                  m.n_o, self.angular_mask, self.tol, self.max_iter)
            self._kin_model = cached = (key, km, kernels.plain(km),
                                        (self.compiled_elements, m.idx_sel, m.idx_c, m.n_o,
                                         self.angular_mask, self.tol, self.max_iter))
        return cached[2] if plain else cached[1]

    def restore(self, state):
        """Take a :meth:`predictor_state` tuple that a kernel advanced as the last solution."""
        x, q, DF, e, _, valid = state
        self.unwrap(e, q)
        self.x_last, self.q_last, self.DF_last, self.e_last = x, q, DF, e
        self.lu_valid = self.factors_at_last = bool(valid[0])

    def predict(self, q):
        """Newton predictor for q: x_last + DF_last (q - q_last), after continuation
        steps when q is more than ``max_jump`` away from the last solution."""
        dq = q - self.q_last
        jump = float(np.abs(dq).max()) if q.size else 0.0
        if not jump <= self.max_jump:  # also catches nan and inf
            if not np.all(np.isfinite(q)):
                raise ValueError(f"q is not finite: {fmt_array(q)}")
            n = int(np.ceil(jump / self.max_jump))
            if n > self.max_continuation:
                raise ConvergenceError(
                    f"q = {fmt_array(q)} is {jump:.3g} (m or rad) away from the "
                    f"last solution: more than {self.max_continuation} continuation steps; solve "
                    f"intermediate configurations first")
            if self.DF_last is None:
                self.solve(self.q_last.copy(), second=False)  # DF at the start of the continuation
            q_start = self.q_last.copy()
            for k in range(1, n):
                self.solve(q_start + (k / n) * (q - q_start), second=False)
            dq = q - self.q_last
        if self.DF_last is None:
            return self.x_last.copy()
        return self.x_last + self.DF_last @ dq

    def raise_failure(self, status, it, res, worst, q, x, De=None):
        """Raise the error that a compiled KIN status stands for."""
        m = self.mech
        if status == kernels.KIN_NOT_CONVERGED:
            k = m.idx_sel[worst]
            raise ConvergenceError(
                f"kinematics did not converge after {it} Newton iterations at q = "
                f"{fmt_array(q)}; largest residual {res:.3e} in "
                f"deformation {m.def_name[k]!r}")
        if De is None:
            De = m.deformations(x)[1]
        self._factor(De[np.ix_(m.idx_sel, m.idx_c)], q, x)  # raises with a diagnosis
        raise SingularConfigurationError(
            f"singular configuration at q = {fmt_array(q)}")

    def commit(self, x, q, DF, e):
        """Record a converged solution as the next predictor's base."""
        self.lu_valid = self.factors_at_last = True
        self.unwrap(e, q)
        self.x_last, self.q_last, self.DF_last = x, q.copy(), DF
        self.e_last = e

    def _solve_compiled(self, x, q, q_dot, positions_only=False):
        m = self.mech
        qd = self._zero[:m.n_q] if q_dot is None else np.asarray(q_dot, float)
        have = self.lu_valid
        self.lu_valid = False  # the factors are overwritten; valid again only on success
        status, it, res, worst, e, De, DF, xd, z = kernels.kinematics_solve(
            x, q, qd, self.kin_model(plain=True), self.lu_factors, have, positions_only)
        if status != kernels.KIN_OK:
            self.raise_failure(status, it, res, worst, q, x, De)
        if positions_only:
            # factors from an earlier configuration or an intermediate iterate still serve
            # chord iterations; the last DF stays as the predictor's slope
            self.lu_valid = have or it > 0
            self.factors_at_last = False
            self.unwrap(e, q)
            self.x_last, self.q_last, self.e_last = x, q.copy(), e
            r = KinematicResult()
            r.q, r.x, r.e, r.De, r.jets, r.lu = q.copy(), x, e, None, None, None
            r.DF = r.x_dot = r.D2F_qdqd = None
            r.iterations, r.residual = it, res
            return r
        self.commit(x, q, DF, e)
        r = KinematicResult()
        r.q = q.copy()
        r.x, r.e, r.De, r.jets, r.lu, r.DF = x, e, De, None, None, DF
        r.iterations, r.residual = it, res
        r.x_dot = None if q_dot is None else xd
        r.D2F_qdqd = None if q_dot is None else z
        return r

    def unwrap(self, e, q):
        """Keep angular deformations continuous: inputs at their target turn, others near the
        last value (:func:`flexarm_model.kernels.unwrap_angles`, in place)."""
        if self._ang_k.size:
            kernels.unwrap_angles(e, np.asarray(q, float), self.e_last, self._ang_k,
                                  self._ang_from)

    def positions_from(self, other, q):
        """x = F(q) (positions only) predicted from another workspace's last solution, which
        is read, never changed: what ``seed_from(other)`` and ``solve(q, second=False,
        positions_only=True).x`` give, bit for bit, in one compiled call
        (:func:`flexarm_model.kernels.kinematics_positions`) without the intermediate copies.
        This workspace keeps the solution as its own last one (its predictor's slope stays
        ``other``'s DF). Returns x (n_x,)."""
        q = np.asarray(q, float)
        if (self.compiled_elements is None or other.DF_last is None
                or q.shape != other.q_last.shape):
            self.seed_from(other)
            return self.solve(q, second=False, positions_only=True).x
        have = self.lu_valid
        self.lu_valid = False
        e = np.empty(self.mech.n_e)
        status, it, res, worst, x = kernels.kinematics_positions(
            other.x_last, other.q_last, other.DF_last, self.max_jump, q,
            self.kin_model(plain=True), self.lu_factors, have, e, other.e_last, self._ang_k,
            self._ang_from)
        if status == -1:                 # far from the last solution: continuation steps
            self.lu_valid = have
            self.seed_from(other)
            return self.solve(q, second=False, positions_only=True).x
        if status != kernels.KIN_OK:
            self.seed_from(other)
            self.raise_failure(status, it, res, worst, q, x)
        self.lu_valid = have or it > 0
        self.factors_at_last = False
        self.DF_last = other.DF_last
        self.x_last, self.q_last, self.e_last = x, q.copy(), e
        return x

    def _factor(self, A, q, x):
        with warnings.catch_warnings():
            warnings.simplefilter("error", LinAlgWarning)
            try:
                lu = lu_factor(A, check_finite=False)
            except (LinAlgWarning, ValueError):
                lu = None
        if lu is not None:
            piv = np.abs(np.diag(lu[0]))
            if piv.size and piv.min() > 1e-12 * max(1.0, piv.max()):
                return lu
        from .wellposed import diagnose
        _, problems = diagnose(self.mech, x)
        raise SingularConfigurationError(
            f"singular configuration at q = {fmt_array(q)}: "
            + ("; ".join(problems) if problems else "constraint Jacobian is singular"))


def constraint_pattern(mech):
    """Column order, structural pattern and diagonal blocks of A = dD^(o,m,eps)/dx^c for
    the sparse LU of the compiled KIN (:func:`flexarm_model.kernels.new_factors`).

    Structural pattern: every deformation of an element may depend on every coordinate
    of the element. Column order: the block lower triangular form of that pattern
    (:func:`block_triangular_form`), and inside each block COLAMD's order on the whole
    pattern (:func:`colamd_order`). Only the diagonal blocks are factored, their rows
    pivoted numerically inside the block. On the paper arm (blocks of 4, 11, 7, 7, 11 and
    7 coordinates) L and U hold 291 entries, against 696 for one LU in COLAMD's order.

    Returns
    -------
    qcol, acol_ptr, acol_row : ndarray (int64)
    blocks : ndarray (2, n) int64
        the diagonal block of each row and of each pivot step.
    """
    sel, c = mech.idx_sel, mech.idx_c
    n = len(c)
    row_of = {int(k): i for i, k in enumerate(sel)}
    col_of = {int(k): j for j, k in enumerate(c)}
    P = np.zeros((n, n), dtype=bool)
    for k, el in enumerate(mech.elements):
        if el.n_def == 0:
            continue
        sl = mech.def_slices[k]
        cols = [col_of[int(j)] for j in mech.el_coords[k] if int(j) in col_of]
        for r in range(sl.start, sl.stop):
            if r in row_of:
                P[row_of[r], cols] = True
    rows, cols = np.nonzero(P.T)  # column-major: cols here are A's rows
    acol_ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(acol_ptr, rows + 1, 1)
    acol_ptr = np.cumsum(acol_ptr).astype(np.int64)
    acol_row = cols.astype(np.int64)
    qcol = colamd_order(P)
    rblk, cblk = block_triangular_form(P)
    pos = np.empty(n, dtype=np.int64)
    pos[qcol] = np.arange(n)
    qcol = np.lexsort((pos, cblk)).astype(np.int64)   # by block, COLAMD inside
    return qcol, acol_ptr, acol_row, np.stack((rblk, cblk[qcol]))


def colamd_order(P):
    """COLAMD's column order of a square pattern P (n x n bool; SuperLU's, through
    ``scipy.sparse.linalg.splu``, on deterministic values and a small diagonal, so that a
    structurally deficient pattern is ordered too: singularity is found elsewhere); the
    natural order if SuperLU fails. Returns qcol (n,) int64: the j-th column is qcol[j]."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu
    n = P.shape[0]
    if not n:
        return np.arange(0, dtype=np.int64)
    pr, pc = np.nonzero(P)
    vals = 1.0 + (np.arange(len(pr)) % 7) / 7.0
    A = csc_matrix((np.concatenate((vals, np.full(n, 1e-3))),
                    (np.concatenate((pr, np.arange(n))), np.concatenate((pc, np.arange(n))))),
                   shape=(n, n))
    try:
        return np.argsort(splu(A, permc_spec="COLAMD").perm_c).astype(np.int64)
    except RuntimeError:
        return np.arange(n, dtype=np.int64)


def block_triangular_form(P):
    """Diagonal blocks of the block lower triangular form of a square pattern P.

    A maximum transversal (``scipy.sparse.csgraph.maximum_bipartite_matching``) puts a
    structural nonzero on the diagonal; the strongly connected components of the graph
    of the matched matrix are the diagonal blocks (Duff and Reid 1978, as KLU and MC13
    order), numbered in an order in which every entry lies in its column's block or a
    later row block. A structurally singular P gives one block.

    Parameters
    ----------
    P : ndarray (n, n) bool

    Returns
    -------
    rblk, cblk : ndarray (n,) int64
        the block of each row and of each column: P[i, j] implies rblk[i] >= cblk[j].
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components, maximum_bipartite_matching
    n = P.shape[0]
    one = (np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64))
    if n == 0:
        return one
    match = maximum_bipartite_matching(csr_matrix(P.astype(np.int8)), perm_type="column")
    if np.any(match < 0):
        return one
    B = P[:, match]                       # row i matched to column match[i]: node i
    n_b, lab = connected_components(csr_matrix(B.astype(np.int8)), directed=True,
                                    connection="strong")
    deps = [set() for _ in range(n_b)]    # blocks whose columns a block's rows use
    for i, j in zip(*np.nonzero(B)):
        if lab[i] != lab[j]:
            deps[lab[i]].add(lab[j])
    rank, order = np.full(n_b, -1), []
    while len(order) < n_b:               # Kahn: a block after all it depends on
        ready = [b for b in range(n_b) if rank[b] < 0 and all(rank[d] >= 0 for d in deps[b])]
        for b in ready:
            rank[b] = len(order)
            order.append(b)
    rblk = rank[lab].astype(np.int64)
    cblk = np.empty(n, dtype=np.int64)
    cblk[match] = rblk
    return rblk, cblk


BACKENDS = ("compiled", "python")


def _check_backend(backend):
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    return backend
