"""Euler parameters (unit quaternions) and planar rotations.

Conventions (docs/formulation.md): a rotational node carries
``lam = (l0, l1, l2, l3)`` with ``R(lam) = (l0^2 - v.v) I + 2 v v^T + 2 l0 [v x]``
and ``v = (l1, l2, l3)``; the normalization ``lam.lam = 1`` is imposed as a
rigid deformation of the node. ``R(lam)`` is a homogeneous quadratic form in
``lam``, which makes every direction vector ``R(lam) a`` exactly quadratic:
its Hessian with respect to ``lam`` is constant.
"""
import numpy as np


def rotation_matrix(lam):
    """Rotation matrix R(lam) of (not necessarily unit) Euler parameters.

    Parameters
    ----------
    lam : array_like, shape (4,)
        Euler parameters (l0, l1, l2, l3).

    Returns
    -------
    R : ndarray, shape (3, 3)
        ``(l0^2 - v.v) I + 2 v v^T + 2 l0 [v x]``; orthogonal when |lam| = 1.
    """
    l0, l1, l2, l3 = lam
    return np.array([
        [l0*l0 + l1*l1 - l2*l2 - l3*l3, 2*(l1*l2 - l0*l3), 2*(l1*l3 + l0*l2)],
        [2*(l1*l2 + l0*l3), l0*l0 - l1*l1 + l2*l2 - l3*l3, 2*(l2*l3 - l0*l1)],
        [2*(l1*l3 - l0*l2), 2*(l2*l3 + l0*l1), l0*l0 - l1*l1 - l2*l2 + l3*l3],
    ])


def euler_parameters(R):
    """Unit Euler parameters of a rotation matrix (Shepperd's method).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        Proper orthogonal matrix.

    Returns
    -------
    lam : ndarray, shape (4,)
        Unit Euler parameters with l0 >= 0.
    """
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    cands = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(cands))
    if k == 0:
        l0 = 0.5 * np.sqrt(1.0 + tr)
        lam = np.array([l0, (R[2, 1] - R[1, 2]) / (4*l0),
                        (R[0, 2] - R[2, 0]) / (4*l0), (R[1, 0] - R[0, 1]) / (4*l0)])
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        li = 0.5 * np.sqrt(1.0 + 2*R[i, i] - tr)
        lam = np.empty(4)
        lam[1 + i] = li
        lam[0] = (R[m, j] - R[j, m]) / (4*li)
        lam[1 + j] = (R[j, i] + R[i, j]) / (4*li)
        lam[1 + m] = (R[m, i] + R[i, m]) / (4*li)
    if lam[0] < 0:
        lam = -lam
    return lam / np.linalg.norm(lam)


def axis_angle(axis, angle):
    """Unit Euler parameters of a rotation by ``angle`` (rad) about ``axis``."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def direction_quadratic_forms(a):
    """Constant Hessians H_i with ``(R(lam) a)_i = lam^T H_i lam``.

    Parameters
    ----------
    a : array_like, shape (3,)
        Body-fixed vector.

    Returns
    -------
    H : ndarray, shape (3, 4, 4)
        Symmetric matrices; the gradient of ``R(lam) a`` is ``2 H lam``
        and its Hessian is ``2 H``.
    """
    a = np.asarray(a, dtype=float)
    I4 = np.eye(4)
    H = np.empty((3, 4, 4))
    f = [rotation_matrix(I4[i]) @ a for i in range(4)]
    for i in range(4):
        for j in range(4):
            if i == j:
                H[:, i, i] = f[i]
            else:
                fij = rotation_matrix(I4[i] + I4[j]) @ a
                H[:, i, j] = 0.5 * (fij - f[i] - f[j])
    return H


def frame_from_axis(e_x, e_y_hint=None):
    """Orthonormal frame (columns e_x, e_y, e_z) with e_x along ``e_x``.

    ``e_y`` is taken from ``e_y_hint`` (Gram-Schmidt) or, when absent, from
    the global axis with the smallest component along e_x (docs/formulation.md).
    """
    ex = np.asarray(e_x, dtype=float)
    ex = ex / np.linalg.norm(ex)
    if e_y_hint is None:
        hint = np.zeros(3)
        hint[int(np.argmin(np.abs(ex)))] = 1.0
    else:
        hint = np.asarray(e_y_hint, dtype=float)
    ey = hint - (hint @ ex) * ex
    n = np.linalg.norm(ey)
    if n < 1e-9:
        raise ValueError("orientation vector is parallel to the element axis")
    ey /= n
    ez = np.cross(ex, ey)
    return np.column_stack((ex, ey, ez))


def angular_velocity_matrix(lam):
    """E(lam) with world angular velocity ``w = 2 E(lam) lam_dot``.

    E = [[-l1, l0, -l3, l2], [-l2, l3, l0, -l1], [-l3, -l2, l1, l0]].
    """
    l0, l1, l2, l3 = lam
    return np.array([[-l1, l0, -l3, l2], [-l2, l3, l0, -l1], [-l3, -l2, l1, l0]])
