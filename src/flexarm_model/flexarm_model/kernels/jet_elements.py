"""Element deformations and mass coordinates written with the in-place jets of
:mod:`.jet_rows` (value, gradient and second rate of every element type).

The general path: every element type is here; the scalar formulas of
:mod:`.element_formulas` take over where they exist (spatial elements, trusses).
"""
import numpy as np

from .codes import (DRIVE_BASE, NODE_INERTIA, PLANAR_BEAM, PLANAR_HINGE, POINT_MASS, SPATIAL_BEAM,
                    SPATIAL_HINGE, TRUSS, kernel)
from .jet_rows import _r_dir2, _r_dir3, _r_dot, _r_lin, _r_point, _r_second_order, _r_sub, _r_unit_chord


@kernel
def _e_truss(S, xe, ad, dim, l0, full):
    m = 3 + 2 * dim if full else 3
    _r_point(S, 0, xe, ad, 0, dim, m)
    _r_point(S, 3, xe, ad, dim, dim, m)
    _r_sub(S, 6, 3, 0, dim, m)
    _r_unit_chord(S, 6, 9, 11, dim, m)
    S[9, 0] -= l0
    return 9


@kernel
def _e_planar_beam(S, xe, ad, par, full):
    m = 9 if full else 3
    l0 = par[0]
    _r_point(S, 0, xe, ad, 0, 2, m)
    _r_point(S, 2, xe, ad, 3, 2, m)
    _r_sub(S, 4, 2, 0, 2, m)
    _r_unit_chord(S, 4, 6, 8, 2, m)          # l: 6, 1/l: 7, e_l: 8-9
    _r_dir2(S, 10, xe, ad, 2, par[1], m, 1.0)
    _r_dir2(S, 12, xe, ad, 5, par[2], m, 1.0)
    _r_dot(S, 15, 10, 8, 2, m, l0)           # e2
    _r_dot(S, 16, 12, 8, 2, m, -l0)          # e3
    _r_second_order(S, 14, 6, l0, 15, 1, 17, m)
    return 14


@kernel
def _e_spatial_beam(S, xe, ad, par, B, full):
    m = 17 if full else 3
    l0 = par[0]
    _r_point(S, 0, xe, ad, 0, 3, m)
    _r_point(S, 3, xe, ad, 7, 3, m)
    _r_sub(S, 6, 3, 0, 3, m)
    _r_unit_chord(S, 6, 9, 11, 3, m)          # l: 9, 1/l: 10, e_l: 11-13
    _r_dir3(S, 14, xe, ad, 3, B[0], m, 1.0)   # e_y^p
    _r_dir3(S, 17, xe, ad, 3, B[1], m, 1.0)   # e_z^p
    _r_dir3(S, 20, xe, ad, 10, B[2], m, 1.0)  # e_y^q
    _r_dir3(S, 23, xe, ad, 10, B[3], m, 1.0)  # e_z^q
    o = 26                                    # outputs e1..e6 at rows 26..31
    _r_dot(S, 32, 17, 20, 3, m, 1.0)
    _r_dot(S, 33, 14, 23, 3, m, 1.0)
    _r_lin(S, o + 1, 0.5 * l0, 32, -0.5 * l0, 33, m)
    _r_dot(S, o + 2, 17, 11, 3, m, -l0)
    _r_dot(S, o + 3, 23, 11, 3, m, l0)
    _r_dot(S, o + 4, 14, 11, 3, m, l0)
    _r_dot(S, o + 5, 20, 11, 3, m, -l0)
    _r_second_order(S, o, 9, l0, o + 2, 2, 32, m)
    return o


@kernel
def _e_spatial_hinge(S, xe, ad, B, full):
    m = 11 if full else 3
    for k in range(3):
        _r_dir3(S, 3 * k, xe, ad, 0, B[k], m, 1.0)       # p frame: rows 0-8
        _r_dir3(S, 9 + 3 * k, xe, ad, 4, B[3 + k], m, 1.0)  # q frame: rows 9-17
    ex_p, ey_p, ez_p, ex_q, ey_q, ez_q = 0, 3, 6, 9, 12, 15
    _r_dot(S, 18, ez_p, ey_q, 3, m, 1.0)
    _r_dot(S, 19, ey_p, ez_q, 3, m, 1.0)
    _r_lin(S, 20, 1.0, 18, -1.0, 19, m)      # sin
    _r_dot(S, 18, ey_p, ey_q, 3, m, 1.0)
    _r_dot(S, 19, ez_p, ez_q, 3, m, 1.0)
    _r_lin(S, 21, 1.0, 18, 1.0, 19, m)       # cos
    o = 22
    y0, y1, y2 = S[20, 0], S[20, 1], S[20, 2]
    x0, x1, x2 = S[21, 0], S[21, 1], S[21, 2]
    r2 = x0 * x0 + y0 * y0
    ax, ay = -y0 / r2, x0 / r2
    r4 = r2 * r2
    hxx, hyy, hxy = 2 * x0 * y0 / r4, -2 * x0 * y0 / r4, (y0 * y0 - x0 * x0) / r4
    S[o, 0] = np.arctan2(y0, x0)
    S[o, 1] = ax * x1 + ay * y1
    S[o, 2] = ax * x2 + ay * y2 + hxx * x1 * x1 + hyy * y1 * y1 + 2.0 * hxy * x1 * y1
    for j in range(3, m):
        S[o, j] = ax * S[21, j] + ay * S[20, j]
    _r_dot(S, o + 1, ez_p, ex_q, 3, m, 1.0)
    _r_dot(S, o + 2, ey_p, ex_q, 3, m, -1.0)
    return o


@kernel
def _e_mass(S, t, xe, ad, dim, par, B):
    if t >= DRIVE_BASE:
        return _e_element(S, t - DRIVE_BASE, xe, ad, dim, par, B, True)
    if t == POINT_MASS:
        _r_point(S, 0, xe, ad, 0, dim, 3 + dim)
        return 0
    if t == NODE_INERTIA:
        if dim == 2:
            _r_dir2(S, 0, xe, ad, 0, par[0], 4, 1.0)
            return 0
        for k in range(3):
            _r_dir3(S, 3 * k, xe, ad, 0, B[k], 7, 1.0)
        return 0
    l0 = par[0]
    rot = par[3] != 0.0
    if dim == 2:
        m = 9
        _r_point(S, 0, xe, ad, 0, 2, m)
        _r_dir2(S, 2, xe, ad, 2, par[1], m, l0)
        _r_point(S, 4, xe, ad, 3, 2, m)
        _r_dir2(S, 6, xe, ad, 5, par[2], m, l0)
        if rot:
            _r_dir2(S, 8, xe, ad, 2, par[1], m, 1.0)
            _r_dir2(S, 10, xe, ad, 5, par[2], m, 1.0)
        return 0
    m = 17
    _r_point(S, 0, xe, ad, 0, 3, m)
    _r_dir3(S, 3, xe, ad, 3, B[0], m, l0)
    _r_point(S, 6, xe, ad, 7, 3, m)
    _r_dir3(S, 9, xe, ad, 10, B[1], m, l0)
    if rot:
        _r_dir3(S, 12, xe, ad, 3, B[2], m, 1.0)
        _r_dir3(S, 15, xe, ad, 3, B[3], m, 1.0)
        _r_dir3(S, 18, xe, ad, 10, B[4], m, 1.0)
        _r_dir3(S, 21, xe, ad, 10, B[5], m, 1.0)
    return 0


@kernel
def _e_element(S, t, xe, ad, dim, par, B, full):
    """Evaluate one deformation element into S; returns the first output row.

    ``full=False`` computes only the value and the directional derivatives (columns 0-2):
    the convective term ((D^2 e) a) a without the gradient work.
    """
    if t == TRUSS:
        return _e_truss(S, xe, ad, dim, par[0], full)
    if t == PLANAR_BEAM:
        return _e_planar_beam(S, xe, ad, par, full)
    if t == SPATIAL_BEAM:
        return _e_spatial_beam(S, xe, ad, par, B, full)
    if t == PLANAR_HINGE:
        S[0, 0] = xe[1] - xe[0] - par[0]
        S[0, 1] = ad[1] - ad[0]
        S[0, 2] = 0.0
        S[0, 3] = -1.0
        S[0, 4] = 1.0
        return 0
    if t == SPATIAL_HINGE:
        return _e_spatial_hinge(S, xe, ad, B, full)
    ll, la, aa = 0.0, 0.0, 0.0
    for k in range(4):
        ll += xe[k] * xe[k]
        la += xe[k] * ad[k]
        aa += ad[k] * ad[k]
        S[0, 3 + k] = xe[k]
    S[0, 0] = 0.5 * (ll - 1.0)
    S[0, 1] = la
    S[0, 2] = aa
    return 0
