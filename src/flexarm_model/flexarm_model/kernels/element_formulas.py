"""Scalar element formulas: D(x), D_x and ((D^2 D) a) a without jet arithmetic.

KIN needs e = D(x) (chord residuals), e with D_x (Newton matrix, DF) and the convective
term ((D^2 e) a) a (paper eq. 6-8); eq. 13 needs the mass coordinates with their gradient
and second rate. Each ``_x_element`` returns False (or -1) for an element it does not
handle, and the caller falls back to :func:`.jet_elements._e_element`.
"""
import numpy as np

from .codes import (BEAM_MASS, DRIVE_BASE, EULER_NORM, NODE_INERTIA, PLANAR_HINGE, POINT_MASS,
                    SPATIAL_BEAM, SPATIAL_HINGE, TRUSS, kernel)


# ---------------------------------------------------------------- scalar element formulas
# KIN needs e = D(x) (chord residuals), e with D_x (Newton matrix, DF) and
# ((D^2 e) a) a (convective term), and eq. 13 needs the mass coordinates with their
# gradient and second rate. For the spatial elements and trusses these are written
# here as plain scalar formulas, which skip the jet arithmetic above. They index the
# element tables directly (no array views: numba reference-counts every view, which
# cost more than the arithmetic). test_compiled_backend checks every one against the
# reference jets; the jets remain for the other elements.
# They are ordinary kernels, compiled once each and linked into their callers, not
# inlined in numba's IR (inline="always"): IR inlining re-typed and re-lowered every
# helper at every call site, 19 s of the cold compile for the four evaluate_* of
# assembly.py against 5 s now; the paper arm's simulate costs about 5 % more CPU.


@kernel
def _v_dir3(xe, o, bases, k, b, V, r):
    """V[r] = R(lam) b with lam = xe[o:o+4], as the quadratic forms lam^T H_i lam."""
    l0, l1, l2, l3 = xe[o], xe[o + 1], xe[o + 2], xe[o + 3]
    for i in range(3):
        V[r, i] = (bases[k, b, i, 0, 0] * l0 * l0 + bases[k, b, i, 1, 1] * l1 * l1
                   + bases[k, b, i, 2, 2] * l2 * l2 + bases[k, b, i, 3, 3] * l3 * l3
                   + 2.0 * (bases[k, b, i, 0, 1] * l0 * l1 + bases[k, b, i, 0, 2] * l0 * l2
                            + bases[k, b, i, 0, 3] * l0 * l3 + bases[k, b, i, 1, 2] * l1 * l2
                            + bases[k, b, i, 1, 3] * l1 * l3 + bases[k, b, i, 2, 3] * l2 * l3))


@kernel
def _vdot(V, a, b):
    return V[a, 0] * V[b, 0] + V[a, 1] * V[b, 1] + V[a, 2] * V[b, 2]


@kernel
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


@kernel
def _hdot(bases, k, b, i, j, v, o):
    """Row j of director b's quadratic form H_i times v[o:o+4]: (H_i v)_j."""
    return (bases[k, b, i, j, 0] * v[o] + bases[k, b, i, j, 1] * v[o + 1]
            + bases[k, b, i, j, 2] * v[o + 2] + bases[k, b, i, j, 3] * v[o + 3])


@kernel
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


@kernel
def _c_dot(V, D, C, a, b, scale):
    """Value, rate and second rate of scale * (u_a . u_b) from the triples of u_a, u_b."""
    v = V[a, 0] * V[b, 0] + V[a, 1] * V[b, 1] + V[a, 2] * V[b, 2]
    d = 0.0
    c = 0.0
    for i in range(3):
        d += D[a, i] * V[b, i] + V[a, i] * D[b, i]
        c += C[a, i] * V[b, i] + V[a, i] * C[b, i] + 2.0 * D[a, i] * D[b, i]
    return scale * v, scale * d, scale * c


@kernel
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


@kernel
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


@kernel
def _j_dir3(xe, o, bases, k, b, V, G, r):
    """Director R(lam) b (V[r]) and its gradient over lam = xe[o:o+4] (G[r], 3 x 4 = 2 H lam)."""
    for i in range(3):
        v = 0.0
        for j in range(4):
            hl = _hdot(bases, k, b, i, j, xe, o)
            v += hl * xe[o + j]
            G[r, i, j] = 2.0 * hl
        V[r, i] = v


@kernel
def _j_dot_dir(g, row, off, V, G, a, b, scale):
    """g[row, off:off+4] += scale * d(u_a . u_b)/d lam_a (u_b held)."""
    for j in range(4):
        g[row, off + j] += scale * (V[b, 0] * G[a, 0, j] + V[b, 1] * G[a, 1, j]
                                    + V[b, 2] * G[a, 2, j])


@kernel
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


# ---------------------------------------------------------------- assembly
@kernel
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


@kernel
def _m_point(xe, o, dim, v, g, sv, r):
    for i in range(dim):
        v[r + i] = xe[o + i]
        g[r + i, o + i] = 1.0
        sv[r + i] = 0.0


@kernel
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
