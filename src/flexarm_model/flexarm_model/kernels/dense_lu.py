"""Dense LU with partial pivoting (real and complex), for RADAU5's condensed Newton systems."""

from .codes import kernel


# ---------------------------------------------------------------- dense LU (real and complex)
@kernel
def _radau_lu_factor(A, piv):
    """In-place LU with partial pivoting of a real or complex square matrix; False if singular."""
    n = A.shape[0]
    amax = 0.0
    for i in range(n):
        for j in range(n):
            v = abs(A[i, j])
            if v > amax:
                amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    for k in range(n):
        p = k
        vmax = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > vmax:
                vmax = v
                p = i
        piv[k] = p
        if not vmax > tiny:
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@kernel
def _radau_lu_solve(LU, piv, b):
    """Solve with the factors of :func:`_radau_lu_factor`; b (n,) overwritten with the solution."""
    n = LU.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= LU[i, k] * b[k]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, n):
            acc -= LU[i, k] * b[k]
        b[i] = acc / LU[i, i]
