"""Sparse LU of KIN's Newton matrix A = D^(sel)_x^c (factor, refactor, solve)."""
import numpy as np

from .codes import kernel
from .structs import LUFactors


# ---------------------------------------------------------------- sparse LU of A = D^(sel)_x^c
# A has a few entries per row (an element touches at most 14 coordinates). A full
# factorization is a left-looking LU with a dense work column and partial pivoting
# (Gilbert and Peierls 1988; Davis, Direct Methods for Sparse Linear Systems, 2006,
# ch. 6) that also records the *structural* patterns of L and U for its pivot
# sequence (every entry an element's coordinates could make nonzero). Later
# factorizations reuse that pivot sequence and only do the arithmetic on those
# patterns (a refactorization, as in KLU; Davis and Palamadai Natarajan 2010),
# with a threshold test: if a pivot falls below REFACTOR_THRESHOLD times the largest
# entry of its column, the full factorization re-pivots. The column order
# (:func:`flexarm_model.kinematics.constraint_pattern`) is A's block triangular form
# (a maximum transversal and the strongly connected components of its graph, as KLU
# orders; Duff and Reid 1978) with COLAMD inside the blocks. As in KLU, only the
# diagonal blocks are factored (each column pivots on a row of its own block); the
# entries below them are kept as they are in A and applied in the solve, block by
# block, once that block's part of the solution is known.
REFACTOR_THRESHOLD = 0.1


def new_factors(n, qcol, acol_ptr, acol_row, blocks=None):
    """Workspace of :func:`sparse_lu_factor` for an n x n A.

    Parameters
    ----------
    n : int
    qcol : (n,) column order
    acol_ptr, acol_row : structural pattern of A by columns (CSC without values):
        rows acol_row[acol_ptr[j]:acol_ptr[j + 1]] of column j may be nonzero.
    blocks : (2, n) int, optional
        blocks[0, i] the diagonal block of row i, blocks[1, j] that of pivot step j
        (column qcol[j]): step j pivots on a row of its own block, and the entries of
        its column in later blocks are kept unfactored. The blocks must be those of a
        block lower triangular form in this column order: the step blocks
        nondecreasing, every row of a column's pattern in its block or a later one.
        None: one block (partial pivoting over all rows).

    Returns
    -------
    LUFactors ``(ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, acol_ptr,
    acol_row, blocks, ocnt, oidx, oval, stats)``: U's diagonal ud[j] (pivot step j); per
    step j the structural list of U's column (steps uidx[j, :ucnt[j]] < j, values
    uval[j, :]) and of L's column (original rows lidx[j, :lcnt[j]], values lval[j, :]);
    a work column and its structural marks; the pivot row of each step and its inverse;
    the blocks; per step the entries of A's column below its diagonal block (original
    rows oidx[j, :ocnt[j]], values oval[j, :]); and the counters stats = [pattern valid,
    full factorizations, refactorizations] (always last).
    """
    qcol = np.asarray(qcol, dtype=np.int64)
    if sorted(qcol.tolist()) != list(range(n)):
        raise ValueError(f"column order must be a permutation of 0..{n - 1}")
    acol_ptr = np.asarray(acol_ptr, dtype=np.int64)
    acol_row = np.asarray(acol_row, dtype=np.int64)
    if acol_ptr.shape != (n + 1,) or acol_ptr[-1] != acol_row.shape[0]:
        raise ValueError("acol_ptr must have n + 1 entries ending at len(acol_row)")
    blocks = (np.zeros((2, n), dtype=np.int64) if blocks is None
              else np.array(blocks, dtype=np.int64))
    if blocks.shape != (2, n):
        raise ValueError(f"blocks must have shape (2, {n}), got {blocks.shape}")
    for j in range(n):
        rows = acol_row[acol_ptr[qcol[j]]:acol_ptr[qcol[j] + 1]]
        if (j and blocks[1, j] < blocks[1, j - 1]) or np.any(blocks[0, rows] < blocks[1, j]):
            raise ValueError(f"blocks are not a block lower triangular form of the pattern in "
                             f"this column order (step {j}, column {qcol[j]})")
    return LUFactors(np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n),
            np.zeros(n, dtype=np.bool_),
            np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64), np.zeros((n, n), dtype=np.int64),
            np.zeros(n, dtype=np.int64), np.zeros((n, n), dtype=np.int64), qcol.copy(),
            acol_ptr.copy(), acol_row.copy(), blocks, np.zeros(n, dtype=np.int64),
            np.zeros((n, n), dtype=np.int64), np.zeros((n, n)), np.zeros(3, dtype=np.int64))


@kernel
def sparse_lu_factor(De, sel, c, fac):
    """LU of A = De[sel][:, c] (``fac`` from :func:`new_factors`, overwritten).

    A refactorization on the last pivot sequence when that is valid and passes the
    threshold test, else a full factorization with partial pivoting inside the diagonal
    blocks. Returns False if a
    pivot is (relatively) zero, with the test of dense partial pivoting:
    max |column entry| <= 1e-13 max |A|: a singular configuration.
    """
    stats = fac[18]
    if stats[0]:
        passed, amax, dmin = _refactor(De, sel, c, fac)
        if passed and dmin > 1e-13 * max(amax, 1e-300):
            stats[2] += 1
            return True
    aptr, arow = fac[12], fac[13]
    n = c.shape[0]
    amax = 0.0
    for j in range(n):
        cj = c[j]
        for t in range(aptr[j], aptr[j + 1]):
            v = abs(De[sel[arow[t]], cj])
            if v > amax:
                amax = v
    tiny = 1e-13 * max(amax, 1e-300)
    stats[0] = 0
    ok = _full_factor(De, sel, c, fac, tiny)
    if ok:
        stats[0] = 1
        stats[1] += 1
    return ok


@kernel(inline=True)
def _refactor(De, sel, c, fac):
    """Numeric LU on the recorded pivot sequence and patterns (w is left zero).

    Returns (passed, amax, dmin): whether every pivot passed the threshold test (and is not
    zero; False stops at the first that fails), max |A| over A's pattern and the smallest
    |pivot| (for :func:`sparse_lu_factor`'s singularity test, which needs the whole of A:
    the gather of A's entries here serves both)."""
    (ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, blk, ocnt, oidx,
     oval, stats) = fac
    n = c.shape[0]
    amax = 0.0
    dmin = np.inf
    for j in range(n):
        cj = qcol[j]
        col = c[cj]
        b = blk[1, j]
        oc = 0
        for t in range(aptr[cj], aptr[cj + 1]):
            i = arow[t]
            v = De[sel[i], col]
            if blk[0, i] == b:
                w[i] = v
            else:             # below the diagonal block: kept for the solve
                oval[j, oc] = v
                oc += 1
            if abs(v) > amax:
                amax = abs(v)
        for t in range(ucnt[j]):
            k = uidx[j, t]
            pk = perm[k]
            v = w[pk]
            w[pk] = 0.0
            uval[j, t] = v
            if v != 0.0:
                for t2 in range(lcnt[k]):
                    w[lidx[k, t2]] -= lval[k, t2] * v
        p = perm[j]
        d = w[p]
        w[p] = 0.0
        cmax = 0.0
        for t in range(lcnt[j]):
            v = abs(w[lidx[j, t]])
            if v > cmax:
                cmax = v
        if not (d != 0.0 and abs(d) >= REFACTOR_THRESHOLD * cmax):
            for i in range(n):
                w[i] = 0.0
            return False, amax, dmin
        if not abs(d) >= dmin:
            dmin = abs(d)
        ud[j] = d
        inv = 1.0 / d
        for t in range(lcnt[j]):
            i = lidx[j, t]
            lval[j, t] = w[i] * inv
            w[i] = 0.0
    return True, amax, dmin


@kernel
def _full_factor(De, sel, c, fac, tiny):
    """Left-looking LU of the diagonal blocks with partial pivoting inside each; records
    the structural patterns and the entries below the blocks."""
    (ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, blk, ocnt, oidx,
     oval, stats) = fac
    n = c.shape[0]
    for i in range(n):
        pinv[i] = -1
        w[i] = 0.0
        mark[i] = False
    for j in range(n):
        cj = qcol[j]
        col = c[cj]
        b = blk[1, j]
        oc = 0
        for t in range(aptr[cj], aptr[cj + 1]):
            i = arow[t]
            if blk[0, i] == b:
                w[i] = De[sel[i], col]
                mark[i] = True
            else:             # below the diagonal block: kept for the solve
                oidx[j, oc] = i
                oval[j, oc] = De[sel[i], col]
                oc += 1
        ocnt[j] = oc
        uc = 0
        for k in range(j):
            pk = perm[k]
            if mark[pk]:
                v = w[pk]
                uidx[j, uc] = k
                uval[j, uc] = v
                uc += 1
                for t in range(lcnt[k]):
                    i = lidx[k, t]
                    mark[i] = True
                    if v != 0.0:
                        w[i] -= lval[k, t] * v
        ucnt[j] = uc
        p = -1
        vmax = 0.0
        for i in range(n):   # the marks are rows of the column's block
            if mark[i] and pinv[i] < 0 and abs(w[i]) > vmax:
                vmax = abs(w[i])
                p = i
        if not vmax > tiny:
            for i in range(n):
                w[i] = 0.0
                mark[i] = False
            return False
        perm[j] = p
        pinv[p] = j
        d = w[p]
        ud[j] = d
        inv = 1.0 / d
        lc = 0
        for i in range(n):
            if mark[i] and pinv[i] < 0:
                lval[j, lc] = w[i] * inv
                lidx[j, lc] = i
                lc += 1
        lcnt[j] = lc
        for i in range(n):
            w[i] = 0.0
            mark[i] = False
    return True


@kernel(inline=True)
def _block_end(blk, s):
    """The first pivot step after step s's diagonal block (blk = the factors' blocks)."""
    n = blk.shape[1]
    e = s + 1
    while e < n and blk[1, e] == blk[1, s]:
        e += 1
    return e


@kernel
def sparse_lu_solve(fac, B, X):
    """Solve A X = B with the factors of :func:`sparse_lu_factor`.

    B (n, m) in the row order of A is overwritten (work); X (n, m) receives the
    solution in the column order of A.

    Block by block (block forward substitution, as in KLU): the diagonal block's L and U,
    then its columns' entries below it times its part of the solution are subtracted from
    the later blocks' rows. Each pivot row's entries are read once per step (they do not
    change within it: L's and U's structural columns never hold the pivot row itself);
    in the forward pass a pivot row that is all zero (the unit columns of DF's right-hand
    side, eq. 5) is skipped, which changes at most the sign of zero entries.
    """
    (ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, blk, ocnt, oidx,
     oval, stats) = fac
    n = perm.shape[0]
    m = B.shape[1]
    if m == 1:   # one column: no row buffer
        s = 0
        while s < n:
            e = _block_end(blk, s)
            for k in range(s, e):
                v = B[perm[k], 0]
                if v != 0.0:
                    for t in range(lcnt[k]):
                        B[lidx[k, t], 0] -= lval[k, t] * v
            for j in range(e - 1, s - 1, -1):
                pj = perm[j]
                v = B[pj, 0] * (1.0 / ud[j])
                B[pj, 0] = v
                for t in range(ucnt[j]):
                    B[perm[uidx[j, t]], 0] -= uval[j, t] * v
            for j in range(s, e):
                v = B[perm[j], 0]
                if v != 0.0:
                    for t in range(ocnt[j]):
                        B[oidx[j, t], 0] -= oval[j, t] * v
            s = e
        for j in range(n):
            X[qcol[j], 0] = B[perm[j], 0]
        return
    row = np.empty(m)
    s = 0
    while s < n:
        e = _block_end(blk, s)
        for k in range(s, e):
            pk = perm[k]
            nz = False
            for col in range(m):
                row[col] = B[pk, col]
                if row[col] != 0.0:
                    nz = True
            if not nz:
                continue
            for t in range(lcnt[k]):
                i = lidx[k, t]
                f = lval[k, t]
                for col in range(m):
                    B[i, col] -= f * row[col]
        for j in range(e - 1, s - 1, -1):
            pj = perm[j]
            inv = 1.0 / ud[j]
            for col in range(m):
                row[col] = B[pj, col] * inv
                B[pj, col] = row[col]
            for t in range(ucnt[j]):
                k = uidx[j, t]
                f = uval[j, t]
                pk = perm[k]
                for col in range(m):
                    B[pk, col] -= f * row[col]
        for j in range(s, e):
            pj = perm[j]
            for t in range(ocnt[j]):
                i = oidx[j, t]
                f = oval[j, t]
                for col in range(m):
                    B[i, col] -= f * B[pj, col]
        s = e
    for j in range(n):
        pj = perm[j]
        cj = qcol[j]
        for col in range(m):
            X[cj, col] = B[pj, col]
