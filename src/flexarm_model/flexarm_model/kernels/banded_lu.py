"""Banded factorizations, real or complex: the LU with partial pivoting of LAPACK's dgbtf2
(KIN's A, the augmented eq. 13 with constraint rows, the Newton matrices that are not
symmetric), the Cholesky of the nodal mass matrix and the LDL^T of the symmetric Newton
matrices (:mod:`.banded_eom`, :mod:`.banded_newton`).

Storage of an n x n matrix with kl sub- and ku super-diagonals: B[i, j - i + kl] = A[i, j],
B of shape (n, 2 kl + ku + 1); the extra kl columns take the fill of the row interchanges.
The symmetric factorizations read and write only the lower band, B[i, j - i + k] for
i - k <= j <= i (columns 0..k; B may have just those k + 1 columns).
"""
import numpy as np
from .codes import kernel

#: threshold partial pivoting of :func:`band_factor`: the diagonal entry stays the pivot
#: while it is at least this fraction of the largest entry of its column below (the
#: default pivot tolerance of UMFPACK, T. A. Davis, ACM TOMS 30 (2004) 196-199); the
#: growth of an elimination step is then at most 1 + 1 / 0.1 = 11
PIVOT_THRESHOLD = 0.1


@kernel
def _mag(v):
    """|Re v| + |Im v|: the magnitude of the pivot choices and tests (LAPACK's CABS1, which
    izamax uses for zgbtf2's pivots); |v| for a real v."""
    return abs(v.real) + abs(v.imag)


@kernel
def band_factor(B, kl, ku, piv):
    """In-place LU with threshold partial pivoting of a banded matrix as one block
    (:func:`band_factor_blocks` without blocks); False if singular."""
    return band_factor_blocks(B, kl, ku, piv, piv[:0])


@kernel
def band_factor_blocks(B, kl, ku, piv, bend):
    """In-place LU with threshold partial pivoting of a banded matrix (dgbtf2, the pivot
    choice of :data:`PIVOT_THRESHOLD`, magnitudes by :func:`_mag`); False if singular (a
    pivot column at most 1e-14 times the largest entry).

    As dgbtf2, a row operation of step k runs only up to the last column the interchanges
    so far can have filled (LAPACK's JU): without interchanges U keeps the upper bandwidth
    ku, and the work is n kl ku instead of n kl (kl + ku).

    ``bend`` (n,): a block lower triangular form of the matrix, bend[i] the end (exclusive)
    of the diagonal block of row i (no entry of row i in a column at or after it); empty:
    one block. As in KLU (Davis and Palamadai Natarajan 2010), only the diagonal blocks are
    factored: a step pivots on and eliminates the rows of its own block, and the entries
    left of a block stay as they are in the matrix, for :func:`band_solve_blocks`. KIN's A
    on a chain of beams has one block of 3 coordinates per element
    (:class:`flexarm_model.sparse.SparseStructure`).
    """
    n = B.shape[0]
    w = B.shape[1]
    F = B.reshape(n * w)   # a view (B C-contiguous); A[i, j] = F[i * (w - 1) + j + kl]
    wm = w - 1
    one = bend.shape[0] == 0
    amax = 0.0
    for t in range(n * w):
        v = _mag(F[t])
        if v > amax:
            amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    ju = 0
    for k in range(n):
        ok = k * wm + kl
        be = n if one else bend[k]
        vd = _mag(F[ok + k])
        vmax = vd
        p = k
        last = min(be - 1, k + kl)
        for i in range(k + 1, last + 1):
            v = _mag(F[i * wm + kl + k])
            if v > vmax:
                vmax = v
                p = i
        if not vmax > tiny:
            return False
        if vd >= PIVOT_THRESHOLD * vmax:
            p = k
        piv[k] = p
        ju = max(ju, min(be - 1, p + ku))
        if p != k:
            op = p * wm + kl
            for j in range(k, ju + 1):
                a = F[ok + j]
                F[ok + j] = F[op + j]
                F[op + j] = a
        inv = 1.0 / F[ok + k]
        for i in range(k + 1, last + 1):
            oi = i * wm + kl
            f = F[oi + k]
            if f != 0.0:
                f = f * inv
                F[oi + k] = f
                for j in range(k + 1, ju + 1):
                    F[oi + j] -= f * F[ok + j]
    return True


@kernel
def _interchange_reach(piv):
    """The farthest row interchange of :func:`band_factor`'s pivots, max(p_k - k, 0): U's
    upper bandwidth beyond ku (0: the factors were found without interchanges)."""
    sh = 0
    for k in range(piv.shape[0]):
        if piv[k] - k > sh:
            sh = piv[k] - k
    return sh


@kernel
def band_solve(B, kl, ku, piv, b):
    """Solve with the factors of :func:`band_factor` (one block, :func:`band_solve_blocks`),
    or of :func:`band_ldl` when piv[0] is -1 (B's lower band, kl = ku = k); b (n,)
    overwritten with the solution."""
    if B.shape[0] > 0 and piv[0] < 0:
        band_ldl_solve(B, kl, b)
        return
    band_solve_blocks(B, kl, ku, piv, piv[:0], b)


@kernel(inline=True)
def _block_end(bend, b0, n):
    """End (exclusive) of the diagonal block that starts at row b0 (n: one block)."""
    return n if bend.shape[0] == 0 else bend[b0]


@kernel
def band_solve_blocks(B, kl, ku, piv, bend, b):
    """Solve with the factors of :func:`band_factor_blocks` (the same ``bend``); b (n,)
    overwritten with the solution. Block by block: the entries left of the block times the
    solution of the blocks before it are subtracted, then L and U of the block. The back
    substitution runs over U's actual upper bandwidth: ku plus the farthest interchange
    (row p_k - k), at most kl + ku, and not past the block."""
    n = B.shape[0]
    wm = B.shape[1] - 1
    F = B.reshape(n * (wm + 1))
    sh = _interchange_reach(piv)
    ue = min(kl + ku, ku + sh)
    b0 = 0
    while b0 < n:
        b1 = _block_end(bend, b0, n)
        if sh == 0:   # no interchanges: L y = b row by row (the same operations, contiguous)
            for i in range(b0, b1):
                oi = i * wm + kl
                acc = b[i]
                for k in range(max(0, i - kl), i):
                    acc -= F[oi + k] * b[k]
                b[i] = acc
        else:
            for i in range(b0, b1):   # the entries left of the block (rows as in A)
                oi = i * wm + kl
                acc = b[i]
                for k in range(max(0, i - kl), b0):
                    acc -= F[oi + k] * b[k]
                b[i] = acc
            for k in range(b0, b1):
                p = piv[k]
                if p != k:
                    a = b[k]
                    b[k] = b[p]
                    b[p] = a
                bk = b[k]
                if bk != 0.0:
                    for i in range(k + 1, min(b1 - 1, k + kl) + 1):
                        b[i] -= F[i * wm + kl + k] * bk
        for i in range(b1 - 1, b0 - 1, -1):
            oi = i * wm + kl
            acc = b[i]
            for j in range(i + 1, min(b1 - 1, i + ue) + 1):
                acc -= F[oi + j] * b[j]
            b[i] = acc / F[oi + i]
        b0 = b1


@kernel
def band_solve_many(B, kl, ku, piv, bend, X):
    """:func:`band_solve_blocks` for the m columns of X (n, m), overwritten with the
    solutions, with the LU factors of :func:`band_factor_blocks` (not band_ldl's; ``bend``
    empty: one block). Each column sees the operations of band_solve_blocks in its order,
    so the solutions are the same bit for bit; the factors and the loop bounds are read
    once for all columns: the 6 solves of the positions norm (:mod:`.banded_radau5`) take
    10-18 us at N = 64 against 32-37 us as 6 calls of band_solve (docs/benchmarks.md)."""
    n = B.shape[0]
    m = X.shape[1]
    wm = B.shape[1] - 1
    F = B.reshape(n * (wm + 1))
    sh = _interchange_reach(piv)
    ue = min(kl + ku, ku + sh)
    b0 = 0
    while b0 < n:
        b1 = _block_end(bend, b0, n)
        if sh == 0:   # no interchanges: L y = b row by row
            for i in range(b0, b1):
                oi = i * wm + kl
                for k in range(max(0, i - kl), i):
                    f = F[oi + k]
                    for c in range(m):
                        X[i, c] -= f * X[k, c]
        else:
            for i in range(b0, b1):   # the entries left of the block
                oi = i * wm + kl
                for k in range(max(0, i - kl), b0):
                    f = F[oi + k]
                    for c in range(m):
                        X[i, c] -= f * X[k, c]
            for k in range(b0, b1):
                p = piv[k]
                if p != k:
                    for c in range(m):
                        a = X[k, c]
                        X[k, c] = X[p, c]
                        X[p, c] = a
                for i in range(k + 1, min(b1 - 1, k + kl) + 1):
                    f = F[i * wm + kl + k]
                    for c in range(m):
                        X[i, c] -= f * X[k, c]
        for i in range(b1 - 1, b0 - 1, -1):
            oi = i * wm + kl
            for j in range(i + 1, min(b1 - 1, i + ue) + 1):
                f = F[oi + j]
                for c in range(m):
                    X[i, c] -= f * X[j, c]
            d = F[oi + i]
            for c in range(m):
                X[i, c] = X[i, c] / d
        b0 = b1


@kernel
def band_cholesky(B, k):
    """In-place Cholesky factor L (A = L L^T) of a symmetric positive definite banded matrix
    with half-bandwidth k, in :func:`band_factor`'s storage with kl = k: only the lower band
    B[i, j - i + k] = A[i, j], i - k <= j <= i, is read and overwritten with L. False if A
    is not positive definite (a pivot L_jj^2 at most 1e-14 times the largest diagonal
    entry, the test of :func:`band_factor` on the pivots of its LU). Row by row: row i of L
    from the rows above it (L_ij = (A_ij - sum_m L_im L_jm) / L_jj)."""
    n = B.shape[0]
    amax = 0.0
    for i in range(n):
        v = abs(B[i, k])
        if v > amax:
            amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    dinv = np.empty(n)
    for i in range(n):
        j0 = max(0, i - k)
        dd = B[i, k]
        for j in range(j0, i):
            acc = B[i, j - i + k]
            for m in range(j0, j):
                acc -= B[i, m - i + k] * B[j, m - j + k]
            v = acc * dinv[j]
            B[i, j - i + k] = v
            dd -= v * v
        if not dd > tiny:
            return False
        d = np.sqrt(dd)
        B[i, k] = d
        dinv[i] = 1.0 / d
    return True


@kernel
def band_cholesky_solve(B, k, b):
    """Solve L L^T x = b with the factor of :func:`band_cholesky`; b (n,) overwritten."""
    n = B.shape[0]
    for i in range(n):
        acc = b[i]
        for m in range(max(0, i - k), i):
            acc -= B[i, m - i + k] * b[m]
        b[i] = acc / B[i, k]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for m in range(i + 1, min(n - 1, i + k) + 1):
            acc -= B[m, i - m + k] * b[m]
        b[i] = acc / B[i, k]


@kernel
def band_ldl(B, k):
    """In-place A = L D L^T (L unit lower triangular, no pivoting) of a symmetric banded
    matrix, real or complex (symmetric, not Hermitian), half-bandwidth k, in the lower band
    of :func:`band_cholesky`: L's multipliers overwrite the entries below the diagonal and
    the diagonal receives 1 / D. False if a pivot |D_i| is at most 1e-14 times the largest
    entry (the test of :func:`band_factor`, magnitudes by :func:`_mag`).

    Without pivoting it exists when every leading principal submatrix is nonsingular: for
    RADAU's Newton matrices M + C / mu + K / mu^2 (M symmetric positive definite, C and K
    symmetric positive semidefinite) at real mu > 0 they are positive definite, at complex
    mu with Re mu > 0 x^H (.) x = m + c w + k w^2 (w = 1 / mu, m > 0, c, k >= 0) vanishes
    only at Re w <= 0, so they are nonsingular (:func:`.banded_newton.banded_factor`
    falls back to the LU when the pivot test fails all the same). Row by row: the unscaled
    c_ij = L_ij D_j = A_ij - sum_m c_im L_jm, then L_ij = c_ij / D_j and
    D_i = A_ii - sum_j c_ij L_ij."""
    n = B.shape[0]
    amax = 0.0
    for i in range(n):
        for d in range(k + 1):
            v = _mag(B[i, d])
            if v > amax:
                amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    for i in range(n):
        j0 = max(0, i - k)
        for j in range(j0, i):
            acc = B[i, j - i + k]
            for m in range(j0, j):
                acc -= B[i, m - i + k] * B[j, m - j + k]
            B[i, j - i + k] = acc
        dd = B[i, k]
        for j in range(j0, i):
            c = B[i, j - i + k]
            lij = c * B[j, k]
            dd -= c * lij
            B[i, j - i + k] = lij
        if not _mag(dd) > tiny:
            return False
        B[i, k] = 1.0 / dd
    return True


@kernel
def band_ldl_solve(B, k, b):
    """Solve L D L^T x = b with the factors of :func:`band_ldl`; b (n,) overwritten."""
    n = B.shape[0]
    for i in range(n):
        acc = b[i]
        for m in range(max(0, i - k), i):
            acc -= B[i, m - i + k] * b[m]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i] * B[i, k]
        for m in range(i + 1, min(n - 1, i + k) + 1):
            acc -= B[m, i - m + k] * b[m]
        b[i] = acc
