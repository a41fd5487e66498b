"""In-place directional second-order jets on rows of one scratch array (no allocation).

A jet row ``S[r]`` of length 3 + n holds a scalar's value v (``S[r, 0]``), its first and
second derivatives along one direction a (``S[r, 1]``, ``S[r, 2]``) and its gradient over
the n element coordinates (``S[r, 3:]``); a vector jet is a block of rows. The readable
statement of the same algebra, with full Hessians, is :mod:`flexarm_model.jets`.
"""
import numpy as np

from .codes import kernel


# ---------------------------------------------------------------- in-place jets
# The hot path works on rows of one scratch array S (rows x (3 + n)), so an
# element evaluation allocates nothing. The readable statement of the same
# algebra is flexarm_model.jets (full Hessians); test_compiled_backend checks
# that both agree for every element type.
W = 17  # 3 + the largest element coordinate count (spatial beam: 14)


@kernel
def _r_point(S, r, xe, ad, o, dim, m):
    for i in range(dim):
        for j in range(m):
            S[r + i, j] = 0.0
        S[r + i, 0] = xe[o + i]
        S[r + i, 1] = ad[o + i]
        S[r + i, 3 + o + i] = 1.0


@kernel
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


@kernel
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


@kernel
def _r_sub(S, r, a, b, k, m):
    for i in range(k):
        for j in range(m):
            S[r + i, j] = S[a + i, j] - S[b + i, j]


@kernel
def _r_mul(S, r, a, b, m):
    a0, b0, a1, b1 = S[a, 0], S[b, 0], S[a, 1], S[b, 1]
    s2 = S[a, 2] * b0 + a0 * S[b, 2] + 2.0 * a1 * b1
    for j in range(3, m):
        S[r, j] = S[a, j] * b0 + a0 * S[b, j]
    S[r, 0] = a0 * b0
    S[r, 1] = a1 * b0 + a0 * b1
    S[r, 2] = s2


@kernel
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


@kernel
def _r_lin(S, r, ca, a, cb, b, m):
    for j in range(m):
        S[r, j] = ca * S[a, j] + cb * S[b, j]


@kernel
def _r_apply(S, r, a, f0, f1, f2, m):
    d = S[a, 1]
    S[r, 2] = f1 * S[a, 2] + f2 * d * d
    S[r, 1] = f1 * d
    for j in range(3, m):
        S[r, j] = f1 * S[a, j]
    S[r, 0] = f0


@kernel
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


@kernel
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
