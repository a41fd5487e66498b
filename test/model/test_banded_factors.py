"""The banded path's factorizations (kernels.banded_lu, kernels.banded_newton): the banded
Cholesky of the nodal mass matrix against a dense solve and its refusal of a matrix that is
not positive definite, and RADAU5's Newton matrices built from the bands kept with the
Jacobian (Mb + Cb / mu + Kb / mu^2) equal to the augmented matrix assembled at that mu.
Also the LDL^T of the symmetric Newton matrices and the LU with threshold pivoting against
dense solves, KIN's A ordered so that its LU needs no interchanges, the LU of a block
lower triangular form by its diagonal blocks (KIN's A on a meshed beam: one block per
element), and the nodal mass matrix from its precomputed products equal to the
element-by-element reference."""
import numpy as np
import pytest

from flexarm_model import Dynamics, kernels as sk
from flexarm_model.kernels import BandedPlant, plain
from flexarm_model.kernels.banded_eom import _add_mass, _add_mass_pattern
from flexarm_model.kernels.banded_lu import (band_cholesky, band_cholesky_solve, band_factor,
                                             band_factor_blocks, band_ldl, band_solve,
                                             band_solve_blocks, band_solve_many)
from flexarm_model.models import builtin_names, load_model


def band_of(A, k):
    """A (n x n, half-bandwidth k) in band_factor's storage with kl = ku = k."""
    n = A.shape[0]
    B = np.zeros((n, 3 * k + 1))
    for i in range(n):
        for j in range(max(0, i - k), min(n, i + k + 1)):
            B[i, j - i + k] = A[i, j]
    return B


def random_band(rng, n, kl, ku, diag_scale):
    """A random n x n matrix with kl sub- and ku super-diagonals, its diagonal scaled by
    diag_scale (small: row interchanges), and its band_factor storage."""
    A = rng.standard_normal((n, n))
    A[np.subtract.outer(np.arange(n), np.arange(n)) > kl] = 0.0
    A[np.subtract.outer(np.arange(n), np.arange(n)) < -ku] = 0.0
    A[np.diag_indices(n)] *= diag_scale
    B = np.zeros((n, 2 * kl + ku + 1))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            B[i, j - i + kl] = A[i, j]
    return A, B


def spd_banded(n, k, seed):
    rng = np.random.default_rng(seed)
    L = np.tril(rng.standard_normal((n, n)))
    L[np.abs(np.subtract.outer(np.arange(n), np.arange(n))) > k // 2] = 0.0
    L[np.diag_indices(n)] = 1.0 + rng.random(n)
    A = L @ L.T          # half-bandwidth 2 (k // 2) <= k
    return A


@pytest.mark.parametrize("n, k", [(1, 0), (7, 2), (40, 5), (60, 9)])
def test_band_cholesky_solves_as_a_dense_solve(n, k):
    A = spd_banded(n, k, seed=n)
    b = np.random.default_rng(1).standard_normal(n)
    B = band_of(A, k)
    assert band_cholesky(B, k)
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - k), i + 1):
            L[i, j] = B[i, j - i + k]
    np.testing.assert_allclose(L @ L.T, A, rtol=0, atol=1e-13 * np.abs(A).max())
    x = b.copy()
    band_cholesky_solve(B, k, x)
    x_ref = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)


def test_band_cholesky_refuses_a_singular_or_indefinite_matrix():
    A = spd_banded(20, 4, seed=3)
    # singular: a row and column of zeros
    S = A.copy()
    S[9, :] = 0.0
    S[:, 9] = 0.0
    assert not band_cholesky(band_of(S, 4), 4)
    # indefinite: a negative diagonal entry on a diagonal matrix
    D = np.diag(np.r_[np.ones(10), -1.0, np.ones(9)])
    assert not band_cholesky(band_of(D, 4), 4)


@pytest.mark.parametrize("name, overrides", [
    ("cantilever_release", {"elements.beam.elements": 24}),
    ("spin_up_beam", {}),
])
def test_newton_matrix_from_the_kept_bands_is_the_augmented_matrix(name, overrides):
    M = load_model(name, overrides=overrides)
    dyn = Dynamics(M, structure="banded")
    path = dyn.banded
    rng = np.random.default_rng(0)
    q = 1e-4 * rng.standard_normal(M.n_q)
    qd = 1e-2 * rng.standard_normal(M.n_q)
    path.accelerations(q, qd, np.zeros(dyn.n_m), np.zeros(len(dyn.idx_p)))
    plant = plain(BandedPlant(float(dyn.kin.max_jump), dyn.idx_p, dyn.profile_table(),
                              path.consts))
    Jb, Sr, Sc, pr, pc = sk.banded_newton_storage(plant)
    sk.banded_keep_blocks(Jb, plant)
    bm = sk.BandedModel(*path.consts)
    for mu in (37.0, complex(21.0, 24.0)):
        S = np.zeros_like(Sc) if isinstance(mu, complex) else np.zeros_like(Sr)
        assert sk.banded_factor(Jb, mu, S, pr, plant)
        ref = np.zeros_like(S)
        sk.assemble_G(ref, bm.kg, 1.0, Jb[1], bm.mtab, bm.M_w, bm.gx, Jb[0], bm.tab,
                      bm.def_el, bm.def_loc, bm.sel, bm.gcon, True, 1.0 / mu, 1.0 / mu ** 2,
                      bm.kidx, bm.kval, bm.cidx, bm.cval, bm.eps_sel)
        # the factors of the combined bands solve the assembled matrix
        n = S.shape[0]
        G = np.zeros((n, n), dtype=S.dtype)
        for i in range(n):
            for j in range(max(0, i - bm.kg), min(n, i + bm.kg + 1)):
                G[i, j] = ref[i, j - i + bm.kg]
        b = rng.standard_normal(n).astype(S.dtype)
        x = b.copy()
        sk.band_solve(S, bm.kg, bm.kg, pr, x)
        x_ref = np.linalg.solve(G, b)
        assert np.linalg.norm(x - x_ref) <= 1e-11 * np.linalg.cond(G) * np.linalg.norm(x_ref)


def dense_of(B, kl, ku):
    n = B.shape[0]
    G = np.zeros((n, n), dtype=B.dtype)
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            G[i, j] = B[i, j - i + kl]
    return G


@pytest.mark.parametrize("n, k", [(1, 0), (7, 2), (40, 5), (60, 9)])
@pytest.mark.parametrize("z", [0.0, complex(-0.3, -0.9)])
def test_band_ldl_solves_as_a_dense_solve(n, k, z):
    """M + z K (M positive definite, K positive semidefinite; z = 1 / mu^2 of RADAU's
    complex Newton matrix, Im z != 0): L D L^T without pivoting, solved through band_solve
    (piv[0] = -1)."""
    M = spd_banded(n, k, seed=n)
    L = np.tril(np.random.default_rng(n + 1).standard_normal((n, n)))
    L[np.abs(np.subtract.outer(np.arange(n), np.arange(n))) > k // 2] = 0.0
    A = M + z * (L @ L.T)
    B = np.zeros((n, 3 * k + 1), dtype=A.dtype)
    for i in range(n):
        for j in range(max(0, i - k), min(n, i + k + 1)):
            B[i, j - i + k] = A[i, j]
    assert band_ldl(B, k)
    Lf = np.eye(n, dtype=B.dtype)
    D = np.zeros(n, dtype=B.dtype)
    for i in range(n):
        D[i] = 1.0 / B[i, k]
        for j in range(max(0, i - k), i):
            Lf[i, j] = B[i, j - i + k]
    np.testing.assert_allclose(Lf @ np.diag(D) @ Lf.T, A, rtol=0, atol=1e-12 * np.abs(A).max())
    b = np.random.default_rng(2).standard_normal(n).astype(B.dtype)
    x = b.copy()
    piv = np.zeros(n, dtype=np.int64)
    piv[0] = -1
    band_solve(B, k, k, piv, x)
    x_ref = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)


def test_band_ldl_refuses_a_singular_matrix():
    A = spd_banded(20, 4, seed=3)
    A[9, :] = 0.0
    A[:, 9] = 0.0
    assert not band_ldl(band_of(A, 4), 4)


@pytest.mark.parametrize("kl, ku", [(2, 1), (5, 2), (3, 3)])
def test_band_lu_with_threshold_pivoting_solves_as_a_dense_solve(kl, ku):
    """Entries of comparable size below the diagonal (interchanges) and a small diagonal."""
    n = 50
    rng = np.random.default_rng(kl + 10 * ku)
    A, B = random_band(rng, n, kl, ku, 1e-3)
    piv = np.zeros(n, dtype=np.int64)
    assert band_factor(B, kl, ku, piv)
    assert np.any(piv != np.arange(n))
    b = rng.standard_normal(n)
    x = b.copy()
    band_solve(B, kl, ku, piv, x)
    x_ref = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)


@pytest.mark.parametrize("dominant", [False, True])
def test_band_solve_many_gives_band_solve_column_by_column_bit_for_bit(dominant):
    """The positions norm's batched solve (six columns at once) against six calls of
    band_solve, with row interchanges (a small diagonal) and without (a dominant one)."""
    n, kl, ku = 40, 4, 2
    rng = np.random.default_rng(7 + dominant)
    A, B = random_band(rng, n, kl, ku, 1e3 if dominant else 1e-3)
    piv = np.zeros(n, dtype=np.int64)
    assert band_factor(B, kl, ku, piv)
    assert np.all(piv == np.arange(n)) == dominant
    X0 = rng.standard_normal((n, 6))
    X = X0.copy()
    ref = X.copy()
    for c in range(6):
        col = ref[:, c].copy()
        band_solve(B, kl, ku, piv, col)
        ref[:, c] = col
    band_solve_many(B, kl, ku, piv, piv[:0], X)
    assert np.array_equal(X, ref)
    np.testing.assert_allclose(A @ X, X0, rtol=0, atol=1e-9)


def random_block_band(rng, sizes, kl, ku, diag_scale):
    """A random banded matrix in block lower triangular form (diagonal blocks of the given
    sizes, no entry right of a block), its band storage and block ends (bend)."""
    n = int(sum(sizes))
    A, B = random_band(rng, n, kl, ku, diag_scale)
    ends = np.cumsum(sizes)
    bend = np.repeat(ends, sizes).astype(np.int64)
    for i in range(n):
        A[i, bend[i]:] = 0.0
        for j in range(bend[i], min(n, i + ku + 1)):
            B[i, j - i + kl] = 0.0
    return A, B, bend


@pytest.mark.parametrize("diag_scale", [1e-3, 1e3])
def test_band_lu_by_diagonal_blocks_solves_as_a_dense_solve(diag_scale):
    """band_factor_blocks pivots only inside each diagonal block (interchanges with a small
    diagonal, none with a dominant one), leaves the entries left of the blocks as in A, and
    band_solve_blocks and band_solve_many (six columns) solve as numpy.linalg.solve."""
    rng = np.random.default_rng(3)
    sizes = [3, 1, 4, 3, 3, 2, 5, 3]
    kl, ku = 5, 2
    A, B, bend = random_block_band(rng, sizes, kl, ku, diag_scale)
    n = A.shape[0]
    B0 = B.copy()
    piv = np.zeros(n, dtype=np.int64)
    assert band_factor_blocks(B, kl, ku, piv, bend)
    assert np.all(piv < bend) and np.all(piv >= np.arange(n))
    assert np.any(piv != np.arange(n)) == (diag_scale < 1)
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    block_start = np.repeat(starts, sizes)
    for i in range(n):   # left of the block: A's own entries
        for j in range(max(0, i - kl), block_start[i]):
            assert B[i, j - i + kl] == B0[i, j - i + kl]
    b = rng.standard_normal(n)
    x = b.copy()
    band_solve_blocks(B, kl, ku, piv, bend, x)
    x_ref = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)
    X0 = rng.standard_normal((n, 6))
    X = X0.copy()
    band_solve_many(B, kl, ku, piv, bend, X)
    for c in range(6):
        col = X0[:, c].copy()
        band_solve_blocks(B, kl, ku, piv, bend, col)
        assert np.array_equal(X[:, c], col)
    np.testing.assert_allclose(A @ X, X0, rtol=0, atol=1e-9 * np.linalg.cond(A))


def test_band_lu_with_one_block_is_band_factor_bit_for_bit():
    """Block ends that make one block (every row's at n) give band_factor's factors and
    band_solve's solution, bit for bit."""
    rng = np.random.default_rng(11)
    n, kl, ku = 30, 4, 2
    A, B = random_band(rng, n, kl, ku, 1e-3)
    B1, B2 = B.copy(), B.copy()
    p1, p2 = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    assert band_factor(B1, kl, ku, p1)
    assert band_factor_blocks(B2, kl, ku, p2, np.full(n, n, dtype=np.int64))
    assert np.array_equal(B1, B2) and np.array_equal(p1, p2)
    b = rng.standard_normal(n)
    x1, x2 = b.copy(), b.copy()
    band_solve(B1, kl, ku, p1, x1)
    band_solve_blocks(B2, kl, ku, p2, np.full(n, n, dtype=np.int64), x2)
    assert np.array_equal(x1, x2)


def test_kin_matrix_of_a_meshed_cantilever_has_one_diagonal_block_per_element():
    """A of a cantilever of 16 planar beams in the banded order is block lower triangular
    with 16 blocks of its node's 3 coordinates (sparse._block_ends), and KIN's factors by
    those blocks solve as a dense solve."""
    M = load_model("cantilever_release", overrides={"elements.beam.elements": 16})
    dyn = Dynamics(M, structure="banded")
    path = dyn.banded
    s = path.structure
    assert np.array_equal(s.ablk, np.repeat(np.arange(3, 49, 3), 3))
    path.accelerations(np.zeros(M.n_q), np.zeros(M.n_q), np.zeros(dyn.n_m),
                       np.zeros(len(dyn.idx_p)))
    bm = sk.BandedModel(*path.consts)
    AB = np.zeros_like(path.AB)
    sk.assemble_A(bm.DB, bm.amap, AB)
    A = dense_of(AB, s.kla, s.kua)
    for i in range(A.shape[0]):
        assert not np.any(A[i, s.ablk[i]:])
    piv = np.zeros(AB.shape[0], dtype=np.int64)
    assert band_factor_blocks(AB, s.kla, s.kua, piv, s.ablk)
    b = np.random.default_rng(2).standard_normal(A.shape[0])
    x = b.copy()
    band_solve_blocks(AB, s.kla, s.kua, piv, s.ablk, x)
    x_ref = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)


def test_kin_matrix_of_a_meshed_cantilever_factors_without_interchanges():
    """A's rows ordered by a matching of its largest entries (sparse.SparseStructure): the
    diagonal is a pivot the threshold keeps, at x0 and bent (30 times the static deflection)."""
    M = load_model("cantilever_release", overrides={"elements.beam.elements": 32})
    dyn = Dynamics(M, structure="banded")
    path = dyn.banded
    s = path.structure
    assert s.kla + s.kua <= 8
    from flexarm_model.statics import static_equilibrium
    q_static = static_equilibrium(M).q     # tip deflection 3.3 mm under the 1 N of STATIC
    for amp in (0.0, 30.0):                # straight, and bent by 0.1 m at the tip
        q = amp * q_static
        path.accelerations(q, np.zeros(M.n_q), np.zeros(dyn.n_m), np.zeros(len(dyn.idx_p)))
        bm = sk.BandedModel(*path.consts)
        AB = np.zeros_like(path.AB)
        sk.assemble_A(bm.DB, bm.amap, AB)
        A = dense_of(AB, s.kla, s.kua)
        piv = np.zeros(AB.shape[0], dtype=np.int64)
        assert band_factor(AB, s.kla, s.kua, piv)
        assert np.array_equal(piv, np.arange(AB.shape[0]))
        b = np.random.default_rng(5).standard_normal(A.shape[0])
        x = b.copy()
        band_solve(AB, s.kla, s.kua, piv, x)
        x_ref = np.linalg.solve(A, b)
        assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.cond(A) * np.linalg.norm(x_ref)


@pytest.mark.parametrize("name", builtin_names())
def test_mass_matrix_from_its_products_is_the_reference_assembly(name):
    M = load_model(name)
    dyn = Dynamics(M, structure="banded")
    path = dyn.banded
    rng = np.random.default_rng(6)
    path.accelerations(1e-2 * rng.standard_normal(M.n_q), rng.standard_normal(M.n_q),
                       np.zeros(dyn.n_m), np.zeros(len(dyn.idx_p)))
    bm = sk.BandedModel(*path.consts)
    for lower in (True, False):
        ref = np.zeros((bm.n_g, 3 * bm.kg + 1))
        _add_mass(ref, bm.kg, 1.0, bm.MB, bm.mtab, bm.M_w, bm.gx, lower)
        got = np.zeros_like(ref)
        _add_mass_pattern(got, 1.0, bm.MB, bm.mpat, lower)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14 * np.abs(ref).max())
