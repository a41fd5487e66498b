"""Compiled (numba) evaluation of all elements: the DYN/KIN hot path.

The same deformation functions as :mod:`flexarm_model.elements`, written with
*directional* second-order jets: every scalar carries its value v, gradient g
(over the element coordinates) and the first and second derivatives d, s along
one direction a (the velocity x_dot). That gives e, De and ((D^2 e) a) a --
all that KIN and DYN need (eq. 6-8, 13) -- at a fraction of the cost of full
Hessians. Full Hessians (for LINEAR and the tests) stay with the readable
:class:`flexarm_model.jets.Jet` implementation; tests check that both agree.

A jet is a float array ``J`` of length n + 3: ``J[0] = v, J[1] = d, J[2] = s,
J[3:] = g``; a vector jet is a (k, n + 3) array.
"""
import numpy as np
from numba import njit

from .numba_cache import register as _register_cache

_register_cache()   # the shared per-source cache directory (flexarm_model.numba_cache)

TRUSS, PLANAR_BEAM, SPATIAL_BEAM, PLANAR_HINGE, SPATIAL_HINGE, EULER_NORM = 0, 1, 2, 3, 4, 5
POINT_MASS, NODE_INERTIA, BEAM_MASS = 10, 11, 12
# drive inertia (elements.DriveInertia): mass coordinates = the deformations of element type t
DRIVE_BASE = 20

_opts = dict(cache=True, nogil=True, fastmath=False)


# ---------------------------------------------------------------- in-place jets
# The hot path works on rows of one scratch array S (rows x (3 + n)), so an
# element evaluation allocates nothing. The readable statement of the same
# algebra is flexarm_model.jets (full Hessians); test_compiled_backend checks
# that both agree for every element type.
W = 17  # 3 + the largest element coordinate count (spatial beam: 14)


@njit(**_opts)
def _r_point(S, r, xe, ad, o, dim, m):
    for i in range(dim):
        for j in range(m):
            S[r + i, j] = 0.0
        S[r + i, 0] = xe[o + i]
        S[r + i, 1] = ad[o + i]
        S[r + i, 3 + o + i] = 1.0


@njit(**_opts)
def _r_dir3(S, r, xe, ad, o, Hq, m, scale):
    for i in range(3):
        for j in range(m):
            S[r + i, j] = 0.0
        v = 0.0
        d = 0.0
        ss = 0.0
        for j in range(4):
            hl = 0.0
            hd = 0.0
            for k in range(4):
                hl += Hq[i, j, k] * xe[o + k]
                hd += Hq[i, j, k] * ad[o + k]
            v += hl * xe[o + j]
            d += 2.0 * hl * ad[o + j]
            ss += 2.0 * hd * ad[o + j]
            S[r + i, 3 + o + j] = 2.0 * hl * scale
        S[r + i, 0] = v * scale
        S[r + i, 1] = d * scale
        S[r + i, 2] = ss * scale


@njit(**_opts)
def _r_dir2(S, r, xe, ad, o, offset, m, scale):
    phi = xe[o] + offset
    c, sn = np.cos(phi) * scale, np.sin(phi) * scale
    w = ad[o]
    for i in range(2):
        for j in range(m):
            S[r + i, j] = 0.0
    S[r, 0], S[r + 1, 0] = c, sn
    S[r, 1], S[r + 1, 1] = -sn * w, c * w
    S[r, 2], S[r + 1, 2] = -c * w * w, -sn * w * w
    S[r, 3 + o], S[r + 1, 3 + o] = -sn, c


@njit(**_opts)
def _r_sub(S, r, a, b, k, m):
    for i in range(k):
        for j in range(m):
            S[r + i, j] = S[a + i, j] - S[b + i, j]


@njit(**_opts)
def _r_mul(S, r, a, b, m):
    a0, b0, a1, b1 = S[a, 0], S[b, 0], S[a, 1], S[b, 1]
    s2 = S[a, 2] * b0 + a0 * S[b, 2] + 2.0 * a1 * b1
    for j in range(3, m):
        S[r, j] = S[a, j] * b0 + a0 * S[b, j]
    S[r, 0] = a0 * b0
    S[r, 1] = a1 * b0 + a0 * b1
    S[r, 2] = s2


@njit(**_opts)
def _r_dot(S, r, a, b, k, m, scale):
    """S[r] = scale * sum_i S[a+i] * S[b+i] (r must differ from the operands)."""
    for j in range(m):
        S[r, j] = 0.0
    for i in range(k):
        a0, b0, a1, b1 = S[a + i, 0], S[b + i, 0], S[a + i, 1], S[b + i, 1]
        S[r, 0] += a0 * b0
        S[r, 1] += a1 * b0 + a0 * b1
        S[r, 2] += S[a + i, 2] * b0 + a0 * S[b + i, 2] + 2.0 * a1 * b1
        for j in range(3, m):
            S[r, j] += S[a + i, j] * b0 + a0 * S[b + i, j]
    if scale != 1.0:
        for j in range(m):
            S[r, j] *= scale


@njit(**_opts)
def _r_lin(S, r, ca, a, cb, b, m):
    for j in range(m):
        S[r, j] = ca * S[a, j] + cb * S[b, j]


@njit(**_opts)
def _r_apply(S, r, a, f0, f1, f2, m):
    d = S[a, 1]
    S[r, 2] = f1 * S[a, 2] + f2 * d * d
    S[r, 1] = f1 * d
    for j in range(3, m):
        S[r, j] = f1 * S[a, j]
    S[r, 0] = f0


@njit(**_opts)
def _r_unit_chord(S, rd, rl, rel, k, m):
    """From the chord rows rd..rd+k: length at rl, unit vector at rel..rel+k (uses rl+1)."""
    _r_dot(S, rl, rd, rd, k, m, 1.0)
    v = S[rl, 0]
    sq = np.sqrt(v)
    _r_apply(S, rl, rl, sq, 0.5 / sq, -0.25 / (sq * v), m)
    il = 1.0 / sq
    _r_apply(S, rl + 1, rl, il, -il * il, 2.0 * il * il * il, m)
    for i in range(k):
        _r_mul(S, rel + i, rd + i, rl + 1, m)


@njit(**_opts)
def _r_second_order(S, r, rl, l0, e, k, t, m):
    """Elongation with the second-order term: l - l0 + sum over bending pairs (2a^2 + ab + 2b^2)/(30 l0)."""
    for j in range(m):
        S[r, j] = S[rl, j]
    S[r, 0] -= l0
    c = 1.0 / (30.0 * l0)
    for p in range(k):
        a, b = e + 2 * p, e + 2 * p + 1
        _r_mul(S, t, a, a, m)
        _r_mul(S, t + 1, a, b, m)
        _r_mul(S, t + 2, b, b, m)
        for j in range(m):
            S[r, j] += c * (2.0 * S[t, j] + S[t + 1, j] + 2.0 * S[t + 2, j])


@njit(**_opts)
def _e_truss(S, xe, ad, dim, l0, full):
    m = 3 + 2 * dim if full else 3
    _r_point(S, 0, xe, ad, 0, dim, m)
    _r_point(S, 3, xe, ad, dim, dim, m)
    _r_sub(S, 6, 3, 0, dim, m)
    _r_unit_chord(S, 6, 9, 11, dim, m)
    S[9, 0] -= l0
    return 9


@njit(**_opts)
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


@njit(**_opts)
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


@njit(**_opts)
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


@njit(**_opts)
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


@njit(**_opts)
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


# ---------------------------------------------------------------- scalar element formulas
# KIN needs e = D(x) (chord residuals), e with D_x (Newton matrix, DF) and
# ((D^2 e) a) a (convective term), and eq. 13 needs the mass coordinates with their
# gradient and second rate. For the spatial elements and trusses these are written
# here as plain scalar formulas, which skip the jet arithmetic above. They index the
# element tables directly and are inlined (no array views: numba reference-counts
# every view, which cost more than the arithmetic). test_compiled_backend checks
# every one against the reference jets; the jets remain for the other elements.
_inl = dict(_opts, inline="always")


@njit(**_inl)
def _v_dir3(xe, o, bases, k, b, V, r):
    """V[r] = R(lam) b with lam = xe[o:o+4], as the quadratic forms lam^T H_i lam."""
    l0, l1, l2, l3 = xe[o], xe[o + 1], xe[o + 2], xe[o + 3]
    for i in range(3):
        V[r, i] = (bases[k, b, i, 0, 0] * l0 * l0 + bases[k, b, i, 1, 1] * l1 * l1
                   + bases[k, b, i, 2, 2] * l2 * l2 + bases[k, b, i, 3, 3] * l3 * l3
                   + 2.0 * (bases[k, b, i, 0, 1] * l0 * l1 + bases[k, b, i, 0, 2] * l0 * l2
                            + bases[k, b, i, 0, 3] * l0 * l3 + bases[k, b, i, 1, 2] * l1 * l2
                            + bases[k, b, i, 1, 3] * l1 * l3 + bases[k, b, i, 2, 3] * l2 * l3))


@njit(**_inl)
def _vdot(V, a, b):
    return V[a, 0] * V[b, 0] + V[a, 1] * V[b, 1] + V[a, 2] * V[b, 2]


@njit(**_inl)
def _v_element(V, t, xe, dim, par, bases, k, out, r0):
    """Deformation values of element k into out[r0:]; False if not handled here
    (the caller then uses the jets)."""
    if t == TRUSS:
        ss = 0.0
        for i in range(dim):
            d = xe[dim + i] - xe[i]
            ss += d * d
        out[r0] = np.sqrt(ss) - par[k, 0]
        return True
    if t == EULER_NORM:
        out[r0] = 0.5 * (xe[0] * xe[0] + xe[1] * xe[1] + xe[2] * xe[2] + xe[3] * xe[3] - 1.0)
        return True
    if t == PLANAR_HINGE:
        out[r0] = xe[1] - xe[0] - par[k, 0]
        return True
    if t == SPATIAL_BEAM:
        l0 = par[k, 0]
        ss = 0.0
        for i in range(3):
            V[0, i] = xe[7 + i] - xe[i]
            ss += V[0, i] * V[0, i]
        ln = np.sqrt(ss)
        for i in range(3):
            V[0, i] /= ln
        _v_dir3(xe, 3, bases, k, 0, V, 1)    # e_y^p
        _v_dir3(xe, 3, bases, k, 1, V, 2)    # e_z^p
        _v_dir3(xe, 10, bases, k, 2, V, 3)   # e_y^q
        _v_dir3(xe, 10, bases, k, 3, V, 4)   # e_z^q
        e2 = -l0 * _vdot(V, 2, 0)
        e3 = l0 * _vdot(V, 4, 0)
        e4 = l0 * _vdot(V, 1, 0)
        e5 = -l0 * _vdot(V, 3, 0)
        out[r0 + 1] = 0.5 * l0 * _vdot(V, 2, 3) - 0.5 * l0 * _vdot(V, 1, 4)
        out[r0 + 2] = e2
        out[r0 + 3] = e3
        out[r0 + 4] = e4
        out[r0 + 5] = e5
        c = 1.0 / (30.0 * l0)
        out[r0] = (ln - l0 + c * (2.0 * e2 * e2 + e2 * e3 + 2.0 * e3 * e3)
                   + c * (2.0 * e4 * e4 + e4 * e5 + 2.0 * e5 * e5))
        return True
    if t == SPATIAL_HINGE:
        for b in range(3):
            _v_dir3(xe, 0, bases, k, b, V, b)              # p frame: x, y, z
            _v_dir3(xe, 4, bases, k, 3 + b, V, 3 + b)      # q frame
        sn = _vdot(V, 2, 4) - _vdot(V, 1, 5)
        cs = _vdot(V, 1, 4) + _vdot(V, 2, 5)
        out[r0] = np.arctan2(sn, cs)
        out[r0 + 1] = _vdot(V, 2, 3)
        out[r0 + 2] = -_vdot(V, 1, 3)
        return True
    return False


@njit(**_inl)
def _hdot(bases, k, b, i, j, v, o):
    """Row j of director b's quadratic form H_i times v[o:o+4]: (H_i v)_j."""
    return (bases[k, b, i, j, 0] * v[o] + bases[k, b, i, j, 1] * v[o + 1]
            + bases[k, b, i, j, 2] * v[o + 2] + bases[k, b, i, j, 3] * v[o + 3])


@njit(**_inl)
def _c_dir3(xe, ad, o, bases, k, b, V, D, C, r):
    """Director R(lam) b (V[r]), its rate along a (D[r]) and second rate (C[r]):
    lam^T H lam, 2 a^T H lam, 2 a^T H a with lam = xe[o:o+4], a = ad[o:o+4]."""
    for i in range(3):
        v = 0.0
        d = 0.0
        c = 0.0
        for j in range(4):
            hl = _hdot(bases, k, b, i, j, xe, o)
            ha = _hdot(bases, k, b, i, j, ad, o)
            v += hl * xe[o + j]
            d += hl * ad[o + j]
            c += ha * ad[o + j]
        V[r, i] = v
        D[r, i] = 2.0 * d
        C[r, i] = 2.0 * c


@njit(**_inl)
def _c_dot(V, D, C, a, b, scale):
    """Value, rate and second rate of scale * (u_a . u_b) from the triples of u_a, u_b."""
    v = V[a, 0] * V[b, 0] + V[a, 1] * V[b, 1] + V[a, 2] * V[b, 2]
    d = 0.0
    c = 0.0
    for i in range(3):
        d += D[a, i] * V[b, i] + V[a, i] * D[b, i]
        c += C[a, i] * V[b, i] + V[a, i] * C[b, i] + 2.0 * D[a, i] * D[b, i]
    return scale * v, scale * d, scale * c


@njit(**_inl)
def _c_chord(xe, ad, op, oq, V, D, C, r):
    """Unit chord from the points at xe[op:op+3], xe[oq:oq+3] into row r of (V, D, C);
    returns its length l with rate and second rate."""
    ss = 0.0
    for i in range(3):
        V[r, i] = xe[oq + i] - xe[op + i]
        ss += V[r, i] * V[r, i]
    ln = np.sqrt(ss)
    dl = 0.0
    aa = 0.0
    for i in range(3):
        V[r, i] /= ln
        da = ad[oq + i] - ad[op + i]
        D[r, i] = da  # the chord's rate until scaled below
        dl += V[r, i] * da
        aa += da * da
    cl = (aa - dl * dl) / ln
    for i in range(3):
        du = (D[r, i] - V[r, i] * dl) / ln
        D[r, i] = du
        C[r, i] = -(2.0 * du * dl + V[r, i] * cl) / ln
    return ln, dl, cl


@njit(**_inl)
def _c_element(V, D, C, t, xe, ad, dim, par, bases, k, out, r0):
    """((D^2 e) a) a of element k into out[r0:] from scalar value-rate-curvature
    triples; False if not handled here (the caller then uses the jets)."""
    if t == TRUSS:
        ss = 0.0
        dl = 0.0
        aa = 0.0
        for i in range(dim):
            d = xe[dim + i] - xe[i]
            da = ad[dim + i] - ad[i]
            ss += d * d
            dl += d * da
            aa += da * da
        ln = np.sqrt(ss)
        dl /= ln
        out[r0] = (aa - dl * dl) / ln
        return True
    if t == EULER_NORM:
        out[r0] = ad[0] * ad[0] + ad[1] * ad[1] + ad[2] * ad[2] + ad[3] * ad[3]
        return True
    if t == PLANAR_HINGE:
        out[r0] = 0.0
        return True
    if t == SPATIAL_BEAM:
        l0 = par[k, 0]
        ln, dl, cl = _c_chord(xe, ad, 0, 7, V, D, C, 0)
        _c_dir3(xe, ad, 3, bases, k, 0, V, D, C, 1)    # e_y^p
        _c_dir3(xe, ad, 3, bases, k, 1, V, D, C, 2)    # e_z^p
        _c_dir3(xe, ad, 10, bases, k, 2, V, D, C, 3)   # e_y^q
        _c_dir3(xe, ad, 10, bases, k, 3, V, D, C, 4)   # e_z^q
        v1, d1, c1 = _c_dot(V, D, C, 2, 3, 0.5 * l0)
        v1b, d1b, c1b = _c_dot(V, D, C, 1, 4, 0.5 * l0)
        v2, d2, c2 = _c_dot(V, D, C, 2, 0, -l0)
        v3, d3, c3 = _c_dot(V, D, C, 4, 0, l0)
        v4, d4, c4 = _c_dot(V, D, C, 1, 0, l0)
        v5, d5, c5 = _c_dot(V, D, C, 3, 0, -l0)
        out[r0 + 1] = c1 - c1b
        out[r0 + 2] = c2
        out[r0 + 3] = c3
        out[r0 + 4] = c4
        out[r0 + 5] = c5
        kk = 1.0 / (30.0 * l0)
        # second rate of 2 a^2 + a b + 2 b^2 for the pairs (e2, e3) and (e4, e5)
        q23 = (2.0 * (2.0 * (v2 * c2 + d2 * d2)) + (c2 * v3 + v2 * c3 + 2.0 * d2 * d3)
               + 2.0 * (2.0 * (v3 * c3 + d3 * d3)))
        q45 = (2.0 * (2.0 * (v4 * c4 + d4 * d4)) + (c4 * v5 + v4 * c5 + 2.0 * d4 * d5)
               + 2.0 * (2.0 * (v5 * c5 + d5 * d5)))
        out[r0] = cl + kk * q23 + kk * q45
        return True
    if t == SPATIAL_HINGE:
        for b in range(3):
            _c_dir3(xe, ad, 0, bases, k, b, V, D, C, b)              # p frame: x, y, z
            _c_dir3(xe, ad, 4, bases, k, 3 + b, V, D, C, 3 + b)      # q frame
        ya, yd, yc = _c_dot(V, D, C, 2, 4, 1.0)
        yb, ydb, ycb = _c_dot(V, D, C, 1, 5, 1.0)
        xa, xd, xc = _c_dot(V, D, C, 1, 4, 1.0)
        xb, xdb, xcb = _c_dot(V, D, C, 2, 5, 1.0)
        y0, y1, y2 = ya - yb, yd - ydb, yc - ycb     # sin
        x0, x1, x2 = xa + xb, xd + xdb, xc + xcb     # cos
        r2 = x0 * x0 + y0 * y0
        r4 = r2 * r2
        out[r0] = ((-y0 / r2) * x2 + (x0 / r2) * y2 + (2 * x0 * y0 / r4) * x1 * x1
                   + (-2 * x0 * y0 / r4) * y1 * y1 + 2.0 * ((y0 * y0 - x0 * x0) / r4) * x1 * y1)
        out[r0 + 1] = _c_dot(V, D, C, 2, 3, 1.0)[2]
        out[r0 + 2] = _c_dot(V, D, C, 1, 3, -1.0)[2]
        return True
    return False


@njit(**_inl)
def _j_dir3(xe, o, bases, k, b, V, G, r):
    """Director R(lam) b (V[r]) and its gradient over lam = xe[o:o+4] (G[r], 3 x 4 = 2 H lam)."""
    for i in range(3):
        v = 0.0
        for j in range(4):
            hl = _hdot(bases, k, b, i, j, xe, o)
            v += hl * xe[o + j]
            G[r, i, j] = 2.0 * hl
        V[r, i] = v


@njit(**_inl)
def _j_dot_dir(g, row, off, V, G, a, b, scale):
    """g[row, off:off+4] += scale * d(u_a . u_b)/d lam_a (u_b held)."""
    for j in range(4):
        g[row, off + j] += scale * (V[b, 0] * G[a, 0, j] + V[b, 1] * G[a, 1, j]
                                    + V[b, 2] * G[a, 2, j])


@njit(**_inl)
def _j_element(V, G, E, g, t, xe, dim, par, bases, k, out):
    """Values (out) and gradients (g, rows x element coordinates) of element k from
    scalar formulas; returns the number of rows, or -1 if not handled here (the caller
    then uses the jets)."""
    if t == TRUSS:
        ss = 0.0
        for i in range(dim):
            d = xe[dim + i] - xe[i]
            ss += d * d
        ln = np.sqrt(ss)
        out[0] = ln - par[k, 0]
        for i in range(dim):
            u = (xe[dim + i] - xe[i]) / ln
            g[0, i] = -u
            g[0, dim + i] = u
        return 1
    if t == EULER_NORM:
        out[0] = 0.5 * (xe[0] * xe[0] + xe[1] * xe[1] + xe[2] * xe[2] + xe[3] * xe[3] - 1.0)
        for j in range(4):
            g[0, j] = xe[j]
        return 1
    if t == PLANAR_HINGE:
        out[0] = xe[1] - xe[0] - par[k, 0]
        g[0, 0] = -1.0
        g[0, 1] = 1.0
        return 1
    if t == SPATIAL_BEAM:
        l0 = par[k, 0]
        for r in range(6):
            for j in range(14):
                g[r, j] = 0.0
        ss = 0.0
        for i in range(3):
            V[0, i] = xe[7 + i] - xe[i]
            ss += V[0, i] * V[0, i]
        ln = np.sqrt(ss)
        for i in range(3):
            V[0, i] /= ln
        # d el / d x_q = (I - el el^T) / l = -d el / d x_p
        for i in range(3):
            for m in range(3):
                E[i, m] = ((1.0 if i == m else 0.0) - V[0, i] * V[0, m]) / ln
        _j_dir3(xe, 3, bases, k, 0, V, G, 1)    # e_y^p
        _j_dir3(xe, 3, bases, k, 1, V, G, 2)    # e_z^p
        _j_dir3(xe, 10, bases, k, 2, V, G, 3)   # e_y^q
        _j_dir3(xe, 10, bases, k, 3, V, G, 4)   # e_z^q
        # e1 = l0/2 (e_z^p . e_y^q - e_y^p . e_z^q): rotation coordinates only
        out[1] = 0.5 * l0 * (_vdot(V, 2, 3) - _vdot(V, 1, 4))
        _j_dot_dir(g, 1, 3, V, G, 2, 3, 0.5 * l0)
        _j_dot_dir(g, 1, 3, V, G, 1, 4, -0.5 * l0)
        _j_dot_dir(g, 1, 10, V, G, 3, 2, 0.5 * l0)
        _j_dot_dir(g, 1, 10, V, G, 4, 1, -0.5 * l0)
        # e2..e5 = scale * director . el
        for r, dv, off, sc in ((2, 2, 3, -l0), (3, 4, 10, l0), (4, 1, 3, l0), (5, 3, 10, -l0)):
            out[r] = sc * _vdot(V, dv, 0)
            for m in range(3):
                gq = sc * (V[dv, 0] * E[0, m] + V[dv, 1] * E[1, m] + V[dv, 2] * E[2, m])
                g[r, 7 + m] = gq
                g[r, m] = -gq
            _j_dot_dir(g, r, off, V, G, dv, 0, sc)
        # e0 = l - l0 + (2 e2^2 + e2 e3 + 2 e3^2 + 2 e4^2 + e4 e5 + 2 e5^2) / (30 l0)
        c = 1.0 / (30.0 * l0)
        e2, e3, e4, e5 = out[2], out[3], out[4], out[5]
        out[0] = (ln - l0 + c * (2.0 * e2 * e2 + e2 * e3 + 2.0 * e3 * e3)
                  + c * (2.0 * e4 * e4 + e4 * e5 + 2.0 * e5 * e5))
        w2, w3 = c * (4.0 * e2 + e3), c * (e2 + 4.0 * e3)
        w4, w5 = c * (4.0 * e4 + e5), c * (e4 + 4.0 * e5)
        for j in range(14):
            g[0, j] = w2 * g[2, j] + w3 * g[3, j] + w4 * g[4, j] + w5 * g[5, j]
        for m in range(3):
            g[0, 7 + m] += V[0, m]
            g[0, m] -= V[0, m]
        return 6
    if t == SPATIAL_HINGE:
        for r in range(3):
            for j in range(8):
                g[r, j] = 0.0
        for b in range(3):
            _j_dir3(xe, 0, bases, k, b, V, G, b)              # p frame: x, y, z
            _j_dir3(xe, 4, bases, k, 3 + b, V, G, 3 + b)      # q frame
        sn = _vdot(V, 2, 4) - _vdot(V, 1, 5)
        cs = _vdot(V, 1, 4) + _vdot(V, 2, 5)
        r2 = sn * sn + cs * cs
        out[0] = np.arctan2(sn, cs)
        fs, fc = cs / r2, -sn / r2   # d atan2 / d sin, d atan2 / d cos
        _j_dot_dir(g, 0, 0, V, G, 2, 4, fs)
        _j_dot_dir(g, 0, 0, V, G, 1, 5, -fs)
        _j_dot_dir(g, 0, 4, V, G, 4, 2, fs)
        _j_dot_dir(g, 0, 4, V, G, 5, 1, -fs)
        _j_dot_dir(g, 0, 0, V, G, 1, 4, fc)
        _j_dot_dir(g, 0, 0, V, G, 2, 5, fc)
        _j_dot_dir(g, 0, 4, V, G, 4, 1, fc)
        _j_dot_dir(g, 0, 4, V, G, 5, 2, fc)
        out[1] = _vdot(V, 2, 3)
        _j_dot_dir(g, 1, 0, V, G, 2, 3, 1.0)
        _j_dot_dir(g, 1, 4, V, G, 3, 2, 1.0)
        out[2] = -_vdot(V, 1, 3)
        _j_dot_dir(g, 2, 0, V, G, 1, 3, -1.0)
        _j_dot_dir(g, 2, 4, V, G, 3, 1, -1.0)
        return 3
    return -1


@njit(**_opts)
def evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_D):
    """e = D(x) and D_x of every deformation element (KIN's Newton matrix and DF).

    out_D (n_e, n_x) must be zero outside the elements' columns (it is only written there).
    """
    S = np.empty((40, W))
    V = np.empty((6, 3))
    G = np.empty((6, 3, 4))
    E = np.empty((3, 3))
    g = np.empty((6, 14))
    ev = np.empty(6)
    xe = np.empty(14)
    ae = np.zeros(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        nr = _j_element(V, G, E, g, types[k], xe, dim, par, bases, k, ev)
        if nr >= 0:
            for i in range(nr):
                out_v[r0 + i] = ev[i]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = g[i, j]
        else:
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], True)
            for i in range(nrows[k]):
                out_v[r0 + i] = S[o + i, 0]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = S[o + i, 3 + j]


@njit(**_opts)
def evaluate_curvature(x, a, dim, types, cols, ncols, rows, nrows, par, bases, out_s):
    """((D^2 D) a) a of every deformation element at x (KIN's convective term, eq. 8)."""
    S = np.empty((40, W))
    V = np.empty((6, 3))
    Dd = np.empty((6, 3))
    Cc = np.empty((6, 3))
    xe = np.empty(14)
    ae = np.empty(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        r0 = rows[k]
        if not _c_element(V, Dd, Cc, types[k], xe, ae, dim, par, bases, k, out_s, r0):
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], False)
            for i in range(nrows[k]):
                out_s[r0 + i] = S[o + i, 2]


@njit(**_opts)
def evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v):
    """e = D(x) of every deformation element (no derivatives)."""
    S = np.empty((40, W))
    V = np.empty((6, 3))
    xe = np.empty(14)
    ae = np.zeros(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        if not _v_element(V, types[k], xe, dim, par, bases, k, out_v, r0):
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], False)
            for i in range(nrows[k]):
                out_v[r0 + i] = S[o + i, 0]


# ---------------------------------------------------------------- assembly
@njit(**_inl)
def _m_dir3(xe, ad, o, bases, k, b, scale, v, g, sv, r):
    """Rows r..r+2: scale R(lam) b with gradient over lam = xe[o:o+4] (columns o..o+3 of g)
    and second rate 2 a^T H a along a = ad[o:o+4]."""
    for i in range(3):
        val = 0.0
        c = 0.0
        for j in range(4):
            hl = _hdot(bases, k, b, i, j, xe, o)
            ha = _hdot(bases, k, b, i, j, ad, o)
            val += hl * xe[o + j]
            c += ha * ad[o + j]
            g[r + i, o + j] = 2.0 * scale * hl
        v[r + i] = scale * val
        sv[r + i] = 2.0 * scale * c


@njit(**_inl)
def _m_point(xe, o, dim, v, g, sv, r):
    for i in range(dim):
        v[r + i] = xe[o + i]
        g[r + i, o + i] = 1.0
        sv[r + i] = 0.0


@njit(**_inl)
def _m_element(t, xe, ad, dim, par, bases, k, nr, nc, v, g, sv):
    """Mass coordinates of spatial mass element k (values, gradient, second rate along
    ad) from scalar formulas; False if not handled here (the caller uses the jets)."""
    if dim != 3 or t >= DRIVE_BASE:
        return False
    for r in range(nr):
        for j in range(nc):
            g[r, j] = 0.0
    if t == POINT_MASS:
        _m_point(xe, 0, 3, v, g, sv, 0)
        return True
    if t == NODE_INERTIA:
        for b in range(3):
            _m_dir3(xe, ad, 0, bases, k, b, 1.0, v, g, sv, 3 * b)
        return True
    if t == BEAM_MASS:
        l0 = par[k, 0]
        _m_point(xe, 0, 3, v, g, sv, 0)
        _m_dir3(xe, ad, 3, bases, k, 0, l0, v, g, sv, 3)
        _m_point(xe, 7, 3, v, g, sv, 6)
        _m_dir3(xe, ad, 10, bases, k, 1, l0, v, g, sv, 9)
        if par[k, 3] != 0.0:
            _m_dir3(xe, ad, 3, bases, k, 2, 1.0, v, g, sv, 12)
            _m_dir3(xe, ad, 3, bases, k, 3, 1.0, v, g, sv, 15)
            _m_dir3(xe, ad, 10, bases, k, 4, 1.0, v, g, sv, 18)
            _m_dir3(xe, ad, 10, bases, k, 5, 1.0, v, g, sv, 21)
        return True
    return False


@njit(**_opts)
def evaluate_all(x, a, dim, types, cols, ncols, rows, nrows, par, bases, mass, out_v, out_D, out_s):
    """Evaluate every element at x along direction a; scatter into global arrays.

    Parameters
    ----------
    x, a : (n_x,) coordinates and direction (x_dot)
    types, cols (n_el, 14), ncols, rows (start of the element's outputs), nrows
    par (n_el, 4), bases (n_el, 6, 3, 4, 4)
    mass : bool, evaluate mass coordinates instead of deformations
    out_v (n_out,), out_D (n_out, n_x) zeroed by the caller, out_s (n_out,)
    """
    S = np.empty((40, W))
    xe = np.empty(14)
    ae = np.empty(14)
    mv = np.empty(24)
    mg = np.empty((24, 14))
    ms = np.empty(24)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        if mass and _m_element(types[k], xe, ae, dim, par, bases, k, nrows[k], nc, mv, mg, ms):
            r0 = rows[k]
            for i in range(nrows[k]):
                out_v[r0 + i] = mv[i]
                out_s[r0 + i] = ms[i]
                for j in range(nc):
                    out_D[r0 + i, cols[k, j]] = mg[i, j]
            continue
        if mass:
            o = _e_mass(S, types[k], xe, ae, dim, par[k], bases[k])
        else:
            o = _e_element(S, types[k], xe, ae, dim, par[k], bases[k], True)
        r0 = rows[k]
        for i in range(nrows[k]):
            out_v[r0 + i] = S[o + i, 0]
            out_s[r0 + i] = S[o + i, 2]
            for j in range(nc):
                out_D[r0 + i, cols[k, j]] = S[o + i, 3 + j]


# ---------------------------------------------------------------- KIN + DYN in one call
KIN_OK, KIN_NOT_CONVERGED, KIN_SINGULAR = 0, 1, 2


# ---------------------------------------------------------------- sparse LU of A = D^(sel)_x^c
# A has a few entries per row (an element touches at most 14 coordinates). A full
# factorization is a left-looking LU with a dense work column and partial pivoting
# (Gilbert and Peierls 1988; Davis, Direct Methods for Sparse Linear Systems, 2006,
# ch. 6) that also records the *structural* patterns of L and U for its pivot
# sequence (every entry an element's coordinates could make nonzero). Later
# factorizations reuse that pivot sequence and only do the arithmetic on those
# patterns (a refactorization, as in KLU; Davis and Palamadai Natarajan 2010),
# with a threshold test: if a pivot falls below REFACTOR_THRESHOLD times the largest
# entry of its column, the full factorization re-pivots. The column order (COLAMD,
# :func:`flexarm_model.kinematics.column_order`) limits fill.
REFACTOR_THRESHOLD = 0.1


def new_factors(n, qcol, acol_ptr, acol_row):
    """Workspace of :func:`sparse_lu_factor` for an n x n A.

    Parameters
    ----------
    n : int
    qcol : (n,) column order
    acol_ptr, acol_row : structural pattern of A by columns (CSC without values):
        rows acol_row[acol_ptr[j]:acol_ptr[j + 1]] of column j may be nonzero.

    Returns
    -------
    tuple ``(ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, acol_ptr,
    acol_row, stats)``: U's diagonal ud[j] (pivot step j); per step j the structural
    list of U's column (steps uidx[j, :ucnt[j]] < j, values uval[j, :]) and of L's
    column (original rows lidx[j, :lcnt[j]], values lval[j, :]); a work column and its
    structural marks; the pivot row of each step and its inverse; and the counters
    stats = [pattern valid, full factorizations, refactorizations] (always last).
    """
    qcol = np.asarray(qcol, dtype=np.int64)
    if sorted(qcol.tolist()) != list(range(n)):
        raise ValueError(f"column order must be a permutation of 0..{n - 1}")
    acol_ptr = np.asarray(acol_ptr, dtype=np.int64)
    acol_row = np.asarray(acol_row, dtype=np.int64)
    if acol_ptr.shape != (n + 1,) or acol_ptr[-1] != acol_row.shape[0]:
        raise ValueError("acol_ptr must have n + 1 entries ending at len(acol_row)")
    return (np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n),
            np.zeros(n, dtype=np.bool_),
            np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64), np.zeros((n, n), dtype=np.int64),
            np.zeros(n, dtype=np.int64), np.zeros((n, n), dtype=np.int64), qcol.copy(),
            acol_ptr.copy(), acol_row.copy(), np.zeros(3, dtype=np.int64))


@njit(**_opts)
def sparse_lu_factor(De, sel, c, fac):
    """LU of A = De[sel][:, c] (``fac`` from :func:`new_factors`, overwritten).

    A refactorization on the last pivot sequence when that is valid and passes the
    threshold test, else a full factorization with partial pivoting. Returns False if a
    pivot is (relatively) zero, with the test of dense partial pivoting:
    max |column entry| <= 1e-13 max |A|: a singular configuration.
    """
    ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, stats = fac
    n = c.shape[0]
    amax = 0.0
    for j in range(n):
        cj = c[j]
        for t in range(aptr[j], aptr[j + 1]):
            v = abs(De[sel[arow[t]], cj])
            if v > amax:
                amax = v
    tiny = 1e-13 * max(amax, 1e-300)
    if stats[0] and _refactor(De, sel, c, fac, tiny):
        stats[2] += 1
        return True
    stats[0] = 0
    ok = _full_factor(De, sel, c, fac, tiny)
    if ok:
        stats[0] = 1
        stats[1] += 1
    return ok


@njit(**_opts)
def _refactor(De, sel, c, fac, tiny):
    """Numeric LU on the recorded pivot sequence and patterns; False if a pivot fails
    the threshold (w is left zero either way)."""
    ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, stats = fac
    n = c.shape[0]
    for j in range(n):
        cj = qcol[j]
        col = c[cj]
        for t in range(aptr[cj], aptr[cj + 1]):
            i = arow[t]
            w[i] = De[sel[i], col]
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
        if not (abs(d) > tiny and abs(d) >= REFACTOR_THRESHOLD * cmax):
            for i in range(n):
                w[i] = 0.0
            return False
        ud[j] = d
        inv = 1.0 / d
        for t in range(lcnt[j]):
            i = lidx[j, t]
            lval[j, t] = w[i] * inv
            w[i] = 0.0
    return True


@njit(**_opts)
def _full_factor(De, sel, c, fac, tiny):
    """Left-looking LU with partial pivoting; records the structural patterns."""
    ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, stats = fac
    n = c.shape[0]
    for i in range(n):
        pinv[i] = -1
        w[i] = 0.0
        mark[i] = False
    for j in range(n):
        cj = qcol[j]
        col = c[cj]
        for t in range(aptr[cj], aptr[cj + 1]):
            i = arow[t]
            w[i] = De[sel[i], col]
            mark[i] = True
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
        for i in range(n):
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


@njit(**_opts)
def sparse_lu_solve(fac, B, X):
    """Solve A X = B with the factors of :func:`sparse_lu_factor`.

    B (n, m) in the row order of A is overwritten (work); X (n, m) receives the
    solution in the column order of A.
    """
    ud, uval, lval, w, mark, perm, pinv, ucnt, uidx, lcnt, lidx, qcol, aptr, arow, stats = fac
    n = perm.shape[0]
    m = B.shape[1]
    for k in range(n):
        pk = perm[k]
        for t in range(lcnt[k]):
            i = lidx[k, t]
            f = lval[k, t]
            for col in range(m):
                B[i, col] -= f * B[pk, col]
    for j in range(n - 1, -1, -1):
        pj = perm[j]
        inv = 1.0 / ud[j]
        for col in range(m):
            B[pj, col] *= inv
        for t in range(ucnt[j]):
            k = uidx[j, t]
            f = uval[j, t]
            pk = perm[k]
            for col in range(m):
                B[pk, col] -= f * B[pj, col]
    for j in range(n):
        pj = perm[j]
        cj = qcol[j]
        for col in range(m):
            X[cj, col] = B[pj, col]


@njit(**_opts)
def kinematics_solve(x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, fac, have_lu,
                     positions_only=False):
    """Newton on D^(sel)(x) = (0, q); DF; x_dot; (D^2F q_dot) q_dot (paper eq. 3-8).

    ``tab`` is the deformation table tuple (types, cols, ncols, rows, nrows, par, bases, n_e).
    ``x`` is the predictor on entry and the solution on exit. ``fac`` (see
    :func:`new_factors`) holds the sparse LU of A at the previous solution (used for
    chord iterations when ``have_lu``) and is overwritten with the factorization at the
    new solution: one factorization per configuration serves DF and the convective term.
    Chord iterations need only the deformation values, so the first residual (at the
    predictor) is evaluated without the Jacobian; later iterates, usually the solution,
    get the full evaluation. With ``positions_only`` only x is computed (DF and the rates
    are returned as zeros, De is current only if a full Newton step needed it, and the
    factors are left as they were after a chord solve).

    Returns
    -------
    status, iterations, residual, worst (index into sel), e, De, DF (n_x, n_q), x_dot, D2F_qdqd
    """
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    n_x = x.shape[0]
    n_sel = sel.shape[0]
    n_q = q.shape[0]
    n_c = c.shape[0]
    e = np.empty(n_e)
    De = np.zeros((n_e, n_x))
    s = np.empty(n_e)
    target = np.zeros(n_sel)
    target[n_o:] = q
    r = np.empty((n_sel, 1))
    dx = np.empty((n_c, 1))
    it = 0
    res = 0.0
    res_prev = np.inf
    worst = 0
    status = KIN_OK
    two_pi = 2.0 * np.pi
    chord = have_lu
    de_ok = False
    while True:
        if chord and (it == 0 or positions_only):
            evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, e)
            de_ok = False
        else:
            evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
            de_ok = True
        res = 0.0
        for i in range(n_sel):
            k = sel[i]
            v = e[k] - target[i]
            if ang[k]:
                v -= two_pi * np.round(v / two_pi)
            r[i, 0] = v
            if abs(v) > res or not np.isfinite(v):
                res = abs(v)
                worst = i
        if res <= tol:
            break
        if it >= max_iter or not np.isfinite(res):
            status = KIN_NOT_CONVERGED
            break
        if chord and res > 0.1 * res_prev:
            chord = False  # slow chord convergence: switch to full Newton
        if not chord:
            if not de_ok:
                evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
                de_ok = True
            if not sparse_lu_factor(De, sel, c, fac):
                status = KIN_SINGULAR
                break
        sparse_lu_solve(fac, r, dx)
        for j in range(n_c):
            x[c[j]] -= dx[j, 0]
        res_prev = res
        it += 1
    DF = np.zeros((n_x, n_q))
    xd = np.zeros(n_x)
    z = np.zeros(n_x)
    if status == KIN_OK and not de_ok and not positions_only:
        # De at the solution, for DF
        evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
    if status != KIN_OK or positions_only:
        return status, it, res, worst, e, De, DF, xd, z
    # one factorization at the solution serves DF and the convective term
    if not sparse_lu_factor(De, sel, c, fac):
        return KIN_SINGULAR, it, res, worst, e, De, DF, xd, z
    R = np.zeros((n_sel, n_q))
    for k in range(n_q):
        R[n_o + k, k] = 1.0
    Xc = np.empty((n_c, n_q))
    sparse_lu_solve(fac, R, Xc)
    for j in range(n_c):
        for k in range(n_q):
            DF[c[j], k] = Xc[j, k]
    for j in range(n_c):
        i = c[j]
        acc = 0.0
        for k in range(n_q):
            acc += DF[i, k] * q_dot[k]
        xd[i] = acc
    evaluate_curvature(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, s)
    for i in range(n_sel):
        r[i, 0] = -s[sel[i]]
    sparse_lu_solve(fac, r, dx)
    for j in range(n_c):
        z[c[j]] = dx[j, 0]
    return status, it, res, worst, e, De, DF, xd, z


@njit(**_opts)
def eom_terms(x, xd, DF, z, q, q_dot, n_m, dim, mtab, M_w, f_w, f_x, K_eps, C_eps):
    """Mbar and h of eq. 13 from the KIN result (x, x_dot, DF, (D^2F q_dot) q_dot).

    DW = W_x DF, b_w = W_x z + ((D^2 W) x_dot) x_dot,
    Mbar = DW^T M_w DW, h = DW^T (f_w - M_w b_w) + DF^T f_x - [0; K eps + C eps_dot].
    The products use the structure: W_x has nonzeros only in each mass element's
    columns, and M_w is block diagonal with one block per mass element (its rows).
    """
    types, cols, ncols, rows, nrows, par, bases, n_w = mtab
    n_x = x.shape[0]
    n_q = q.shape[0]
    w = np.empty(n_w)
    Dw = np.zeros((n_w, n_x))
    s = np.empty(n_w)
    evaluate_all(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, True, w, Dw, s)
    DW = np.zeros((n_w, n_q))
    b = np.empty(n_w)
    for k in range(types.shape[0]):
        for i in range(rows[k], rows[k] + nrows[k]):
            acc = s[i]
            for jj in range(ncols[k]):
                j = cols[k, jj]
                d = Dw[i, j]
                if d != 0.0:
                    acc += d * z[j]
                    for a in range(n_q):
                        DW[i, a] += d * DF[j, a]
            b[i] = acc
    # MDW = M_w DW and g = f_w - M_w b, block by block
    MDW = np.zeros((n_w, n_q))
    g = np.empty(n_w)
    for k in range(types.shape[0]):
        r0, r1 = rows[k], rows[k] + nrows[k]
        for i in range(r0, r1):
            acc = f_w[i]
            for i2 in range(r0, r1):
                mv = M_w[i, i2]
                if mv != 0.0:
                    acc -= mv * b[i2]
                    for a in range(n_q):
                        MDW[i, a] += mv * DW[i2, a]
            g[i] = acc
    Mbar = np.empty((n_q, n_q))
    h = np.zeros(n_q)
    for a in range(n_q):
        for b2 in range(a, n_q):
            acc = 0.0
            for i in range(n_w):
                acc += DW[i, a] * MDW[i, b2]
            Mbar[a, b2] = acc
            Mbar[b2, a] = acc
        acc = 0.0
        for i in range(n_w):
            acc += DW[i, a] * g[i]
        for j in range(n_x):
            acc += DF[j, a] * f_x[j]
        h[a] = acc
    n_eps = K_eps.shape[0]
    for i in range(n_eps):
        acc = 0.0
        for j in range(n_eps):
            acc += K_eps[i, j] * q[n_m + j] + C_eps[i, j] * q_dot[n_m + j]
        h[n_m + i] -= acc
    return Mbar, h, DW, b


@njit(**_opts)
def spd_solve(M, f):
    """Solve M y = f for symmetric positive definite M by Cholesky; (ok, y)."""
    n = M.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 1e-14 * max(abs(M[j, j]), 1e-300):
            return False, np.zeros(n)
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    y = f.copy()
    for i in range(n):
        for k in range(i):
            y[i] -= L[i, k] * y[k]
        y[i] /= L[i, i]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            y[i] -= L[k, i] * y[k]
        y[i] /= L[i, i]
    return True, y


@njit(**_opts)
def rhs_accelerations(x, q, q_dot, u, qdd_p, idx_d, idx_p, n_m, dim, tab, sel, c, n_o, ang, tol,
                      max_iter, fac, have_lu, mtab, M_w, f_w, f_x, K_eps, C_eps):
    """KIN, eq. 13 and the accelerations in one compiled call (the DYN hot path).

    Mixed inputs: entries idx_p of q_dd are prescribed (qdd_p); the others solve
    Mbar_dd q_dd_d = (h + B u)_d - Mbar_dp q_dd_p.

    Returns
    -------
    status (KIN status, or 3 when Mbar_dd is not positive definite), iterations, residual,
    worst, e, DF, q_dd
    """
    status, it, res, worst, e, De, DF, xd, z = kinematics_solve(
        x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, fac, have_lu)
    n_q = q.shape[0]
    qdd = np.zeros(n_q)
    if status != KIN_OK:
        return status, it, res, worst, e, DF, qdd
    Mbar, h, DW, b = eom_terms(x, xd, DF, z, q, q_dot, n_m, dim, mtab, M_w, f_w, f_x, K_eps, C_eps)
    for i in range(n_m):
        h[i] += u[i]
    nd = idx_d.shape[0]
    np_ = idx_p.shape[0]
    Mdd = np.empty((nd, nd))
    fd = np.empty(nd)
    for a in range(nd):
        ia = idx_d[a]
        acc = h[ia]
        for k in range(np_):
            acc -= Mbar[ia, idx_p[k]] * qdd_p[k]
        fd[a] = acc
        for b2 in range(nd):
            Mdd[a, b2] = Mbar[ia, idx_d[b2]]
    ok, y = spd_solve(Mdd, fd)
    if not ok:
        return 3, it, res, worst, e, DF, qdd
    for a in range(nd):
        qdd[idx_d[a]] = y[a]
    for k in range(np_):
        qdd[idx_p[k]] = qdd_p[k]
    return status, it, res, worst, e, DF, qdd


# ---------------------------------------------------------------- compiled plant for TR-BDF2
PLANT_JUMP, PLANT_SLOW = 10, 11


@njit(**_opts)
def plant_rhs(t, y, u, x_last, q_last, DF_last, e_last, fac, have, max_jump, idx_d, idx_p, n_m,
              dim, tab, sel, c, n_o, ang, tol, max_iter, mtab, M_w, f_w, f_x, K_eps, C_eps,
              prof):
    """State derivative [q_dot, q_dd] at time t (s) with the KIN workspace (x_last, q_last,
    DF_last, e_last, fac, have) updated in place.

    Entries idx_p are prescribed actuators: their coordinates, rates and accelerations are
    the motion profiles at t (``prof = (kinds_m, par_m, kinds_f, par_f, idx_f, knots)``,
    row k of the motion table for actuator idx_p[k], :func:`profile_eval`), whatever y
    holds there; f is zero at those entries (they are placeholders that the caller
    overwrites with the profile). The force profiles (row j for actuator idx_f[j]) are
    added to u.

    Returns status (0, a KIN/mass status of :func:`rhs_accelerations`, or PLANT_JUMP when q
    is more than ``max_jump`` from the last solution) and f.
    """
    n = q_last.shape[0]
    f = np.empty(2 * n)
    q = y[:n].copy()
    qd = y[n:].copy()
    kinds_m, par_m, kinds_f, par_f, idx_f, knots = prof
    qdd_p = np.empty(idx_p.shape[0])
    for k in range(idx_p.shape[0]):
        i = idx_p[k]
        q[i], qd[i], qdd_p[k] = profile_eval(kinds_m[k], par_m[k], knots, t)
    uu = u.copy()
    for j in range(idx_f.shape[0]):
        uu[idx_f[j]] += profile_eval(kinds_f[j], par_f[j], knots, t)[0]
    dq = q - q_last
    jump = 0.0
    for i in range(n):
        if not abs(dq[i]) <= jump:
            jump = abs(dq[i])
    if not jump <= max_jump:
        return PLANT_JUMP, f
    x = x_last + DF_last @ dq
    status, it, res, worst, e, DF, qdd = rhs_accelerations(
        x, q, qd, uu, qdd_p, idx_d, idx_p, n_m, dim, tab, sel, c, n_o, ang, tol, max_iter,
        fac, have[0], mtab, M_w, f_w, f_x, K_eps, C_eps)
    have[0] = False
    if status != KIN_OK:
        return status, f
    have[0] = True
    x_last[:] = x
    q_last[:] = q
    DF_last[:, :] = DF
    e_last[:] = e
    f[:n] = qd
    f[n:] = qdd
    for k in range(idx_p.shape[0]):
        f[idx_p[k]] = 0.0
        f[n + idx_p[k]] = 0.0
    return 0, f


@njit(**_opts)
def plant_newton(t, y, b, dh, Minv, eta0, atol, rtol, newton_iter, u, x_last, q_last, DF_last,
                 e_last, fac, have, max_jump, idx_d, idx_p, n_m, dim, tab, sel, c, n_o, ang,
                 tol, max_iter, mtab, M_w, f_w, f_x, K_eps, C_eps, prof):
    """Simplified Newton on y - dh f(t, y) = b (one TR-BDF2 stage at time t) in one call.

    Same iteration and stopping rule as ``integrators.TRBDF2._newton``.
    Returns status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y, f at the last iterate
    before the final update, eta, iterations.
    """
    prev = np.inf
    eta = max(eta0, 1e-16) ** 0.8
    f = np.zeros(y.shape[0])
    for it in range(newton_iter):
        st, f = plant_rhs(t, y, u, x_last, q_last, DF_last, e_last, fac, have, max_jump, idx_d,
                          idx_p, n_m, dim, tab, sel, c, n_o, ang, tol, max_iter, mtab, M_w, f_w,
                          f_x, K_eps, C_eps, prof)
        if st != 0:
            return st, y, f, eta, it + 1
        G = y - dh * f - b
        dy = -(Minv @ G)
        y = y + dy
        nrm = 0.0
        for i in range(y.shape[0]):
            v = abs(dy[i]) / (atol + rtol * abs(y[i]))
            if not v <= nrm:
                nrm = v
        if not np.isfinite(nrm):
            return PLANT_SLOW, y, f, eta, it + 1
        if it:
            theta = nrm / prev
            if theta >= 0.9:
                return PLANT_SLOW, y, f, eta, it + 1
            eta = theta / (1.0 - theta)
        if eta * nrm <= 1.0 or nrm <= 1e-3:
            return 0, y, f, eta, it + 1
        prev = nrm
    return PLANT_SLOW, y, f, eta, newton_iter


@njit(**_opts)
def plant_trbdf2(t, y, f0, have_f0, h, gamma, d, c1, c0, Minv, eta_io, f_prev, use_prev, atol,
                 rtol, newton_iter, u, x_last, q_last, DF_last, e_last, fac, have, max_jump,
                 idx_d, idx_p, n_m, dim, tab, sel, c, n_o, ang, tol, max_iter, mtab, M_w, f_w,
                 f_x, K_eps, C_eps, prof):
    """One TR-BDF2 step from time t of ``integrators.TRBDF2`` (both stages) in one call.

    Same predictors, iterations and stopping rules as ``TRBDF2._step_plant``: the
    trapezoidal stage to t + gamma h from y + gamma h f0 (plus the quadratic term with
    f_prev when ``use_prev``), then the BDF2 stage from the quadratic through f0 and
    f(t + gamma h). ``eta_io[0]`` carries the Newton contraction estimate between
    stages and steps (updated after each successful stage).

    Returns
    -------
    status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y1, f0, right-hand sides
    evaluated, Newton iterations of stage 1 and of stage 2 (0 if not reached)
    """
    n_rhs = 0
    if not have_f0:
        st, f0 = plant_rhs(t, y, u, x_last, q_last, DF_last, e_last, fac, have, max_jump,
                           idx_d, idx_p, n_m, dim, tab, sel, c, n_o, ang, tol, max_iter, mtab,
                           M_w, f_w, f_x, K_eps, C_eps, prof)
        n_rhs += 1
        if st != 0:
            return st, y, f0, n_rhs, 0, 0
    dh = d * h
    yg0 = y + gamma * h * f0
    if use_prev:
        yg0 += (0.5 * gamma * gamma * h) * (f0 - f_prev)
    st, yg, fg, eta, its1 = plant_newton(
        t + gamma * h, yg0, y + dh * f0, dh, Minv, eta_io[0], atol, rtol, newton_iter, u, x_last,
        q_last, DF_last, e_last, fac, have, max_jump, idx_d, idx_p, n_m, dim, tab, sel, c, n_o,
        ang, tol, max_iter, mtab, M_w, f_w, f_x, K_eps, C_eps, prof)
    n_rhs += its1
    if st != 0:
        return st, y, f0, n_rhs, its1, 0
    eta_io[0] = eta
    y1 = y + h * (f0 + (fg - f0) / (2 * gamma))
    st, y1, f1, eta, its2 = plant_newton(
        t + h, y1, c1 * yg - c0 * y, dh, Minv, eta_io[0], atol, rtol, newton_iter, u, x_last,
        q_last, DF_last, e_last, fac, have, max_jump, idx_d, idx_p, n_m, dim, tab, sel, c, n_o,
        ang, tol, max_iter, mtab, M_w, f_w, f_x, K_eps, C_eps, prof)
    n_rhs += its2
    if st != 0:
        return st, y, f0, n_rhs, its1, its2
    eta_io[0] = eta
    return 0, y1, f0, n_rhs, its1, its2


# ---------------------------------------------------------------- compiled Radau IIA (RADAU5)
# The integrator of :func:`flexarm_model.radau.simulate_compiled`. It lives here, with
# plant_rhs, because numba's cache of a function is keyed on its own source file only:
# in another module it would keep a stale copy of the kernels it calls.
#
# Compiled Radau IIA (order 5) integration of the plant, the whole run in one call.
#
# The method is RADAU5 of Hairer and Wanner (Solving Ordinary Differential Equations II,
# 2nd ed., Springer 1996, sec. IV.8; "HW" below): the three-stage Radau IIA collocation
# method (order 5, stage order 3, stiffly accurate, L-stable), with
#
# * the stage equations solved by simplified Newton in the variables W = (T^-1 (x) I) Z,
#   where A^-1 = T Lambda T^-1 has one real eigenvalue gamma and a complex pair
#   alpha +- i beta: one real system (gamma/h I - J) and one complex system
#   ((alpha + i beta)/h I - J) per iteration (HW IV.8, eq. 8.15-8.17), each condensed
#   to n_q unknowns with the structure y = [q, q_dot], f_q = q_dot (:func:`_radau_factor`);
# * the Newton stopping rule eta ||dW|| <= kappa (eta = theta / (1 - theta) from the
#   observed contraction theta, the last step's eta to the power 0.8 on the first
#   iteration), and the early exit when the iteration is predicted not to converge
#   within the allowed iterations (HW IV.8, eq. 8.10-8.13);
# * the Jacobian J reused across steps while the contraction stays fast, and the LU
#   factors kept while the step size changes by less than 20 % (HW IV.8, "Step size
#   selection" and the RADAU5 code's parameters THET, QUOT1, QUOT2);
# * the embedded third-order error estimate filtered by (I - h gamma0 J)^-1,
#   gamma0 = 1/gamma, recomputed once from f(t, y + err) after a rejected first or
#   repeated step (HW IV.8, eq. 8.19-8.20);
# * the predictive (Gustafsson) step size controller (HW IV.8, eq. 8.25);
# * the collocation polynomial of the last step extrapolated as the Newton starting
#   guess and evaluated for dense output (HW IV.8, eq. 8.12 and "Continuous output").
#
# The error norm is the RMS of err / (atol + rtol max(|y_n|, |y_n+1|)), as in
# ``scipy.integrate.Radau``, so that tolerances mean the same in both.
#
# The right-hand side is :func:`flexarm_model.kernels.plant_rhs` (KIN + eq. 13 + the
# mixed-input solve) with the KIN workspace ``ws`` and constants ``consts`` of
# :class:`flexarm_model.dynamics.CompiledPlant`, passed through as tuples.

#: status codes of :func:`radau5_plant`
RADAU_OK, RADAU_STEP_TOO_SMALL, RADAU_PLANT_FAILED, RADAU_MAX_STEPS = 0, 1, 2, 3

#: Newton iterations per step (RADAU5's NIT)
NEWTON_MAX_ITER = 7


# ---------------------------------------------------------------- dense LU (real and complex)
@njit(**_opts)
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


@njit(**_opts)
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


# ---------------------------------------------------------------- pieces of a step
@njit(**_opts)
def _radau_rms(v, scale):
    n = v.shape[0]
    acc = 0.0
    for i in range(n):
        r = v[i] / scale[i]
        acc += r * r
    return np.sqrt(acc / n)


@njit(**_opts)
def _radau_f(t, y, t_ok, y_ok, u, ws, consts):
    """plant_rhs at (t, y), with continuation from (t_ok[0], y_ok), the last successful call.

    plant_rhs refuses a state more than its max_jump from the last KIN solution
    (PLANT_JUMP; see docs/formulation.md, KIN: a far jump could converge to a mirrored
    assembly). Then the path from y_ok to y is split into 2, then 8 equal pieces, as
    :meth:`flexarm_model.kinematics.Kinematics.predict` does in Python; a state still
    farther is left failed (the step is too large). On success y_ok becomes y.
    Returns (status, f, evaluations).
    """
    st, f = plant_rhs(t, y, u, *ws, *consts)
    nfev = 1
    pieces = 2
    n = y.shape[0]
    while st == PLANT_JUMP and pieces <= 8:
        y_start = y_ok.copy()
        t_start = t_ok[0]
        ys = np.empty(n)
        for k in range(1, pieces + 1):
            if k == pieces:
                ys[:] = y
                ts = t
            else:
                for j in range(n):
                    ys[j] = y_start[j] + (k / pieces) * (y[j] - y_start[j])
                ts = t_start + (k / pieces) * (t - t_start)
            st, f = plant_rhs(ts, ys, u, *ws, *consts)
            nfev += 1
            if st != 0:
                break
            y_ok[:] = ys
            t_ok[0] = ts
        pieces *= 4
    if st == 0:
        y_ok[:] = y
        t_ok[0] = t
    return st, f, nfev


@njit(**_opts)
def _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, ws, consts):
    """Forward-difference Jacobian of plant_rhs at (t, y) into J; frozen rows and columns zero.

    Column j uses the step 1e-7 max(|y_j|, 1) (as :func:`flexarm_model.integrators.
    jacobian_fd`), rounded so that y_j + d is exact. Frozen components (locked actuator
    coordinates and their rates) have f = 0 identically: their columns are set to zero,
    which decouples them in the Newton systems, so they stay exactly constant. When
    the KIN predictor was last used away from y (y_ok != y), f(y) is evaluated again
    first, so that every difference is taken from one KIN predictor base. Returns
    (status of the first failing plant_rhs or 0, evaluations).
    """
    n = y.shape[0]
    nfev = 0
    same = t_ok[0] == t
    for j in range(n):
        if y_ok[j] != y[j]:
            same = False
    if not same:
        st, f0, nfev = _radau_f(t, y, t_ok, y_ok, u, ws, consts)
        if st != 0:
            return st, nfev
    yj = y.copy()
    for j in range(n):
        if frozen[j]:
            for i in range(n):
                J[i, j] = 0.0
            continue
        yj[j] = y[j] + 1e-7 * max(abs(y[j]), 1.0)
        d = yj[j] - y[j]
        st, fj, ne = _radau_f(t, yj, t_ok, y_ok, u, ws, consts)
        nfev += ne
        yj[j] = y[j]
        if st != 0:
            return st, nfev
        for i in range(n):
            J[i, j] = (fj[i] - f0[i]) / d
    for i in range(n):
        if frozen[i]:
            for j in range(n):
                J[i, j] = 0.0
    return 0, nfev


@njit(**_opts)
def _radau_factor(J, mu, free_q, S, piv):
    """LU factors of the condensed iteration matrix S = mu I - J_v - J_q P / mu.

    The state is y = [q, q_dot] with f_q = P q_dot exactly (P = diag(free_q): zero at
    locked coordinates), so J = [[0, P], [J_q, J_v]] and (mu I - J) x = r reduces to
    S x_2 = r_2 + J_q r_1 / mu, x_1 = (r_1 + P x_2) / mu (n_q unknowns instead of 2 n_q:
    an eighth of the factorization work; cf. the second-order option of RADAU5, HW
    IV.8 "Implementation"). mu real (gamma/h) or complex ((alpha + i beta)/h).
    Returns False if S is singular.
    """
    nq = S.shape[0]
    for i in range(nq):
        for j in range(nq):
            v = mu * 0.0 - J[nq + i, nq + j]
            if free_q[j]:
                v -= J[nq + i, j] / mu
            S[i, j] = v
        S[i, i] += mu
    return _radau_lu_factor(S, piv)


@njit(**_opts)
def _radau_solve(S, piv, J, mu, free_q, r):
    """Solve (mu I - J) x = r with the factors of :func:`_radau_factor`; r (2 n_q,) overwritten."""
    nq = S.shape[0]
    b = np.empty(nq, dtype=S.dtype)
    for i in range(nq):
        acc = r[nq + i]
        for j in range(nq):
            acc += J[nq + i, j] * r[j] / mu
        b[i] = acc
    _radau_lu_solve(S, piv, b)
    for i in range(nq):
        r[nq + i] = b[i]
        if free_q[i]:
            r[i] = (r[i] + b[i]) / mu
        else:
            r[i] = r[i] / mu


@njit(**_opts)
def _radau_dense(Q, y_old, s, out):
    """Collocation polynomial y_old + Q[0] s + Q[1] s^2 + Q[2] s^3 into out."""
    n = y_old.shape[0]
    for j in range(n):
        out[j] = y_old[j] + s * (Q[0, j] + s * (Q[1, j] + s * Q[2, j]))


@njit(**_opts)
def _radau_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws, consts):
    """Starting step of HW I (Solving ODEs I, sec. II.4), for an error of order 3 + 1.

    Returns (h, evaluations); h = 1e-6 (t_end - t0) if the trial evaluation fails.
    """
    n = y.shape[0]
    span = t_end - t0
    scale = atol + rtol * np.abs(y)
    d0 = _radau_rms(y, scale)
    d1 = _radau_rms(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    y1 = y + h0 * f0
    st, f1 = plant_rhs(t0 + h0, y1, u, *ws, *consts)
    if st != 0:
        return min(1e-6 * span, max_step), 1
    y_ok[:] = y1
    t_ok[0] = t0 + h0
    d2 = _radau_rms(f1 - f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 4.0)
    return min(100.0 * h0, h1, span, max_step), 1


# ---------------------------------------------------------------- the integrator
@njit(**_opts)
def radau5_plant(y0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step, max_steps, frozen,
                 thet, newton_tol, u, tableau, ws, consts):
    """Integrate d/dt y = plant_rhs(y) from (t0, y0) to t_end with RADAU5 (HW IV.8).

    Parameters
    ----------
    y0 : ndarray (n,)
        Initial state [q, q_dot] (m or rad, m/s or rad/s), n = 2 n_q; the Newton
        systems are condensed with f_q = q_dot (:func:`_radau_factor`), which plant_rhs gives.
    t0, t_end : float
        Time interval (s), t_end > t0.
    t_eval : ndarray (m,)
        Output times (s), increasing, inside [t0, t_end]; used when ``dense``.
    dense : bool
        Output at t_eval (collocation polynomial, HW IV.8 "Continuous output");
        otherwise at t0 and at every accepted step.
    rtol : float
        Relative tolerance (> 0).
    atol : ndarray (n,)
        Absolute tolerances (units of y, > 0).
    h_first : float
        First step (s); <= 0 selects it (HW I, II.4).
    max_step : float
        Largest step (s).
    max_steps : int
        Most accepted plus rejected steps.
    frozen : ndarray (n,) of bool
        Components with f identically zero (locked actuators and their rates).
    thet : float
        Jacobian reuse threshold: after an accepted step whose Newton contraction
        theta exceeded thet, J is recomputed (RADAU5's THET).
    newton_tol : float
        kappa of the Newton stopping rule eta ||dW|| <= kappa (RADAU5's FNEWT; the
        norm is the error norm, so kappa is a fraction of the tolerance); <= 0 selects
        max(10 eps / rtol, min(0.03, sqrt(rtol))) as scipy does (RADAU5's default).
    u : ndarray (n_m,)
        Held actuator forces (N, N m).
    tableau : tuple
        :data:`TABLEAU`.
    ws, consts : tuple
        KIN workspace and constants of :class:`flexarm_model.dynamics.CompiledPlant`
        (updated in place through plant_rhs).

    Returns
    -------
    status : int
        RADAU_OK, RADAU_STEP_TOO_SMALL, RADAU_PLANT_FAILED (plant_rhs failed at the
        state y_fail even with a step below the smallest allowed), RADAU_MAX_STEPS.
    t_out : ndarray (k,)
    y_out : ndarray (k, n)
        Outputs reached (all of t_eval on success).
    stats : ndarray (7,) of int64
        nfev, njev, nlu, steps (accepted + rejected), accepted, rejected, Newton iterations.
    t_fail : float
        Time where the integration stopped (t_end on success).
    y_fail : ndarray (n,)
        State where plant_rhs last failed (RADAU_PLANT_FAILED), else the last state.
    plant_status : int
        Last nonzero plant_rhs status (0 if none).
    """
    c, T, TI, P, E, gamma, alpha, beta = tableau
    n = y0.shape[0]
    eps = 2.220446049250313e-16
    nit = NEWTON_MAX_ITER
    safe = 0.9
    facl, facr = 5.0, 0.125  # step size change between 1/5 and 8 (RADAU5's FACL, FACR)
    quot1, quot2 = 1.0, 1.2  # keep h and the LU factors when hnew/h is in [quot1, quot2]
    fnewt = newton_tol if newton_tol > 0.0 else max(10.0 * eps / rtol, min(0.03, np.sqrt(rtol)))
    span = t_end - t0
    stats = np.zeros(7, dtype=np.int64)
    nfev, njev, nlu, nstep, naccpt, nrejct, nnewt = 0, 0, 0, 0, 0, 0, 0
    plant_status = 0

    # outputs
    if dense:
        m_out = t_eval.shape[0]
        t_out = t_eval.copy()
    else:
        m_out = 64
        t_out = np.empty(m_out)
    y_out = np.empty((m_out, n))
    k_out = 0

    y = y0.copy()
    t = t0
    y_fail = y0.copy()
    y_ok = y0.copy()       # state of the last successful plant_rhs: the KIN predictor's base
    t_ok = np.array([t0])  # and its time
    st, f0, ne = _radau_f(t, y, t_ok, y_ok, u, ws, consts)
    nfev += ne
    if st != 0:
        stats[0] = nfev
        return RADAU_PLANT_FAILED, t_out[:0], y_out[:0], stats, t, y_fail, st
    if dense:
        while k_out < m_out and t_eval[k_out] <= t0:
            y_out[k_out] = y
            k_out += 1
    else:
        t_out[0] = t
        y_out[0] = y
        k_out = 1

    if h_first > 0.0:
        h = min(h_first, max_step, span)
    else:
        h, ne = _radau_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws,
                                    consts)
        nfev += ne
    J = np.empty((n, n))
    nq = n // 2
    free_q = np.empty(nq, dtype=np.bool_)
    for i in range(nq):
        free_q[i] = not frozen[i]
    Sr = np.empty((nq, nq))
    Sc = np.empty((nq, nq), dtype=np.complex128)
    pr = np.empty(nq, dtype=np.int64)
    pc = np.empty(nq, dtype=np.int64)
    mur = 1.0
    muc = complex(1.0, 0.0)
    st, ne = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, ws, consts)
    nfev += ne
    njev += 1
    if st != 0:
        stats[0], stats[1] = nfev, njev
        return RADAU_PLANT_FAILED, t_out[:k_out], y_out[:k_out], stats, t, y_fail, st
    caljac = True          # J is evaluated at the current (t, y)
    need_lu = True
    first = True
    reject = False
    last = False
    faccon = 1.0
    theta = thet
    hacc = h
    erracc = 1e-2
    h_old = h
    Z = np.zeros((3, n))
    W = np.zeros((3, n))
    F = np.zeros((3, n))
    Q = np.zeros((3, n))    # collocation polynomial of the last accepted step
    Z3_old = np.zeros(n)
    have_poly = False
    scale = np.empty(n)
    g1 = np.empty(n)
    gc = np.empty(n, dtype=np.complex128)
    ze = np.empty(n)
    err = np.empty(n)
    ynew = np.empty(n)
    ys = np.empty(n)
    status = RADAU_OK

    while t < t_end:
        if nstep >= max_steps:
            status = RADAU_MAX_STEPS
            break
        h_min = 10.0 * eps * max(abs(t), abs(t_end))
        if h < h_min:
            # persistent plant failures since the last accepted step: report the plant's state
            status = RADAU_PLANT_FAILED if plant_status != 0 else RADAU_STEP_TOO_SMALL
            break
        if t + 1.0001 * h >= t_end:
            if h != t_end - t:
                need_lu = True
            h = t_end - t
            last = True
        if need_lu:
            mur = gamma / h
            muc = complex(alpha / h, beta / h)
            ok = _radau_factor(J, mur, free_q, Sr, pr) and _radau_factor(J, muc, free_q, Sc, pc)
            nlu += 1
            need_lu = False
            if not ok:  # singular iteration matrix: smaller step (RADAU5: at most 5 times)
                h *= 0.5
                need_lu = True
                last = False
                reject = True
                nstep += 1
                continue
        nstep += 1

        # starting guess: extrapolated collocation polynomial of the last step (HW eq. 8.12)
        if have_poly:
            for i in range(3):
                s = 1.0 + c[i] * h / h_old
                for j in range(n):
                    Z[i, j] = s * (Q[0, j] + s * (Q[1, j] + s * Q[2, j])) - Z3_old[j]
        else:
            Z[:, :] = 0.0
        for a in range(3):
            for j in range(n):
                W[a, j] = TI[a, 0] * Z[0, j] + TI[a, 1] * Z[1, j] + TI[a, 2] * Z[2, j]
        for j in range(n):
            scale[j] = atol[j] + rtol * abs(y[j])

        # simplified Newton (HW eq. 8.15-8.17, stopping rule 8.10-8.13)
        faccon = max(faccon, eps) ** 0.8
        theta = abs(thet)
        converged = False
        hhfac = 0.5
        plant_bad = False
        dyno_old = 1.0
        thq_old = 1.0
        newt = 0
        fr = gamma / h
        ar, br = alpha / h, beta / h
        while newt < nit:
            for i in range(3):
                for j in range(n):
                    ys[j] = y[j] + Z[i, j]
                st, fi, ne = _radau_f(t + c[i] * h, ys, t_ok, y_ok, u, ws, consts)
                nfev += ne
                if st != 0:
                    plant_bad = True
                    plant_status = st
                    y_fail[:] = ys
                    break
                F[i] = fi
            if plant_bad:
                break
            newt += 1
            nnewt += 1
            for j in range(n):
                a0 = TI[0, 0] * F[0, j] + TI[0, 1] * F[1, j] + TI[0, 2] * F[2, j]
                a1 = TI[1, 0] * F[0, j] + TI[1, 1] * F[1, j] + TI[1, 2] * F[2, j]
                a2 = TI[2, 0] * F[0, j] + TI[2, 1] * F[1, j] + TI[2, 2] * F[2, j]
                g1[j] = a0 - fr * W[0, j]
                gc[j] = complex(a1 - (ar * W[1, j] - br * W[2, j]),
                                a2 - (br * W[1, j] + ar * W[2, j]))
            _radau_solve(Sr, pr, J, mur, free_q, g1)
            _radau_solve(Sc, pc, J, muc, free_q, gc)
            acc = 0.0
            for j in range(n):
                r0 = g1[j] / scale[j]
                r1 = gc[j].real / scale[j]
                r2 = gc[j].imag / scale[j]
                acc += r0 * r0 + r1 * r1 + r2 * r2
            dyno = np.sqrt(acc / (3 * n))
            if not np.isfinite(dyno):
                break
            if newt > 1 and newt < nit:
                thq = dyno / dyno_old
                if newt == 2:
                    theta = thq
                else:
                    theta = np.sqrt(thq * thq_old)
                thq_old = thq
                if theta < 0.99:
                    faccon = theta / (1.0 - theta)
                    dyth = faccon * dyno * theta ** (nit - 1 - newt) / fnewt
                    if dyth >= 1.0:  # predicted not to converge in time: smaller step
                        qnewt = max(1e-4, min(20.0, dyth))
                        hhfac = 0.8 * qnewt ** (-1.0 / (4.0 + nit - 1 - newt))
                        break
                else:
                    break
            dyno_old = max(dyno, eps)
            for j in range(n):
                W[0, j] += g1[j]
                W[1, j] += gc[j].real
                W[2, j] += gc[j].imag
            for i in range(3):
                for j in range(n):
                    Z[i, j] = T[i, 0] * W[0, j] + T[i, 1] * W[1, j] + T[i, 2] * W[2, j]
            if faccon * dyno <= fnewt or dyno == 0.0:
                converged = True
                break

        if not converged:
            # unexpected step rejection (RADAU5 label 78 and the slow-convergence exit)
            h *= hhfac
            reject = True
            last = False
            need_lu = True
            if not caljac and not plant_bad:
                st, ne = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, ws, consts)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = RADAU_PLANT_FAILED, st
                    y_fail[:] = y
                    break
            continue

        # error estimate (HW eq. 8.19-8.20)
        for j in range(n):
            ynew[j] = y[j] + Z[2, j]
            ze[j] = (E[0] * Z[0, j] + E[1] * Z[1, j] + E[2] * Z[2, j]) / h
            err[j] = f0[j] + ze[j]
            scale[j] = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        _radau_solve(Sr, pr, J, mur, free_q, err)
        err_norm = _radau_rms(err, scale)
        if err_norm >= 1.0 and (first or reject):
            for j in range(n):
                ys[j] = y[j] + err[j]
            st, fe = plant_rhs(t, ys, u, *ws, *consts)  # no continuation: err may be large
            nfev += 1
            if st == 0:
                y_ok[:] = ys
                t_ok[0] = t
                for j in range(n):
                    err[j] = fe[j] + ze[j]
                _radau_solve(Sr, pr, J, mur, free_q, err)
                err_norm = _radau_rms(err, scale)
        if not np.isfinite(err_norm):
            err_norm = 1e10

        fac = min(safe, safe * (1.0 + 2.0 * nit) / (newt + 2.0 * nit))
        quot = max(facr, min(facl, err_norm ** 0.25 / fac))
        hnew = h / quot

        if err_norm < 1.0:
            st, fnew, ne = _radau_f(t + h if not last else t_end, ynew, t_ok, y_ok, u, ws, consts)
            nfev += ne
            if st != 0:  # should not happen next to the converged stage 3; be safe
                plant_status = st
                y_fail[:] = ynew
                h *= 0.5
                reject = True
                last = False
                need_lu = True
                continue
            first = False
            naccpt += 1
            plant_status = 0  # failures before this accepted step were resolved
            # predictive controller of Gustafsson (HW eq. 8.25)
            if naccpt > 1:
                facgus = (hacc / h) * (err_norm * err_norm / erracc) ** 0.25 / safe
                facgus = max(facr, min(facl, facgus))
                quot = max(quot, facgus)
                hnew = h / quot
            hacc = h
            erracc = max(1e-2, err_norm)
            # collocation polynomial of this step, outputs inside it
            for k in range(3):
                for j in range(n):
                    Q[k, j] = P[0, k] * Z[0, j] + P[1, k] * Z[1, j] + P[2, k] * Z[2, j]
            t_new = t_end if last else t + h
            if dense:
                while k_out < m_out and t_eval[k_out] <= t_new:
                    if t_eval[k_out] == t_new:
                        y_out[k_out] = ynew
                    else:
                        _radau_dense(Q, y, (t_eval[k_out] - t) / h, y_out[k_out])
                    k_out += 1
            else:
                if k_out == m_out:
                    m_out *= 2
                    t2 = np.empty(m_out)
                    y2 = np.empty((m_out, n))
                    t2[:k_out] = t_out[:k_out]
                    y2[:k_out] = y_out[:k_out]
                    t_out, y_out = t2, y2
                t_out[k_out] = t_new
                y_out[k_out] = ynew
                k_out += 1
            Z3_old[:] = Z[2]
            have_poly = True
            h_old = h
            t = t_new
            y[:] = ynew
            f0 = fnew
            if reject:
                hnew = min(hnew, h)
            reject = False
            hnew = min(hnew, max_step)
            if last:
                break
            if theta > thet:
                st, ne = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, ws, consts)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = RADAU_PLANT_FAILED, st
                    y_fail[:] = y
                    break
                h = hnew
                need_lu = True
            else:
                caljac = False
                qt = hnew / h
                if not (qt >= quot1 and qt <= quot2):
                    h = hnew
                    need_lu = True
        else:
            # step rejected by the error test
            reject = True
            last = False
            if first:
                h *= 0.1
            else:
                h = hnew
            if naccpt >= 1:
                nrejct += 1
            need_lu = True

    stats[0], stats[1], stats[2], stats[3] = nfev, njev, nlu, nstep
    stats[4], stats[5], stats[6] = naccpt, nrejct, nnewt
    if status != RADAU_PLANT_FAILED:
        y_fail[:] = y
    return status, t_out[:k_out], y_out[:k_out], stats, t, y_fail, plant_status


# ---------------------------------------------------------------- drive profiles
# Time functions of the actuators (flexarm_model.profiles): prescribed motion e(t) or force
# u(t), each a kind code and a parameter row; tables (a CSV file, the task's plan) are quintic
# Hermite segments through knot rows (t, value, rate, acceleration) of one shared array.
# profile_eval is the one statement of every profile formula: the Python Profile objects
# call it, and the compiled plant evaluates it at every stage time.
PROFILE_CONST, PROFILE_RAMP, PROFILE_CYCLOIDAL, PROFILE_SPIN_UP = 0, 1, 2, 3
PROFILE_TRAPEZOIDAL, PROFILE_TABLE = 4, 5
#: parameters per profile row
PROFILE_NPAR = 6


@njit(**_opts)
def _hermite5_scalar(t0, t1, e0, v0, a0, e1, v1, a1, t):
    """Quintic Hermite through (value, rate, acceleration) at t0 and t1, at t (s)."""
    h = t1 - t0
    s = (t - t0) / h
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    b0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5
    b1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    b2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    b3 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
    b4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    b5 = 0.5 * s3 - s4 + 0.5 * s5
    d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4
    d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
    d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
    d3 = -d0
    d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
    d5 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
    c0 = -60.0 * s + 180.0 * s2 - 120.0 * s3
    c1 = -36.0 * s + 96.0 * s2 - 60.0 * s3
    c2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
    c3 = -c0
    c4 = -24.0 * s + 84.0 * s2 - 60.0 * s3
    c5 = 3.0 * s - 12.0 * s2 + 10.0 * s3
    p0, p1, p2, p3, p4, p5 = e0, v0 * h, a0 * h * h, e1, v1 * h, a1 * h * h
    e = b0 * p0 + b1 * p1 + b2 * p2 + b3 * p3 + b4 * p4 + b5 * p5
    ed = (d0 * p0 + d1 * p1 + d2 * p2 + d3 * p3 + d4 * p4 + d5 * p5) / h
    edd = (c0 * p0 + c1 * p1 + c2 * p2 + c3 * p3 + c4 * p4 + c5 * p5) / (h * h)
    return e, ed, edd


@njit(**_opts)
def profile_eval(kind, par, knots, t):
    """Value, rate and acceleration of one drive profile at time t (s).

    Parameters
    ----------
    kind : int
        PROFILE_* code.
    par : ndarray (PROFILE_NPAR,)
        CONST (value); RAMP, CYCLOIDAL (start, end, t0, duration); SPIN_UP (omega, ts,
        start, t0); TRAPEZOIDAL (start, end, t0, duration, t_acc); TABLE (first knot row,
        number of knots).
    knots : ndarray (k, 4)
        Knot rows (t, value, rate, acceleration) of the TABLE profiles.

    The motions start at rest at ``start`` before t0. RAMP: linear to ``end`` over the
    duration. CYCLOIDAL: start + (end - start)(s - sin(2 pi s)/(2 pi)), s = (t - t0)/T.
    SPIN_UP (Kane, Ryan and Banerjee 1987): start + (omega/ts)(tau^2/2 + (ts/(2 pi))^2
    (cos(2 pi tau/ts) - 1)) for tau = t - t0 < ts, start + omega (tau - ts/2) after.
    TRAPEZOIDAL: constant acceleration for t_acc, constant rate, constant deceleration
    (docs/paper-arm.md, Fig. 5 of the paper). TABLE: quintic Hermite between knots
    (value, rate and acceleration continuous); beyond the ends the value continues with the
    end rate, acceleration zero.
    """
    if kind == PROFILE_CONST:
        return par[0], 0.0, 0.0
    if kind == PROFILE_RAMP or kind == PROFILE_CYCLOIDAL or kind == PROFILE_TRAPEZOIDAL:
        a, b, t0, T = par[0], par[1], par[2], par[3]
        d = b - a
        tau = t - t0
        if tau <= 0.0:
            return a, 0.0, 0.0
        if tau >= T:
            return b, 0.0, 0.0
        s = tau / T
        if kind == PROFILE_RAMP:
            return a + d * s, d / T, 0.0
        if kind == PROFILE_CYCLOIDAL:
            w = 2.0 * np.pi * s
            return (a + d * (s - np.sin(w) / (2.0 * np.pi)), d / T * (1.0 - np.cos(w)),
                    d / (T * T) * 2.0 * np.pi * np.sin(w))
        ta = par[4]
        v = d / (T - ta)
        acc = v / ta
        if tau < ta:
            return a + 0.5 * acc * tau * tau, acc * tau, acc
        if tau > T - ta:
            r = T - tau
            return b - 0.5 * acc * r * r, acc * r, -acc
        return a + v * (tau - 0.5 * ta), v, 0.0
    if kind == PROFILE_SPIN_UP:
        om, ts, a, t0 = par[0], par[1], par[2], par[3]
        tau = t - t0
        if tau <= 0.0:
            return a, 0.0, 0.0
        if tau < ts:
            w = 2.0 * np.pi * tau / ts
            c = ts / (2.0 * np.pi)
            return (a + om / ts * (0.5 * tau * tau + c * c * (np.cos(w) - 1.0)),
                    om / ts * (tau - c * np.sin(w)), om / ts * (1.0 - np.cos(w)))
        return a + om * (tau - 0.5 * ts), om, 0.0
    # PROFILE_TABLE
    k0 = int(par[0])
    m = int(par[1])
    last = k0 + m - 1
    if t < knots[k0, 0]:
        return knots[k0, 1] + knots[k0, 2] * (t - knots[k0, 0]), knots[k0, 2], 0.0
    if t > knots[last, 0]:
        return knots[last, 1] + knots[last, 2] * (t - knots[last, 0]), knots[last, 2], 0.0
    lo, hi = k0, last
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if knots[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    return _hermite5_scalar(knots[lo, 0], knots[hi, 0], knots[lo, 1], knots[lo, 2],
                            knots[lo, 3], knots[hi, 1], knots[hi, 2], knots[hi, 3], t)


@njit(**_opts)
def profile_values(kinds, par, knots, t, out):
    """Every profile of a table at time t: out (n, 3) rows (value, rate, acceleration)."""
    for i in range(kinds.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = profile_eval(kinds[i], par[i], knots, t)
