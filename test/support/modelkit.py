"""Shared tools of the flexarm_model physics tests (test/model).

Independent of the core on purpose: rigid motions use scipy's rotation
matrices and a hand-written Hamilton product, finite differences are plain
central differences. Mechanisms are built with the public Python API.

Importable as ``modelkit`` because pytest (rootdir import mode "prepend")
puts this directory on sys.path for the test modules next to it.
"""
import numpy as np
from scipy.spatial.transform import Rotation

from flexarm_model import Mechanism
from flexarm_model.elements import (NodeInertia, PlanarBeam, PlanarHinge, PointMass, SliderTruss,
                                    SpatialBeam, SpatialHinge)

# ---------------------------------------------------------------- finite differences
#: central-difference step for first derivatives of O(1) smooth functions: the
#: truncation error is |f'''| h^2 / 6 ~ 1e-10 and the rounding error eps |f| / h ~ 1e-11.
H_FD = 1e-5
#: tolerance for a central difference with step H_FD (100 x the error estimate above);
#: an analytic derivative that is wrong in any entry misses by O(1).
TOL_FD = 1e-7


def central_jacobian(f, x, h=H_FD):
    """Central-difference Jacobian of f: R^n -> R^m (or of an array-valued f) at x.

    Returns an array of shape f(x).shape + (n,).
    """
    x = np.asarray(x, float)
    cols = []
    for j in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((np.asarray(f(xp)) - np.asarray(f(xm))) / (2 * h))
    return np.stack(cols, axis=-1)


# ---------------------------------------------------------------- rotations
def quat_mul(a, b):
    """Hamilton product a (x) b of Euler parameters (l0, l1, l2, l3): R(a b) = R(a) R(b)."""
    a0, av = a[0], np.asarray(a[1:])
    b0, bv = b[0], np.asarray(b[1:])
    return np.concatenate(([a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)))


def quat_matrix(lam):
    """Rotation matrix of unit Euler parameters via scipy (scalar-last convention there)."""
    lam = np.asarray(lam, float)
    return Rotation.from_quat([lam[1], lam[2], lam[3], lam[0]]).as_matrix()


def random_quaternion(rng):
    """Uniformly distributed unit Euler parameters."""
    lam = rng.normal(size=4)
    return lam / np.linalg.norm(lam)


def rotation_about(axis, angle):
    """Unit Euler parameters of a rotation by ``angle`` (rad) about ``axis``."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def rigid_motion(xe, slots, dim, rot, trans):
    """Apply a rigid motion to an element's nodal coordinates.

    Points: p -> Q p + t. Frames: spatial lam -> rot (x) lam (Hamilton product);
    planar phi -> phi + rot. ``rot`` is unit Euler parameters (dim 3) or an angle (dim 2).
    """
    out = np.array(xe, float)
    i = 0
    if dim == 3:
        Q = quat_matrix(rot)
    else:
        Q = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    for kind in slots:
        if kind == "point":
            out[i:i + dim] = Q @ xe[i:i + dim] + trans
            i += dim
        elif dim == 3:
            out[i:i + 4] = quat_mul(rot, xe[i:i + 4])
            i += 4
        else:
            out[i] = xe[i] + rot
            i += 1
    return out


def rigid_velocity(xe_dot, slots, dim, rot):
    """Velocities under the same constant rigid motion: point velocities rotate,
    Euler-parameter rates go to rot (x) lam_dot, planar angle rates are unchanged."""
    if dim == 3:
        return rigid_motion(xe_dot, slots, dim, rot, np.zeros(dim))
    out = np.array(xe_dot, float)
    Q = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    i = 0
    for kind in slots:
        if kind == "point":
            out[i:i + 2] = Q @ xe_dot[i:i + 2]
            i += 2
        else:
            i += 1
    return out


def perturb(xe, slots, dim, rng, scale, normalize=True):
    """Random nearby configuration; spatial Euler parameters renormalized if ``normalize``."""
    out = np.array(xe, float) + scale * rng.normal(size=len(xe))
    i = 0
    for kind in slots:
        n = dim if kind == "point" else (4 if dim == 3 else 1)
        if kind == "frame" and dim == 3 and normalize:
            out[i:i + 4] /= np.linalg.norm(out[i:i + 4])
        i += n
    return out


def random_reference(slots, dim, rng, length=1.0):
    """Random reference coordinates: points spread over ``length``, arbitrary frame orientations."""
    parts = []
    for kind in slots:
        if kind == "point":
            parts.append(length * rng.normal(size=dim))
        elif dim == 3:
            parts.append(random_quaternion(rng))
        else:
            parts.append([rng.uniform(-np.pi, np.pi)])
    return np.concatenate(parts)


# ---------------------------------------------------------------- KIN continuation
def solve_marching(kin, q, q_dot=None, max_step=0.2):
    """Solve KIN at q by continuation from the reference configuration.

    Steps of at most ``max_step`` in every q component, so that the assembly
    branch is the reference one: Newton after a large jump in q may converge to
    another solution of D(x) = (0, q), e.g. a rigid link with its chord reversed.
    """
    q = np.asarray(q, float)
    kin.reset()
    n = max(1, int(np.ceil(np.abs(q).max() / max_step))) if q.size else 1
    for s in np.linspace(0.0, 1.0, n + 1)[1:-1]:
        kin.solve(s * q, second=False)
    return kin.solve(q, q_dot)


# ---------------------------------------------------------------- mechanisms
def four_bar(a=0.3, b=1.0, c=0.8, d=1.0, theta2_0=np.pi / 3):
    """Planar crank-rocker: ground A = (0, 0), D = (d, 0); crank AB (a), coupler BC (b),
    rocker DC (c). Rigid planar beams, crank hinge "crank" is the input, the other
    hinges are released. Reference crank angle theta2_0 (rad); the assembly is the
    open branch (C above the ground line). Returns (mechanism, reference angles).
    """
    B = a * np.array([np.cos(theta2_0), np.sin(theta2_0)])
    D = np.array([d, 0.0])
    # C: intersection of the circles |C - B| = b, |C - D| = c, upper branch
    L = np.linalg.norm(D - B)
    u = (D - B) / L
    s = (b * b - c * c + L * L) / (2 * L)
    h = np.sqrt(b * b - s * s)
    C = B + s * u + h * np.array([-u[1], u[0]])
    if C[1] < 0:
        C = B + s * u - h * np.array([-u[1], u[0]])
    th3 = np.arctan2(*(C - B)[::-1])
    th4 = np.arctan2(*(C - D)[::-1])
    M = Mechanism(dim=2, name="four_bar")
    M.add_point("A", (0, 0), fixed=True)
    M.add_point("D", D, fixed=True)
    M.add_frame("gA", 0.0, fixed=True)
    M.add_frame("gD", 0.0, fixed=True)
    M.add_point("B", B)
    M.add_point("C", C)
    for f in ("fA", "fB1", "fB2", "fC1", "fC2", "fD"):
        M.add_frame(f, 0.0)
    M.add_element(PlanarBeam("crank", ("A", "fA", "B", "fB1"), 2))
    M.add_element(PlanarBeam("coupler", ("B", "fB2", "C", "fC1"), 2))
    M.add_element(PlanarBeam("rocker", ("D", "fD", "C", "fC2"), 2))
    M.add_element(PlanarHinge("hA", ("gA", "fA"), 2), roles={"rotation": ("input", "crank")})
    M.add_element(PlanarHinge("hB", ("fB1", "fB2"), 2), roles={"rotation": ("released", "hB")})
    M.add_element(PlanarHinge("hC", ("fC1", "fC2"), 2), roles={"rotation": ("released", "hC")})
    M.add_element(PlanarHinge("hD", ("gD", "fD"), 2), roles={"rotation": ("released", "hD")})
    M.finalize()
    return M, {"theta2": theta2_0, "theta3": th3, "theta4": th4}


def spatial_arm(flexible=True):
    """A spatial closed-loop arm in the style of the paper's manipulator.

    Base hinge about z (input "e3") at the fixed point O; a rigid base post O-G
    turning with it; shoulder hinge about y (released) at O; link 1 of two beams
    O-M-B; hydraulic cylinder G-M (slider-truss, input "e1"); elbow hinge about
    y at B (input "e2"); link 2 B-T. With ``flexible`` the links' bending and link
    2's torsion are flexible deformations. Point masses at M, B, T and a nodal
    inertia at T give every coordinate mass.
    """
    M = Mechanism(dim=3, gravity=(0, 0, -9.81), name="spatial_arm")
    M.add_point("O", (0, 0, 0), fixed=True)
    M.add_frame("fO", fixed=True)
    M.add_frame("f0")
    M.add_frame("f1")
    M.add_point("G", (0.05, 0.0, -0.4))
    M.add_frame("fG")
    M.add_point("Mid", (0.5, 0.0, 0.1))
    M.add_frame("fM")
    M.add_point("B", (1.0, 0.0, 0.2))
    M.add_frame("fB")
    M.add_frame("fB2")
    M.add_point("T", (1.6, 0.1, 0.0))
    M.add_frame("fT")
    sec = dict(EA=2e7, GJ=1e4, EIy=2e4, EIz=3e4, rhoA=2.0)
    M.add_element(SpatialHinge("h0", ("fO", "f0"), axis=(0, 0, 1)), roles={"rotation": ("input", "e3")})
    M.add_element(SpatialBeam("post", ("O", "f0", "G", "fG"), orientation=(1, 0, 0)))
    M.add_element(SpatialHinge("h1", ("f0", "f1"), axis=(0, 1, 0)), roles={"rotation": ("released", "h1")})
    flex1 = {"bending_xz_p": "flexible", "bending_xz_q": "flexible"} if flexible else {}
    flex2 = ({"torsion": "flexible", "bending_xz_p": "flexible", "bending_xz_q": "flexible",
              "bending_xy_p": "flexible", "bending_xy_q": "flexible"} if flexible else {})
    l1a = M.add_element(SpatialBeam("l1a", ("O", "f1", "Mid", "fM"), orientation=(0, 1, 0)),
                        roles={k: (v, f"l1a.{k}") for k, v in flex1.items()})
    l1b = M.add_element(SpatialBeam("l1b", ("Mid", "fM", "B", "fB"), orientation=(0, 1, 0)),
                        roles={k: (v, f"l1b.{k}") for k, v in flex1.items()})
    M.add_element(SliderTruss("cyl", ("G", "Mid"), 3), roles={"elongation": ("input", "e1")})
    M.add_element(SpatialHinge("h2", ("fB", "fB2"), axis=(0, 1, 0)), roles={"rotation": ("input", "e2")})
    l2 = M.add_element(SpatialBeam("l2", ("B", "fB2", "T", "fT"), orientation=(0, 1, 0)),
                       roles={k: (v, f"l2.{k}") for k, v in flex2.items()})
    for b in (l1a, l1b, l2):
        b.set_section(**sec)
    M.add_element(PointMass("mMid", ("Mid",), 3, m=1.5))
    M.add_element(PointMass("mB", ("B",), 3, m=2.0))
    M.add_element(PointMass("mT", ("T",), 3, m=1.0))
    M.add_element(NodeInertia("JT", ("fT",), 3, J=np.diag([0.02, 0.03, 0.04])))
    M.add_load("T", (0.0, 5.0, -10.0))
    M.add_output("tip", "T")
    M.finalize()
    return M


class PendulumData:
    """Parameters of a (double) pendulum model for the closed-form references."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def pendulum_chain(n_links=2, spatial=False, g=9.81, L=(0.9, 0.7), m=(1.3, 0.8),
                   J=(0.05, 0.03), beta=(-0.4, 0.6), azimuth=0.7, rng=None):
    """Planar (dim 2) or spatial (Euler parameters, spatial hinges) rigid pendulum chain.

    Link k (length L[k], rigid beam) carries a point mass m[k] at its end and a
    nodal inertia at its end frame; hinge k (input ``e{k+1}``, torque driven)
    joins it to the previous link (or the ground at O). Reference absolute link
    angles beta[k] (rad) from the horizontal. The spatial chain swings in the
    vertical plane spanned by d0 = (cos az, sin az, 0) and e_z, about the hinge
    axis n = d0 x e_z; a right-hand rotation about n turns d0 towards e_z, so the
    angles mean the same as in the planar case. Spatial inertias are random
    tensors (``rng``) whose component n^T J n about the axis equals J[k].
    Returns (mechanism, PendulumData).
    """
    L, m, J, beta = (tuple(v[:n_links]) for v in (L, m, J, beta))
    if spatial:
        d0 = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
        ez = np.array([0.0, 0.0, 1.0])
        n = np.cross(d0, ez)
        M = Mechanism(dim=3, gravity=(0, 0, -g), name=f"spatial_pendulum{n_links}")
        to_world = lambda u, v: u * d0 + v * ez  # noqa: E731
        M.add_point("O", (0, 0, 0), fixed=True)
        M.add_frame("g0", fixed=True)
    else:
        M = Mechanism(dim=2, gravity=(0, -g), name=f"pendulum{n_links}")
        to_world = lambda u, v: np.array([u, v])  # noqa: E731
        M.add_point("O", (0, 0), fixed=True)
        M.add_frame("g0", 0.0, fixed=True)
    prev_point, prev_frame, pos = "O", "g0", np.zeros(2)
    for k in range(n_links):
        pos = pos + L[k] * np.array([np.cos(beta[k]), np.sin(beta[k])])
        p, fs, fe = f"P{k + 1}", f"s{k + 1}", f"t{k + 1}"
        M.add_point(p, to_world(*pos))
        M.add_frame(fs)
        M.add_frame(fe)
        if spatial:
            M.add_element(SpatialHinge(f"h{k + 1}", (prev_frame, fs), axis=n),
                          roles={"rotation": ("input", f"e{k + 1}")})
            M.add_element(SpatialBeam(f"link{k + 1}", (prev_point, fs, p, fe), orientation=n))
            # random tensor with n^T J n = J[k]: J0 PSD, scaled along n
            Jt = _inertia_with_axis_component(rng, n, J[k])
            M.add_element(NodeInertia(f"J{k + 1}", (fe,), 3, J=Jt))
        else:
            M.add_element(PlanarHinge(f"h{k + 1}", (prev_frame, fs), 2),
                          roles={"rotation": ("input", f"e{k + 1}")})
            M.add_element(PlanarBeam(f"link{k + 1}", (prev_point, fs, p, fe), 2))
            M.add_element(NodeInertia(f"J{k + 1}", (fe,), 2, J=J[k]))
        M.add_element(PointMass(f"m{k + 1}", (p,), M.dim, m=m[k]))
        prev_point, prev_frame = p, fe
    M.add_output("tip", prev_point)
    M.finalize()
    return M, PendulumData(n=n_links, g=g, L=L, m=m, J=J, beta=beta)


def _inertia_with_axis_component(rng, n, Jn):
    """A physical (triangle-inequality) inertia tensor with n^T J n = Jn."""
    rng = rng or np.random.default_rng(0)
    a = rng.uniform(0.5, 1.0, size=3)
    Jd = np.array([a[1]**2 + a[2]**2, a[0]**2 + a[2]**2, a[0]**2 + a[1]**2])
    R = quat_matrix(random_quaternion(rng))
    J = R @ np.diag(Jd) @ R.T
    return J * (Jn / (n @ J @ n))


def pendulum_lagrange(p, q, q_dot, u):
    """Closed-form q_dd of the rigid pendulum chain (Lagrange's equations).

    Absolute angles phi = S q + beta with S lower-triangular ones (relative hinge
    angles q). For two links (e.g. Goldstein, Classical Mechanics, sec. 1.6;
    Spong, Hutchinson, Vidyasagar, Robot Modeling and Control, sec. 7.4):

        T = (m1 + m2) L1^2 phi1'^2 / 2 + m2 L2^2 phi2'^2 / 2
            + m2 L1 L2 phi1' phi2' cos(phi1 - phi2) + (J1 phi1'^2 + J2 phi2'^2) / 2,
        V = (m1 + m2) g L1 sin phi1 + m2 g L2 sin phi2,

    M_abs phi'' + c + G = Q with c = m2 L1 L2 sin(phi1 - phi2) (phi2'^2, -phi1'^2),
    G = ((m1 + m2) g L1 cos phi1, m2 g L2 cos phi2); hinge torques u act on the
    relative angles, so Q = S^-T u = (u1 - u2, u2).
    """
    S = np.tril(np.ones((p.n, p.n)))
    phi = S @ q + np.asarray(p.beta)
    w = S @ q_dot
    if p.n == 1:
        (L1,), (m1,), (J1,) = p.L, p.m, p.J
        Mabs = np.array([[m1 * L1 ** 2 + J1]])
        rhs = u - np.array([m1 * p.g * L1 * np.cos(phi[0])])
    else:
        (L1, L2), (m1, m2), (J1, J2) = p.L, p.m, p.J
        c12 = np.cos(phi[0] - phi[1])
        s12 = np.sin(phi[0] - phi[1])
        Mabs = np.array([[(m1 + m2) * L1 ** 2 + J1, m2 * L1 * L2 * c12],
                         [m2 * L1 * L2 * c12, m2 * L2 ** 2 + J2]])
        c = m2 * L1 * L2 * s12 * np.array([w[1] ** 2, -w[0] ** 2])
        G = np.array([(m1 + m2) * p.g * L1 * np.cos(phi[0]), m2 * p.g * L2 * np.cos(phi[1])])
        Q = np.array([u[0] - u[1], u[1]])
        rhs = Q - c - G
    return np.linalg.solve(Mabs @ S, rhs)


def pendulum_energy(p, q, q_dot):
    """Closed-form T + V of the rigid pendulum chain (see :func:`pendulum_lagrange`)."""
    S = np.tril(np.ones((p.n, p.n)))
    phi = S @ q + np.asarray(p.beta)
    w = S @ q_dot
    T, V, vel, y = 0.0, 0.0, np.zeros(2), 0.0
    for k in range(p.n):
        vel = vel + p.L[k] * w[k] * np.array([-np.sin(phi[k]), np.cos(phi[k])])
        y = y + p.L[k] * np.sin(phi[k])
        T += 0.5 * p.m[k] * vel @ vel + 0.5 * p.J[k] * w[k] ** 2
        V += p.m[k] * p.g * y
    return T + V


def cantilever(n_el, L=1.0, EIy=1.0, EIz=1.0, EA=None, GJ=None, rhoA=None, load=None,
               flexible=("bending_xz_p", "bending_xz_q"), damping=None):
    """Straight spatial-beam cantilever along x, clamped at x = 0 (point and frame fixed).

    ``n_el`` equal SpatialBeam elements (orientation e_y, so bending_xz is
    governed by EIy and bending_xy by EIz); the named deformations of every
    element are flexible, the others rigid. ``load``: tip force (N), world axes.
    ``damping``: stiffness-proportional coefficient alpha (s), sigma_d = alpha S e_dot.
    Nodes N0 ... N{n_el} with frames f0 ... f{n_el}; output "tip".
    """
    M = Mechanism(dim=3, name=f"cantilever{n_el}")
    xs = np.linspace(0.0, L, n_el + 1)
    for k, xk in enumerate(xs):
        M.add_point(f"N{k}", (xk, 0.0, 0.0), fixed=(k == 0))
        M.add_frame(f"f{k}", fixed=(k == 0))
    sec = {k: v for k, v in dict(EA=EA, GJ=GJ, EIy=EIy, EIz=EIz, rhoA=rhoA).items() if v is not None}
    for k in range(n_el):
        b = M.add_element(SpatialBeam(f"b{k}", (f"N{k}", f"f{k}", f"N{k + 1}", f"f{k + 1}"),
                                      orientation=(0, 1, 0)),
                          roles={d: ("flexible", f"b{k}.{d}") for d in flexible})
        b.set_section(**sec)
        if damping:
            b.set_damping(damping)
    if load is not None:
        M.add_load(f"N{n_el}", load)
    M.add_output("tip", f"N{n_el}")
    M.finalize()
    return M


def pendulum_inverse(p, q, q_dot, q_dd):
    """Closed-form hinge torques u realizing q_dd (inverse of :func:`pendulum_lagrange`):
    u = S^T (M_abs S q_dd + c + G)."""
    S = np.tril(np.ones((p.n, p.n)))
    phi = S @ q + np.asarray(p.beta)
    w = S @ q_dot
    (L1, L2), (m1, m2), (J1, J2) = p.L, p.m, p.J
    c12, s12 = np.cos(phi[0] - phi[1]), np.sin(phi[0] - phi[1])
    Mabs = np.array([[(m1 + m2) * L1 ** 2 + J1, m2 * L1 * L2 * c12],
                     [m2 * L1 * L2 * c12, m2 * L2 ** 2 + J2]])
    c = m2 * L1 * L2 * s12 * np.array([w[1] ** 2, -w[0] ** 2])
    G = np.array([(m1 + m2) * p.g * L1 * np.cos(phi[0]), m2 * p.g * L2 * np.cos(phi[1])])
    return S.T @ (Mabs @ S @ q_dd + c + G)
