"""The sparse LU of KIN's constraint Jacobian (kernels.sparse_lu_factor / sparse_lu_solve).

References: dense solutions (numpy.linalg.solve) of the same systems. Checked:
full factorizations with partial pivoting on random sparse patterns, the
refactorization on a recorded pivot sequence, its threshold test (a pivot that
has become small forces a re-pivoting full factorization instead of a wrong or
unstable answer), singular matrices, and the paper arm's A at configurations
far from the one the pivot sequence came from.
"""
import numpy as np
import pytest

from flexarm_model import kernels
from flexarm_model.kinematics import Kinematics, constraint_pattern
from flexarm_model.models import load_model


def pattern_of(P):
    """(acol_ptr, acol_row) of a boolean pattern P (rows x cols)."""
    n = P.shape[1]
    ptr = np.zeros(n + 1, dtype=np.int64)
    rows = []
    for j in range(n):
        r = np.nonzero(P[:, j])[0]
        rows.extend(r)
        ptr[j + 1] = ptr[j] + len(r)
    return ptr, np.array(rows, dtype=np.int64)


def random_system(rng, n, density):
    """A random nonsingular sparse matrix with its structural pattern (a superset of the nonzeros)."""
    P = rng.random((n, n)) < density
    perm = rng.permutation(n)
    P[np.arange(n), perm] = True  # structurally nonsingular
    A = np.where(P, rng.standard_normal((n, n)), 0.0)
    A[rng.random((n, n)) < 0.1] = 0.0  # numerical zeros inside the pattern
    A[np.arange(n), perm] += 3.0  # a dominant transversal: well conditioned
    assert not np.any((A != 0.0) & ~P)
    return A, P


def factor(A, fac):
    n = A.shape[0]
    return kernels.sparse_lu_factor(np.ascontiguousarray(A), np.arange(n), np.arange(n),
                                    kernels.plain(fac))   # the type KIN passes


def solve(fac, B):
    X = np.empty_like(B)
    kernels.sparse_lu_solve(kernels.plain(fac), B.copy(), X)
    return X


@pytest.mark.parametrize("seed", range(6))
def test_full_factorization_and_refactorization_solve(seed):
    rng = np.random.default_rng(seed)
    n = 30
    A, P = random_system(rng, n, 0.12)
    if abs(np.linalg.det(A)) < 1e-8:
        pytest.skip("drew a near-singular matrix")
    fac = kernels.new_factors(n, rng.permutation(n), *pattern_of(P))
    B = rng.standard_normal((n, 4))
    assert factor(A, fac)
    assert fac[-1][1] == 1  # one full factorization
    np.testing.assert_allclose(solve(fac, B), np.linalg.solve(A, B), rtol=1e-10, atol=1e-10)
    # a nearby matrix with the same pattern: the refactorization path
    A2 = A + np.where(P, 1e-3 * rng.standard_normal((n, n)), 0.0)
    assert factor(A2, fac)
    assert fac[-1][2] == 1
    np.testing.assert_allclose(solve(fac, B), np.linalg.solve(A2, B), rtol=1e-10, atol=1e-10)


def test_small_pivot_forces_repivoting():
    # pivot sequence recorded on A, then the first pivot shrinks by 1e-6: the
    # refactorization must give up and the full factorization re-pivot
    A = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
    P = A != 0.0
    fac = kernels.new_factors(3, np.arange(3), *pattern_of(P))
    assert factor(A, fac)
    A2 = A.copy()
    A2[0, 0] = 4e-6
    assert factor(A2, fac)
    full, refac = fac[-1][1], fac[-1][2]
    assert (full, refac) == (2, 0)
    B = np.eye(3)
    X = solve(fac, B)
    np.testing.assert_allclose(A2 @ X, B, atol=1e-12)


def test_singular_matrix_is_reported():
    A = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 1.0, 1.0]])
    fac = kernels.new_factors(3, np.arange(3), *pattern_of(A != 0.0))
    assert not factor(A, fac)
    # and after a good factorization, a singular matrix on the refactor path too
    assert factor(np.eye(3) + (A != 0.0) * 0.1, fac)
    assert not factor(A, fac)


def test_paper_arm_far_from_the_recorded_pivots():
    """DF from the sparse LU equals the dense solve across the arm's workspace."""
    M = load_model("paper_manipulator")
    kin = Kinematics(M)
    rng = np.random.default_rng(3)
    sel, c = M.idx_sel, M.idx_c
    qcol, ptr, rows, blocks = constraint_pattern(M)
    fac = kernels.new_factors(len(c), qcol, ptr, rows, blocks)
    q = np.zeros(M.n_q)
    for k in range(12):
        q = q.copy()
        q[:M.n_m] = [0.1 * rng.uniform(-1, 1), 0.1 * rng.uniform(-1, 1), rng.uniform(-3, 3)]
        q[M.n_m:] = 1e-3 * rng.standard_normal(M.n_eps)
        r = kin.solve(q, second=False)
        A = r.De[np.ix_(sel, c)]
        assert kernels.sparse_lu_factor(r.De, sel, c, kernels.plain(fac))
        R = np.zeros((len(sel), M.n_q))
        R[M.n_o:] = np.eye(M.n_q)
        X = np.empty((len(c), M.n_q))
        kernels.sparse_lu_solve(kernels.plain(fac), R.copy(), X)
        np.testing.assert_allclose(X, np.linalg.solve(A, R), rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(X, r.DF[c], rtol=1e-9, atol=1e-11)


def test_pattern_covers_the_jacobian():
    """The structural pattern contains every nonzero of A at random configurations."""
    M = load_model("paper_manipulator")
    kin = Kinematics(M)
    qcol, ptr, rows, blocks = constraint_pattern(M)
    n = len(M.idx_c)
    assert sorted(qcol) == list(range(n))
    P = np.zeros((n, n), dtype=bool)
    for j in range(n):
        P[rows[ptr[j]:ptr[j + 1]], j] = True
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = np.zeros(M.n_q)
        q[:M.n_m] = [0.05 * rng.uniform(-1, 1), 0.05 * rng.uniform(-1, 1), rng.uniform(-3, 3)]
        A = kin.solve(q, second=False).De[np.ix_(M.idx_sel, M.idx_c)]
        assert not np.any((A != 0.0) & ~P)


def test_new_factors_rejects_bad_input():
    with pytest.raises(ValueError, match="permutation"):
        kernels.new_factors(3, [0, 0, 1], np.array([0, 1, 2, 3]), np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="acol_ptr"):
        kernels.new_factors(3, [0, 1, 2], np.array([0, 1, 2]), np.array([0, 1, 2]))


def pattern_matrix(M):
    """A's structural pattern (n x n bool) from constraint_pattern."""
    qcol, ptr, rows, blocks = constraint_pattern(M)
    n = len(qcol)
    P = np.zeros((n, n), dtype=bool)
    for j in range(n):
        P[rows[ptr[j]:ptr[j + 1]], j] = True
    return P, qcol, blocks


@pytest.mark.parametrize("name", ["paper_manipulator", "four_bar", "slider_crank",
                                  "spin_up_beam", "two_link_flexible"])
def test_column_order_is_block_lower_triangular(name):
    """Every entry of A lies in its column's diagonal block or a row block below it, the
    columns come block by block, and each diagonal block is square."""
    P, qcol, (rblk, sblk) = pattern_matrix(load_model(name))
    cblk = np.empty_like(sblk)
    cblk[qcol] = sblk
    i, j = np.nonzero(P)
    assert np.all(rblk[i] >= cblk[j])
    assert np.all(np.diff(sblk) >= 0)
    assert np.array_equal(np.bincount(rblk), np.bincount(cblk))


def test_block_triangular_form_of_a_known_pattern():
    """A 2 x 2 cycle below a 1 x 1 block, rows and columns shuffled: the cycle is one
    block after the single one; a structurally singular pattern is one block."""
    P = np.array([[1, 0, 0], [1, 1, 1], [1, 1, 1]], dtype=bool)
    pr, pc = np.array([2, 0, 1]), np.array([1, 2, 0])
    from flexarm_model.kinematics import block_triangular_form
    rblk, cblk = block_triangular_form(P[np.ix_(pr, pc)])
    assert list(rblk) == [1, 0, 1] and list(cblk) == [1, 1, 0]
    rblk, cblk = block_triangular_form(np.array([[1, 1], [0, 0]], dtype=bool))
    assert list(rblk) == [0, 0] and list(cblk) == [0, 0]


def test_paper_arm_pivots_inside_blocks_and_fills_less():
    """On the paper arm's A: every pivot row lies in its step's block, U has no entry
    across blocks, and L + U hold fewer entries than with pivoting over all rows in
    COLAMD's order (the order before the blocks; 696 entries then at q = 0)."""
    M = load_model("paper_manipulator")
    kin = Kinematics(M)
    sel, c = M.idx_sel, M.idx_c
    De = kin.solve(np.zeros(M.n_q), second=False).De
    P, qcol, blocks = pattern_matrix(M)
    ptr, rows = pattern_of(P)
    fac = kernels.new_factors(len(c), qcol, ptr, rows, blocks)
    assert kernels.sparse_lu_factor(De, sel, c, kernels.plain(fac))
    rblk, sblk = blocks
    perm, ucnt, uidx, lcnt = fac.perm, fac.ucnt, fac.uidx, fac.lcnt
    assert np.all(rblk[perm] == sblk)
    for j in range(len(c)):
        assert np.all(sblk[uidx[j, :ucnt[j]]] == sblk[j])
    from flexarm_model.kinematics import colamd_order
    one = kernels.new_factors(len(c), colamd_order(P), ptr, rows)
    assert kernels.sparse_lu_factor(De, sel, c, kernels.plain(one))
    blocked, before = ucnt.sum() + lcnt.sum(), one.ucnt.sum() + one.lcnt.sum()
    assert blocked < 0.9 * before, (blocked, before)
    B = np.random.default_rng(0).standard_normal((len(c), 3))
    np.testing.assert_allclose(solve(fac, B), np.linalg.solve(De[np.ix_(sel, c)], B),
                               rtol=1e-9, atol=1e-12)


def test_new_factors_rejects_blocks_of_another_shape():
    with pytest.raises(ValueError, match=r"blocks must have shape \(2, 3\), got \(3,\)"):
        kernels.new_factors(3, [0, 1, 2], np.array([0, 1, 2, 3]), np.array([0, 1, 2]),
                            np.zeros(3))


@pytest.mark.parametrize("seed", range(4))
def test_block_triangular_factors_solve_one_and_many_columns(seed):
    """A random block lower triangular system (blocks of 1 to 6 rows, rows and columns
    shuffled) ordered by block_triangular_form: the full factorization, then the
    refactorization of a nearby matrix, solve one and four right-hand sides as the dense
    solve does; only the diagonal blocks are factored."""
    from flexarm_model.kinematics import block_triangular_form, colamd_order
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 7, size=6)
    n = int(sizes.sum())
    blk = np.repeat(np.arange(len(sizes)), sizes)
    P = (rng.random((n, n)) < 0.3) & (blk[:, None] >= blk[None, :])
    P[np.arange(n), np.arange(n)] = True
    A = np.where(P, rng.standard_normal((n, n)), 0.0) + 3.0 * np.eye(n)
    pr, pc = rng.permutation(n), rng.permutation(n)
    A, P = A[np.ix_(pr, pc)], P[np.ix_(pr, pc)]
    rblk, cblk = block_triangular_form(P)
    assert rblk.max() + 1 >= len(sizes)   # at least the blocks it was built from
    pos = np.empty(n, dtype=np.int64)
    pos[colamd_order(P)] = np.arange(n)
    qcol = np.lexsort((pos, cblk))
    fac = kernels.new_factors(n, qcol, *pattern_of(P), np.stack((rblk, cblk[qcol])))
    assert factor(A, fac)
    assert fac.ocnt.sum() == np.sum(P & (rblk[:, None] != cblk[None, :]))
    for m in (1, 4):
        B = rng.standard_normal((n, m))
        np.testing.assert_allclose(solve(fac, B), np.linalg.solve(A, B), rtol=1e-10, atol=1e-10)
    A2 = A + np.where(P, 1e-3 * rng.standard_normal((n, n)), 0.0)
    assert factor(A2, fac)
    assert tuple(fac[-1][1:]) == (1, 1)   # the second one refactored
    for m in (1, 4):
        B = rng.standard_normal((n, m))
        np.testing.assert_allclose(solve(fac, B), np.linalg.solve(A2, B), rtol=1e-10, atol=1e-10)


def test_new_factors_rejects_blocks_that_are_not_block_triangular():
    """Column 0 has an entry in row 1, which the blocks put above the column's block."""
    ptr, rows = pattern_of(np.array([[1, 0], [1, 1]], dtype=bool))
    with pytest.raises(ValueError, match=r"not a block lower triangular form .*\(step 0, column 0\)"):
        kernels.new_factors(2, [0, 1], ptr, rows, [[1, 0], [1, 1]])
