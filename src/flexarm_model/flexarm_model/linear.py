"""LINEAR: linearized equations of motion about a nominal point (paper eq. 14-18).

With mass coordinates w = W(x) (constant mass matrix M_w, gravity load f_w),
dead nodal loads f_x and x = F(q), write Phi(q) = W(F(q)) and DPhi = DW.
The residual of eq. 13 is

    r(q, q_dot, q_dd) = DPhi^T (M_w w_dd - f_w) - DF^T f_x + [0; K eps + C eps_dot] - B u,
    w_dd = DPhi q_dd + (D^2Phi q_dot) q_dot.

Its first variation about (q0, q0_dot, q0_dd) gives eq. 15,
M0 dq_dd + C0 dq_dot + (K0 + K0N + G0) dq = B du, split as in eq. 16:

* M0 = dr/dq_dd = DPhi^T M_w DPhi (eq. 10);
* C0 = dr/dq_dot = 2 DPhi^T M_w (D^2Phi q0_dot) + [0, 0; 0, C_eps]
  (Coriolis/gyroscopic and structural damping; D_x f = 0 for our dead loads);
* K0 = [0, 0; 0, K_eps], the structural stiffness (exact: the flexible
  deformations are coordinates);
* G0 = (D^2Phi)^T (M_w w0_dd - f_w) - (D^2F)^T f_x, the geometric stiffness:
  the configuration dependence of DPhi^T and DF^T loaded by the nominal
  inertia and applied forces, -(D^2F)^T [f - M x0_dd] of eq. 16 (symmetric).
  It holds the constraint (stress) forces of the rigid elongations through
  the second-order elongation, hence centrifugal and gravitational stiffening;
* K0N = DPhi^T M_w (D^2Phi q0_dd + (D^3Phi q0_dot) q0_dot), the dynamic
  stiffness (not symmetric).

M0, C0, K0 and G0 are analytic: D^2F follows from A z_jk = -((D^2 D) DF_j) DF_k
with the exact element Hessians (jets) at the KIN solution, and
D^2Phi = D^2W (DF, DF) + W_x D^2F. The D^3Phi term of K0N is the only
numerical derivative: central differences of (D^2Phi q0_dot) q0_dot with
respect to q (the formulation allows it, docs/formulation.md), needed only when q0_dot != 0.
"""
import re

import numpy as np
from scipy.linalg import eig, eigh

from .dynamics import Dynamics
from .errors import ConvergenceError, ModelError
from .invdyn import rigid_coordinates

ZERO_EIG = 1e-6
"""Eigenvalues below this fraction of the largest are rigid-body (zero) modes."""
KERNEL_TOL = 1e-9
"""Singular values of the stiffness below this fraction of the largest are numerical zeros."""

OUTPUT_KINDS = ("actuators", "deflections", "rates")
"""Output groups of :meth:`LinearModel.state_space` besides declared output points."""


class LinearModel:
    """Linearized equations of motion about one nominal point (eq. 15-16).

    ``M0 dq_dd + C0 dq_dot + (K0 + K0N + G0) dq = B du`` with dq the perturbation
    of q = (e^m, eps^m) and du that of the actuator forces.

    Attributes
    ----------
    M0, C0, K0, K0N, G0 : ndarray (n_q, n_q)
        Mass, velocity sensitivity, structural, dynamic and geometric stiffness
        (kg, N s/m, N/m in the SI units of each coordinate pair).
    B : ndarray (n_q, n_m)
        Input matrix [I; 0] (eq. 12).
    q0, q0_dot, q0_dd : ndarray (n_q,)
        Nominal point.
    names : list of str
        Names of q (actuators, then flexible deformations).
    input_names, flexible_names : list of str
    output_rows : dict
        Output point name -> (dim, n_q) matrix DF of that point (tip Jacobian).
    full : bool
        Whether C0, K0N and G0 were computed (else they are zero: eq. 17).
    t : float or None
        Time on the trajectory (s), when linearized along a plan.
    """

    def __init__(self, M0, C0, K0, K0N, G0, B, q0, q0_dot, q0_dd, names, input_names,
                 flexible_names, output_rows, full, dim, t=None):
        self.M0, self.C0, self.K0, self.K0N, self.G0, self.B = M0, C0, K0, K0N, G0, B
        self.q0, self.q0_dot, self.q0_dd = q0, q0_dot, q0_dd
        self.names, self.input_names = list(names), list(input_names)
        self.flexible_names = list(flexible_names)
        self.output_rows = dict(output_rows)
        self.full, self.dim, self.t = bool(full), int(dim), t
        self.n_q, self.n_m = B.shape
        self.n_eps = self.n_q - self.n_m

    # ------------------------------------------------------------------ matrices
    def stiffness(self, full=True):
        """Total stiffness K0 + K0N + G0 (full) or the structural K0 alone (eq. 17)."""
        return self.K0 + self.K0N + self.G0 if full else self.K0

    def damping(self, full=True):
        """C0 (full) or zero (eq. 17 drops it)."""
        return self.C0 if full else np.zeros_like(self.C0)

    def matrices(self, full=True):
        """State matrices A (2 n_q, 2 n_q) and B (2 n_q, n_m) of x = [dq, dq_dot].

        ``A = [[0, I], [-M0^-1 K, -M0^-1 C0]]``, ``B = [0; M0^-1 B]``; ``full=False``
        gives the simplified eq. 17 (C0, K0N, G0 dropped).
        """
        n = self.n_q
        Minv_K = np.linalg.solve(self.M0, self.stiffness(full))
        Minv_C = np.linalg.solve(self.M0, self.damping(full))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv_K
        A[n:, n:] = -Minv_C
        Bs = np.zeros((2 * n, self.n_m))
        Bs[n:] = np.linalg.solve(self.M0, self.B)
        return A, Bs

    # ------------------------------------------------------------------ modes
    def constrained_modes(self, stiffness="total", count=None):
        """Constrained modes (eq. 18): actuators locked, links vibrating about q0.

        ``M0^{eps eps} dq_dd + K^{eps eps} dq = 0``, undamped, without the gyroscopic
        part of C0.

        Parameters
        ----------
        stiffness : {'total', 'structural'}
            'total' uses K0 + K0N + G0 (centrifugal and gravitational stiffening,
            exact for the rotating beam); 'structural' uses K0 alone, the paper's
            literal eq. 18.
        count : int, optional
            Only the ``count`` lowest modes, by Lanczos with shift-invert
            (``scipy.sparse.linalg.eigsh``, shift just below 0: one factorization of
            K + |sigma| M0) where that is fewer than n_eps - 1; default all (dense).

        Returns
        -------
        freq_hz : ndarray (n_eps,) or (count,)
            Natural frequencies (Hz), ascending. A statically unstable mode
            (negative eigenvalue) is given a negative frequency -sqrt(-lambda)/2pi.
        shapes : ndarray (n_eps, n_eps) or (n_eps, count)
            Mode shapes in the flexible coordinates (columns, mass-normalized).
        """
        if stiffness not in ("total", "structural"):
            raise ValueError(f"unknown stiffness {stiffness!r}; valid: total, structural")
        count = _check_count(count)
        m = self.n_m
        if self.n_eps == 0:
            return np.zeros(0), np.zeros((0, 0))
        Mee = self.M0[m:, m:]
        K = self.stiffness(stiffness == "total")[m:, m:]
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(Mee))):
            raise ConvergenceError("constrained modes: the stiffness or mass matrix is not "
                                   "finite at the nominal point")
        if count is not None and count < self.n_eps - 1:
            return _lowest_constrained(K, Mee, count)
        try:
            if np.allclose(K, K.T, rtol=1e-10, atol=1e-12 * np.abs(K).max()):
                lam, V = eigh(0.5 * (K + K.T), Mee)
            else:
                lam, V = eig(K, Mee)
                lam, V = lam.real, V.real
                V = V / np.sqrt(np.abs(np.einsum("ik,ij,jk->k", V, Mee, V)))[None, :]
        except np.linalg.LinAlgError as exc:
            raise ModelError(f"constrained modes: the flexible block of the mass matrix is not "
                             f"positive definite ({exc}); every flexible deformation needs "
                             f"mass") from None
        order = np.argsort(lam)
        lam, V = lam[order], V[:, order]
        _check_resolved(lam, "constrained modes")
        freq = np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi)
        if count is not None:
            return freq[:count], V[:, :count]
        return freq, V

    def modal_coupling(self, stiffness="total", count=None):
        """Effective-mass fractions of the constrained modes seen by each actuator.

        For mass-normalized constrained modes phi_k, ``c_ik = (M0^{e eps} phi_k)_i^2 / M0^{ee}_ii``
        lies in [0, 1] (summed over k it is at most 1, since Mbar is positive
        definite). A mode with c_ik = 0 for every actuator cannot be excited
        or controlled by the actuators (eq. 17 modal condition).

        Returns
        -------
        c : ndarray (n_m, n_eps) (or (n_m, count): the ``count`` lowest modes), modes
            ordered as :meth:`constrained_modes`.
        """
        _, V = self.constrained_modes(stiffness, count)
        m = self.n_m
        P = self.M0[:m, m:] @ V
        return P ** 2 / np.diag(self.M0[:m, :m])[:, None]

    def system_modes(self, full=True, count=None):
        """System modes: eigenvalues of the full homogeneous eq. 15 (eq. 17 if not ``full``).

        Actuators free (du = 0). Each complex-conjugate pair is reported once.
        ``count``: only the ``count`` lowest, by Arnoldi with shift-invert
        (``scipy.sparse.linalg.eigs`` on (A - sigma I)^-1, one factorization of
        K + sigma C0 + sigma^2 M0 for a small negative sigma) where the model has more
        than 2 count coordinates; default all (dense).

        Returns
        -------
        freq_hz : ndarray
            |lambda| / 2 pi (Hz), ascending.
        damping : ndarray
            Damping ratios -Re(lambda)/|lambda|. Rigid-body modes (a free actuator
        without restoring force: a double zero eigenvalue) appear once with
        frequency 0 and damping NaN.
        """
        # A rigid-body mode (a free actuator without restoring force, e.g. a spinning
        # hub) is a defective double zero eigenvalue: noise delta in the stiffness (the
        # central differences of K0N, ~1e-10 relative) splits it into +-sqrt(delta).
        # Singular values of K below KERNEL_TOL |K| are that noise and are dropped here.
        count = _check_count(count)
        n = self.n_q
        K = self.stiffness(full)
        if K.any():
            U, sv, Vt = np.linalg.svd(K)
            sv[sv < KERNEL_TOL * sv[0]] = 0.0
            K = (U * sv) @ Vt
        if count is not None and 2 * count + 2 < 2 * n:
            return _lowest_system(self.M0, self.damping(full), K, count)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        try:
            A[n:, :n] = -np.linalg.solve(self.M0, K)
            A[n:, n:] = -np.linalg.solve(self.M0, self.damping(full))
        except np.linalg.LinAlgError:
            raise ModelError("system modes: the mass matrix Mbar is singular at the nominal "
                             "point; every coordinate (actuators included) needs inertia") from None
        if not np.all(np.isfinite(A)):
            raise ConvergenceError("system modes: the state matrix is not finite at the nominal "
                                   "point")
        lam = np.linalg.eigvals(A)
        scale = max(1e-300, float(np.abs(lam).max())) if lam.size else 1.0
        zero = np.abs(lam) < ZERO_EIG * scale
        n_zero = int(np.count_nonzero(zero))
        lam = lam[~zero]
        lam = lam[lam.imag >= -1e-9 * scale]
        wn = np.concatenate((np.zeros((n_zero + 1) // 2), np.abs(lam)))
        zeta = np.concatenate((np.full((n_zero + 1) // 2, np.nan), -lam.real / np.abs(lam)))
        order = np.lexsort((zeta, wn))
        if count is not None:
            order = order[:count]
        return wn[order] / (2 * np.pi), zeta[order]

    def controllability(self, stiffness="total", tol=1e-10, count=None):
        """Modal controllability of the flexible modes from the actuators (eq. 17).

        With the actuator coordinates driven directly, eq. 17 in mass-normalized
        constrained modes reads eta_k_dd + omega_k^2 eta_k = -(M0^{eps e} e_dd)^T phi_k:
        the system is controllable when every constrained mode couples to some
        actuator (and modes of equal frequency couple independently). The
        measure is min over modes k of max over actuators i of c_ik
        (:meth:`modal_coupling`), a dimensionless effective-mass fraction.
        (A PBH rank test on A, B is numerically meaningless for stiff models, whose
        eigenvalues span many decades.)

        Returns
        -------
        controllable : bool
        min_coupling : float
            NaN for a model without flexible DOFs (then trivially controllable);
            0 for a model without actuators.

        ``count``: judge the ``count`` lowest constrained modes only (see
        :meth:`constrained_modes`).
        """
        if self.n_eps == 0:
            return True, float("nan")
        if self.n_m == 0:
            return False, 0.0
        freq, V = self.constrained_modes(stiffness, count)
        c = self.modal_coupling(stiffness, count)
        worst = float(c.max(axis=0).min())
        ok = worst > tol
        P = self.M0[:self.n_m, self.n_m:] @ V
        k = 0
        while ok and k < len(freq):      # clusters of (numerically) equal frequencies
            j = k + 1
            while j < len(freq) and abs(freq[j] - freq[k]) <= 1e-6 * max(abs(freq[k]), 1e-12):
                j += 1
            if j - k > 1:
                s = np.linalg.svd(P[:, k:j], compute_uv=False)
                ok = len(s) == j - k and s[-1] > tol * max(s[0], 1e-300)
            k = j
        return bool(ok), worst

    # ------------------------------------------------------------------ state space
    def output_matrix(self, outputs=("actuators",)):
        """Output matrix C (n_y, 2 n_q) and output names for ``outputs``.

        Each entry of ``outputs`` is 'actuators' (de^m), 'deflections' (deps),
        'rates' (dq_dot) or the name of a declared output point (its position
        perturbation DF_point dq, components _x, _y[, _z]; 'tip' is the usual one).
        """
        if isinstance(outputs, str):
            outputs = (outputs,)
        n, m = self.n_q, self.n_m
        rows, names = [], []
        axes = "xyz"
        for kind in outputs:
            if kind == "actuators":
                rows.append(np.hstack((np.eye(n)[:m], np.zeros((m, n)))))
                names += self.input_names
            elif kind == "deflections":
                rows.append(np.hstack((np.eye(n)[m:], np.zeros((n - m, n)))))
                names += self.flexible_names
            elif kind == "rates":
                rows.append(np.hstack((np.zeros((n, n)), np.eye(n))))
                names += [f"{q}_dot" for q in self.names]
            elif kind in self.output_rows:
                R = self.output_rows[kind]
                rows.append(np.hstack((R, np.zeros_like(R))))
                names += [f"{kind}_{axes[i]}" for i in range(R.shape[0])]
            else:
                valid = list(OUTPUT_KINDS) + list(self.output_rows)
                raise ValueError(f"unknown output {kind!r}; valid: {', '.join(valid)}")
        C = np.vstack(rows) if rows else np.zeros((0, 2 * n))
        return C, names

    def signal_names(self, outputs=("actuators",)):
        """Sanitized (python-control) names of states, inputs and outputs."""
        _, out = self.output_matrix(outputs)
        states = self.names + [f"{q}_dot" for q in self.names]
        inputs = [f"u_{a}" for a in self.input_names]
        return _sanitize(states), _sanitize(inputs), _sanitize(out)

    def state_space(self, outputs=("actuators",), full=True):
        """python-control ``StateSpace`` of the perturbations (x = [dq, dq_dot], u = du).

        Parameters
        ----------
        outputs : sequence of str
            See :meth:`output_matrix`.
        full : bool
            Full eq. 15 (True) or the simplified eq. 17 (C0, K0N, G0 dropped).

        Returns
        -------
        control.StateSpace
            Named states (q names and ``<name>_dot``), inputs (``u_<actuator>``)
            and outputs; '.' in model names becomes '_' (python-control rule).
        """
        import control
        A, Bs = self.matrices(full)
        C, _ = self.output_matrix(outputs)
        D = np.zeros((C.shape[0], self.n_m))
        states, inputs, outs = self.signal_names(outputs)
        name = "linear" if self.t is None else f"linear_t{self.t:.4f}".replace(".", "_")
        return control.ss(A, Bs, C, D, states=states, inputs=inputs, outputs=outs, name=name)


def _check_count(count):
    if count is None:
        return None
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"count must be a positive integer (the number of lowest modes), "
                         f"got {count!r}")
    return int(count)


#: shifts of :func:`_lowest_system`, tried in turn, as fractions of the frequency scale
#: (1e-6 stalled ARPACK on the undamped cantilever, 1 s per attempt; 1e-4 converges in
#: 0.02 s there)
SYSTEM_SHIFTS = (1e-4, 1e-3, 1e-2, 1e-1)


def _top_estimate(K, M):
    """max_i K_ii / M_ii: the Rayleigh quotient of a unit coordinate, a lower bound of the
    largest eigenvalue of (K, M), the scale of the round-off checks when only the lowest
    eigenvalues are computed."""
    d = np.abs(np.diag(M))
    ok = d > 0
    return float(np.max(np.abs(np.diag(K))[ok] / d[ok])) if np.any(ok) else 0.0


def _arpack_start(n):
    """ARPACK's starting vector: fixed (seeded), so that a mode computation gives the same
    result every time. ARPACK's own default is a random vector, with which the same
    problem once stopped with its error 3 ("no shifts could be applied") and passed when
    run again."""
    return np.random.default_rng(20261220).standard_normal(n)


def _lowest_constrained(K, M, count):
    """The ``count`` lowest eigenpairs of (K, M) by eigsh (eig for a non-symmetric K) with
    shift-invert about a shift just below 0 (:meth:`LinearModel.constrained_modes`)."""
    from scipy.sparse.linalg import eigs, eigsh, ArpackError, ArpackNoConvergence
    top = _top_estimate(K, M)
    sigma = -1e-8 * max(top, 1e-300)
    v0 = _arpack_start(K.shape[0])
    try:
        if np.allclose(K, K.T, rtol=1e-10, atol=1e-12 * np.abs(K).max()):
            lam, V = eigsh(0.5 * (K + K.T), k=count, M=M, sigma=sigma, which="LM", v0=v0)
        else:
            lam, V = eigs(K, k=count, M=M, sigma=sigma, which="LM", v0=v0)
            lam, V = lam.real, V.real
    except ArpackNoConvergence:
        raise ConvergenceError(f"constrained modes: the shift-invert eigensolver did not "
                               f"converge for the {count} lowest modes") from None
    except ArpackError as exc:   # not a singular matrix: ARPACK itself stopped (e.g. error 3)
        raise ConvergenceError(f"constrained modes: the shift-invert eigensolver stopped "
                               f"for the {count} lowest modes ({exc})") from None
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        raise ModelError(f"constrained modes: K - sigma M is singular at the nominal point "
                         f"({exc}); every flexible deformation needs mass") from None
    V = V / np.sqrt(np.abs(np.einsum("ik,ij,jk->k", V, M, V)))[None, :]
    order = np.argsort(lam)
    lam, V = lam[order], V[:, order]
    _check_resolved(lam, "constrained modes", top=top)
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi), V


def _lowest_system(M, C, K, count):
    """The ``count`` lowest system modes (:meth:`LinearModel.system_modes`) by eigs on
    (A - sigma I)^-1: with A = [[0, I], [-M^-1 K, -M^-1 C]],
    (K + sigma C + sigma^2 M) z1 = -M r2 - (C + sigma M) r1 and z2 = r1 + sigma z1.
    sigma is real, negative and small against the largest frequency (the eigenvalues
    nearest it are the lowest in magnitude, exactly so for the undamped and the lightly
    damped modes): 1e-4 of it first, larger where ARPACK does not converge (a shift much
    closer to the imaginary axis than the spacing of nearly undamped pairs can stall it)."""
    from scipy.linalg import lu_factor, lu_solve
    from scipy.sparse.linalg import LinearOperator, eigs, ArpackError, ArpackNoConvergence
    n = M.shape[0]
    scale = np.sqrt(_top_estimate(K, M)) if K.any() else 1.0
    scale = max(scale, 1e-150)
    k = min(2 * count + 2, 2 * n - 2)
    for rel in SYSTEM_SHIFTS:
        sigma = -rel * scale
        P = K + sigma * C + sigma ** 2 * M
        if not np.all(np.isfinite(P)):
            raise ConvergenceError("system modes: the state matrix is not finite at the "
                                   "nominal point")
        lu = lu_factor(P, check_finite=False)
        CsM = C + sigma * M

        def op(r, lu=lu, CsM=CsM, sigma=sigma):
            r = np.asarray(r).reshape(-1)
            r1, r2 = r[:n], r[n:]
            z1 = lu_solve(lu, -(M @ r2) - CsM @ r1, check_finite=False)
            return np.concatenate((z1, r1 + sigma * z1))

        try:
            mu = eigs(LinearOperator((2 * n, 2 * n), matvec=op, dtype=float), k=k,
                      which="LM", return_eigenvectors=False, maxiter=max(500, 20 * k),
                      v0=_arpack_start(2 * n))
            break
        except (ArpackNoConvergence, ArpackError):   # error 3 (no shifts): the next shift
            continue
    else:
        raise ConvergenceError(f"system modes: the shift-invert eigensolver did not converge "
                               f"for the {count} lowest modes")
    lam = sigma + 1.0 / mu
    zero = np.abs(lam) < ZERO_EIG * scale
    n_zero = int(np.count_nonzero(zero))
    lam = lam[~zero]
    lam = lam[lam.imag >= -1e-9 * scale]
    wn = np.concatenate((np.zeros((n_zero + 1) // 2), np.abs(lam)))
    zeta = np.concatenate((np.full((n_zero + 1) // 2, np.nan), -lam.real / np.abs(lam)))
    order = np.lexsort((zeta, wn))[:count]
    return wn[order] / (2 * np.pi), zeta[order]


def _sanitize(names):
    out, seen = [], set()
    for n in names:
        s = re.sub(r"[^A-Za-z0-9_]", "_", str(n))
        base, k = s, 1
        while s in seen:
            k += 1
            s = f"{base}_{k}"
        seen.add(s)
        out.append(s)
    return out


# ---------------------------------------------------------------------------- computation
def transfer_second(mech, x, DF):
    """Full second-order transfer function D^2F (n_x, n_q, n_q) at a configuration.

    Parameters
    ----------
    x : ndarray (n_x,)
        Solved configuration F(q) (from KIN).
    DF : ndarray (n_x, n_q)
        First-order transfer function at x.

    Returns
    -------
    D2F : ndarray (n_x, n_q, n_q)
        Symmetric in the last two indices: A z_jk = -((D^2 D) DF_j) DF_k on x^c
        (eq. 8), with the exact element Hessians (jets) and A = dD^(o,m,eps)/dx^c.
    """
    n_q = mech.n_q
    _, De, jets = mech.deformations(x, second=True)
    rhs = np.zeros((mech.n_e, n_q, n_q))
    for jet, sl, cols in zip(jets, mech.def_slices, mech.el_coords):
        if jet is None:
            continue
        Dfe = DF[cols]
        rhs[sl] = np.einsum("ijk,ja,kb->iab", jet.H, Dfe, Dfe, optimize=True)
    b = rhs[mech.idx_sel].reshape(len(mech.idx_sel), n_q * n_q)
    D2F = np.zeros((mech.n_x, n_q * n_q))
    if b.size:
        A = De[np.ix_(mech.idx_sel, mech.idx_c)]
        D2F[mech.idx_c] = -np.linalg.solve(A, b)
    return D2F.reshape(mech.n_x, n_q, n_q)


def mass_second(mech, x, DF, D2F):
    """DPhi (n_w, n_q) and D^2Phi (n_w, n_q, n_q) of the mass coordinates Phi(q) = W(F(q))."""
    _, Dw, wjets = mech.mass_coordinates(x, second=True)
    DPhi = Dw @ DF
    D2Phi = np.einsum("wx,xab->wab", Dw, D2F, optimize=True)
    for n, jet in wjets.items():
        cols, sl = mech.el_coords[n], mech.mass_slices[n]
        Dfe = DF[cols]
        D2Phi[sl] += np.einsum("ijk,ja,kb->iab", jet.H, Dfe, Dfe, optimize=True)
    return DPhi, D2Phi


#: Models with more generalized coordinates than this are linearized without the
#: second-order transfer function D^2F as an (n_x, n_q, n_q) array (its memory grows as N^3:
#: 3.6 GB for a cantilever of 256 planar elements), by :func:`geometric_stiffness` and
#: :func:`second_times`; the smaller models keep the original dense evaluation.
LARGE_N_Q = 96


def _constraint_factor(mech, De):
    """Sparse LU (SuperLU) of A = dD^(o,m,eps)/dx^c (eq. 6) from the dense De."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu
    A = csc_matrix(De[np.ix_(mech.idx_sel, mech.idx_c)])
    try:
        return splu(A)
    except RuntimeError:
        raise ConvergenceError("linearization: the constraint Jacobian is singular at the "
                               "nominal point") from None


def nodal_geometric_stiffness(mech, x, g_w, f_x, jets=None, lu=None):
    """The geometric stiffness in nodal coordinates, G_x (n_x, n_x), sparse, with
    G0 = DF^T G_x DF (eq. 16) for the loads g_w on the mass coordinates and f_x on the nodes.

    With y = W_x^T g_w - f_x (W_x = dW/dx) and the adjoint A^T lambda = y^c (one sparse solve),
    y^T D^2F = -sum_e DF_e^T (sum_i lambda_i H_e,i) DF_e over the constraint rows
    (eq. 8 contracted), so

        G_x = sum_e P_e^T (sum_i g_w,i HW_e,i - sum_i lambda_i HD_e,i) P_e,

    element by element (P_e selects the element's nodal coordinates): the same
    G0 = (D^2Phi)^T g_w - (D^2F)^T f_x as :func:`linearize` forms from D^2F, without the
    (n_x, n_q, n_q) array.

    Parameters
    ----------
    x : ndarray (n_x,)
        Solved configuration (KIN).
    g_w : ndarray (n_w,)
        M_w w_dd - f_w at the nominal point (N).
    f_x : ndarray (n_x,)
        Dead nodal loads (N).
    jets, lu : optional
        The element jets with Hessians at x and the sparse LU of A there (formed if not
        given).

    Returns
    -------
    scipy.sparse.csr_matrix (n_x, n_x)
    """
    from scipy.sparse import coo_matrix
    if jets is None:
        _, De, jets = mech.deformations(x, second=True)
        lu = lu or _constraint_factor(mech, De)
    _, Dw, wjets = mech.mass_coordinates(x, second=True)
    y = Dw.T @ g_w - f_x
    lam = np.zeros(mech.n_e)
    if len(mech.idx_c):
        lam[mech.idx_sel] = lu.solve(y[mech.idx_c], trans="T")
    rows, cols, vals = [], [], []
    for n, (jet, sl, c) in enumerate(zip(jets, mech.def_slices, mech.el_coords)):
        H = None
        if jet is not None and np.any(lam[sl]):
            H = -np.einsum("i,ijk->jk", lam[sl], jet.H)
        if n in wjets:
            Hw = np.einsum("i,ijk->jk", g_w[mech.mass_slices[n]], wjets[n].H)
            H = Hw if H is None else H + Hw
        if H is None:
            continue
        c = np.asarray(c)
        rows.append(np.repeat(c, len(c)))
        cols.append(np.tile(c, len(c)))
        vals.append(H.ravel())
    if not rows:
        return coo_matrix((mech.n_x, mech.n_x)).tocsr()
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(mech.n_x, mech.n_x)).tocsr()


def second_times(mech, x, DF, v, jets, lu):
    """(D^2F v) (n_x, n_q) and (D^2Phi v) (n_w, n_q): the second-order transfer functions
    contracted with one vector v (n_q,) (eq. 8 with n_q right-hand sides), without D^2F."""
    n_q = mech.n_q
    a = DF @ v
    rhs = np.zeros((mech.n_e, n_q))
    for jet, sl, c in zip(jets, mech.def_slices, mech.el_coords):
        if jet is not None:
            rhs[sl] = np.einsum("ijk,j,kb->ib", jet.H, a[c], DF[c], optimize=True)
    D2Fv = np.zeros((mech.n_x, n_q))
    if len(mech.idx_c):
        D2Fv[mech.idx_c] = -lu.solve(np.ascontiguousarray(rhs[mech.idx_sel]))
    _, Dw, wjets = mech.mass_coordinates(x, second=True)
    D2Phiv = Dw @ D2Fv
    for n, jet in wjets.items():
        c = mech.el_coords[n]
        D2Phiv[mech.mass_slices[n]] += np.einsum("ijk,j,kb->ib", jet.H, a[c], DF[c],
                                                 optimize=True)
    return D2Fv, D2Phiv


def _linearize_large(mech, kin, q0, qd, qdd, K0, B, rows, t, dyn, fd_step):
    """:func:`linearize` (full) for a large model: the same matrices from the contracted
    second-order terms (:func:`nodal_geometric_stiffness`, :func:`second_times`)."""
    n_m = mech.n_m
    DF = kin.DF
    _, De, jets = mech.deformations(kin.x, second=True)
    lu = _constraint_factor(mech, De)
    _, Dw, _ = mech.mass_coordinates(kin.x)
    DPhi = Dw @ DF
    MDPhi = mech.M_w @ DPhi
    M0 = DPhi.T @ MDPhi
    if np.any(qd):
        _, D2Phi_qd = second_times(mech, kin.x, DF, qd, jets, lu)
        b_w = D2Phi_qd @ qd
    else:
        D2Phi_qd = np.zeros((mech.n_w, mech.n_q))
        b_w = np.zeros(mech.n_w)
    g_w = mech.M_w @ (DPhi @ qdd + b_w) - mech.f_w
    Gx = nodal_geometric_stiffness(mech, kin.x, g_w, mech.f_x, jets, lu)
    G0 = DF.T @ (Gx @ DF)
    G0 = 0.5 * (G0 + G0.T)
    C0 = 2.0 * MDPhi.T @ D2Phi_qd
    C0[n_m:, n_m:] += mech.C_eps
    if np.any(qdd):
        dbw = second_times(mech, kin.x, DF, qdd, jets, lu)[1]
    else:
        dbw = np.zeros((mech.n_w, mech.n_q))
    if np.any(qd):
        dbw = dbw + _d_convective(dyn, q0, qd, fd_step)
    K0N = MDPhi.T @ dbw
    return LinearModel(M0, C0, K0, K0N, G0, B, q0, qd, qdd, mech.q_names, mech.input_names,
                       mech.flexible_names, rows, True, mech.dim, t)


def _vec(name, v, n):
    a = np.zeros(n) if v is None else np.asarray(v, float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} has shape {np.shape(v)}, expected ({n},) = mechanism.n_q")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite")
    return a


def linearize(mech, q0, q0_dot=None, q0_dd=None, full=True, t=None, fd_step=1e-5, dyn=None,
              large=None):
    """Linearize eq. 13 about (q0, q0_dot, q0_dd): the matrices of eq. 15-16.

    Parameters
    ----------
    mech : Mechanism
    q0, q0_dot, q0_dd : array_like (n_q,)
        Nominal coordinates, rates and accelerations (SI). Nonzero flexible
        values (eps0 != 0) are allowed.
    full : bool
        Compute C0, K0N and G0 (True) or only M0 and K0 (eq. 17, faster).
    t : float, optional
        Time on the trajectory (s), stored in the model.
    fd_step : float
        Central-difference step in q for the D^3Phi term of K0N (m or rad).
    large : bool, optional
        Form the second-order terms contracted (:func:`nodal_geometric_stiffness`,
        :func:`second_times`: memory O(n_q^2), no D^2F array) instead of from the full
        D^2F (n_x, n_q, n_q). Default: contracted when n_q > ``LARGE_N_Q``. Both give
        the same matrices to round-off.

    Returns
    -------
    LinearModel

    Raises
    ------
    ConvergenceError, SingularConfigurationError
        KIN fails at q0.
    """
    n_q, n_m = mech.n_q, mech.n_m
    q0 = _vec("q0", q0, n_q)
    qd = _vec("q0_dot", q0_dot, n_q)
    qdd = _vec("q0_dd", q0_dd, n_q)
    dyn = dyn or Dynamics(mech, kin_tol=1e-12)
    kin = dyn.kin.solve(q0, qd, second=True)
    K0 = np.zeros((n_q, n_q))
    K0[n_m:, n_m:] = mech.K_eps
    B = np.zeros((n_q, n_m))
    B[:n_m] = np.eye(n_m)
    rows = {name: kin.DF[mech.nodes[p].index].copy() for name, p in mech.outputs.items()}
    Mw = mech.M_w
    if not full:
        _, Dw, _ = mech.mass_coordinates(kin.x)
        DPhi = Dw @ kin.DF
        M0 = DPhi.T @ Mw @ DPhi
        Z = np.zeros((n_q, n_q))
        return LinearModel(M0, Z.copy(), K0, Z.copy(), Z.copy(), B, q0, qd, qdd, mech.q_names,
                           mech.input_names, mech.flexible_names, rows, False, mech.dim, t)
    if large is None:
        large = n_q > LARGE_N_Q
    if large:
        return _linearize_large(mech, kin, q0, qd, qdd, K0, B, rows, t, dyn, fd_step)
    D2F = transfer_second(mech, kin.x, kin.DF)
    DPhi, D2Phi = mass_second(mech, kin.x, kin.DF, D2F)
    MDPhi = Mw @ DPhi
    M0 = DPhi.T @ MDPhi
    b_w = np.einsum("wab,a,b->w", D2Phi, qd, qd)
    w_dd = DPhi @ qdd + b_w
    g_w = Mw @ w_dd - mech.f_w
    G0 = np.einsum("w,wab->ab", g_w, D2Phi) - np.einsum("x,xab->ab", mech.f_x, D2F)
    G0 = 0.5 * (G0 + G0.T)
    C0 = 2.0 * MDPhi.T @ np.einsum("wab,a->wb", D2Phi, qd)
    C0[n_m:, n_m:] += mech.C_eps
    dbw = np.einsum("wab,b->wa", D2Phi, qdd)
    if np.any(qd):
        dbw = dbw + _d_convective(dyn, q0, qd, fd_step)
    K0N = MDPhi.T @ dbw
    return LinearModel(M0, C0, K0, K0N, G0, B, q0, qd, qdd, mech.q_names, mech.input_names,
                       mech.flexible_names, rows, True, mech.dim, t)


def _d_convective(dyn, q0, qd, h):
    """d/dq of w's convective acceleration (D^2Phi q_dot) q_dot at fixed q_dot: (n_w, n_q)."""
    n_q = len(q0)
    out = None
    for k in range(n_q):
        hk = h * max(1.0, abs(q0[k]))
        qp, qm = q0.copy(), q0.copy()
        qp[k] += hk
        qm[k] -= hk
        bp = dyn.terms(qp, qd).b_w
        bm = dyn.terms(qm, qd).b_w
        if out is None:
            out = np.empty((len(bp), n_q))
        out[:, k] = (bp - bm) / (2 * hk)
    dyn.kin.solve(q0, qd)  # leave the predictor at the nominal point
    return out if out is not None else np.zeros((0, n_q))


def linearize_plan(mech, plan, t, full=True, dyn=None):
    """Linearize about the nominal of a plan at time t (s), eps = 0.

    ``plan`` is anything with ``nominal_actuators(t) -> (e0, e0_dot, e0_dd)``: the plan
    table the nodes exchange (:class:`~flexarm_model.plan_table.PlanTable`) or an INVDYN
    :class:`~flexarm_model.invdyn.Plan`.
    """
    e, ed, edd = plan.nominal_actuators(t)
    q0, qd, qdd = (rigid_coordinates(mech, v) for v in (e, ed, edd))
    return linearize(mech, q0, qd, qdd, full=full, t=float(t), dyn=dyn)


__all__ = ["LinearModel", "linearize", "linearize_plan", "transfer_second", "mass_second",
           "nodal_geometric_stiffness", "second_times"]


#: Eigenvalues of a modal problem smaller than this fraction of the largest one are
#: below the resolution of the double-precision eigenproblem (their sign is noise).
EIG_RESOLUTION = 1e-10


def _check_resolved(lam, what, top=None):
    """Raise if eigenvalues are not finite, or negative at the noise level.

    A negative eigenvalue is a statically unstable mode (a negative frequency) only when
    it is resolved; one smaller in magnitude than EIG_RESOLUTION x the largest is the
    round-off of a stiffness spread over more than 1/EIG_RESOLUTION, not a result.
    """
    if not np.all(np.isfinite(lam)):
        raise ConvergenceError(f"{what}: eigenvalues are not finite")
    if lam.size == 0:
        return
    top = max(float(np.abs(lam).max()), top or 0.0)
    noise = (lam < 0) & (-lam <= EIG_RESOLUTION * top)
    if np.any(noise):
        k = int(np.flatnonzero(noise)[0])
        raise ConvergenceError(
            f"{what}: eigenvalue {lam[k]:.3g} 1/s^2 is negative at the round-off level of the "
            f"largest ({top:.3g} 1/s^2): the stiffness of the model spreads over more than "
            f"{1 / EIG_RESOLUTION:.0e} : 1, beyond double precision; check the sections and "
            f"lengths")
