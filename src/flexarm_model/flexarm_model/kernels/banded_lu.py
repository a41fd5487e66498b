"""Banded LU with partial pivoting, real or complex (LAPACK's dgbtf2 algorithm): the
factorizations of the banded path (KIN's A, the augmented eq. 13 and its Newton matrices,
:mod:`.banded_eom`, :mod:`.radau5`).

Storage of an n x n matrix with kl sub- and ku super-diagonals: B[i, j - i + kl] = A[i, j],
B of shape (n, 2 kl + ku + 1); the extra kl columns take the fill of the row interchanges.
"""
import numpy as np
from .codes import kernel


@kernel
def band_factor(B, kl, ku, piv):
    """In-place LU with partial pivoting of a banded matrix (dgbtf2); False if singular
    (a pivot column at most 1e-14 times the largest entry)."""
    n = B.shape[0]
    w = B.shape[1]
    amax = 0.0
    for i in range(n):
        for d in range(w):
            v = abs(B[i, d])
            if v > amax:
                amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    ue = kl + ku   # upper bandwidth of U
    for k in range(n):
        p = k
        vmax = abs(B[k, kl])
        last = min(n - 1, k + kl)
        for i in range(k + 1, last + 1):
            v = abs(B[i, k - i + kl])
            if v > vmax:
                vmax = v
                p = i
        piv[k] = p
        if not vmax > tiny:
            return False
        jmax = min(n - 1, k + ue)
        if p != k:
            for j in range(k, jmax + 1):
                a = B[k, j - k + kl]
                B[k, j - k + kl] = B[p, j - p + kl]
                B[p, j - p + kl] = a
        inv = 1.0 / B[k, kl]
        for i in range(k + 1, last + 1):
            f = B[i, k - i + kl] * inv
            B[i, k - i + kl] = f
            if f != 0.0:
                off = kl - i
                for j in range(k + 1, jmax + 1):
                    B[i, j + off] -= f * B[k, j - k + kl]
    return True


@kernel
def band_solve(B, kl, ku, piv, b):
    """Solve with the factors of :func:`band_factor`; b (n,) overwritten with the solution."""
    n = B.shape[0]
    ue = kl + ku
    for k in range(n):
        p = piv[k]
        if p != k:
            a = b[k]
            b[k] = b[p]
            b[p] = a
        bk = b[k]
        if bk != 0.0:
            for i in range(k + 1, min(n - 1, k + kl) + 1):
                b[i] -= B[i, k - i + kl] * bk
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, min(n - 1, i + ue) + 1):
            acc -= B[i, j - i + kl] * b[j]
        b[i] = acc / B[i, kl]


@kernel
def band_cholesky(B, k):
    """In-place Cholesky factor L (A = L L^T) of a symmetric positive definite banded matrix
    with half-bandwidth k, in :func:`band_factor`'s storage with kl = k: only the lower band
    B[i, j - i + k] = A[i, j], i - k <= j <= i, is read and overwritten with L. False if A
    is not positive definite (a pivot L_jj^2 at most 1e-14 times the largest diagonal
    entry, the test of :func:`band_factor` on the pivots of its LU)."""
    n = B.shape[0]
    amax = 0.0
    for i in range(n):
        v = abs(B[i, k])
        if v > amax:
            amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    for j in range(n):
        acc = B[j, k]
        for m in range(max(0, j - k), j):
            v = B[j, m - j + k]
            acc -= v * v
        if not acc > tiny:
            return False
        d = np.sqrt(acc)
        B[j, k] = d
        inv = 1.0 / d
        for i in range(j + 1, min(n - 1, j + k) + 1):
            acc = B[i, j - i + k]
            for m in range(max(0, i - k), j):
                acc -= B[i, m - i + k] * B[j, m - j + k]
            B[i, j - i + k] = acc * inv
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
