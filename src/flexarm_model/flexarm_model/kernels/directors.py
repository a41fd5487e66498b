"""The spatial director primitive of the generated element passes: R(lam) b and its derivatives.

A unit vector b fixed in a frame node is, in Euler parameters lam, exactly quadratic:
(R(lam) b)_i = lam^T H_i lam with the constant symmetric forms H_i of
:func:`flexarm_model.rotations.direction_quadratic_forms` (stored as ``bases[k, b]``); its
gradient over lam is 2 H_i lam, its rate along a is 2 a^T H_i lam and its second rate
2 a^T H_i a. This is the compiled form of :meth:`flexarm_model.elements.Element.direction`
(spatial), the one primitive the generated passes (:mod:`.element_kernels`) call instead of
spelling the quadratic forms out: kept as loops in one small kernel, it is typed and
compiled once instead of as some hundred straight-line statements per director in every
element type.

The primitives are IR-inlined into the generated passes (``@kernel(inline=True)``): a call
per director of a few dozen flops would otherwise cost as much in its argument handling
(numba's reference counts of xe, bases and Q) as in its arithmetic.

Row r of the scratch array Q (n x 3 x 7) receives, per component i: the value (Q[r, i, 0]),
the rate and second rate along a (Q[r, i, 1], Q[r, i, 2]) and the gradient over
lam = xe[o:o+4] (Q[r, i, 3:7]).
"""
from .codes import kernel


@kernel(inline=True)
def director_values(xe, o, bases, k, b, Q, r):
    """Q[r, :, 0] = R(lam) b (values only)."""
    l0, l1, l2, l3 = xe[o], xe[o + 1], xe[o + 2], xe[o + 3]
    for i in range(3):
        Q[r, i, 0] = (bases[k, b, i, 0, 0] * l0 * l0 + bases[k, b, i, 1, 1] * l1 * l1
                      + bases[k, b, i, 2, 2] * l2 * l2 + bases[k, b, i, 3, 3] * l3 * l3
                      + 2.0 * (bases[k, b, i, 0, 1] * l0 * l1 + bases[k, b, i, 0, 2] * l0 * l2
                               + bases[k, b, i, 0, 3] * l0 * l3 + bases[k, b, i, 1, 2] * l1 * l2
                               + bases[k, b, i, 1, 3] * l1 * l3 + bases[k, b, i, 2, 3] * l2 * l3))


@kernel(inline=True)
def director_gradient(xe, o, bases, k, b, Q, r):
    """Q[r, :, 0] = R(lam) b and Q[r, :, 3:7] = its gradient 2 H lam."""
    for i in range(3):
        v = 0.0
        for j in range(4):
            hl = (bases[k, b, i, j, 0] * xe[o] + bases[k, b, i, j, 1] * xe[o + 1]
                  + bases[k, b, i, j, 2] * xe[o + 2] + bases[k, b, i, j, 3] * xe[o + 3])
            v += hl * xe[o + j]
            Q[r, i, 3 + j] = 2.0 * hl
        Q[r, i, 0] = v


@kernel(inline=True)
def director_component(xe, ad, o, bases, k, b, i):
    """Component i of R(lam) b along a = ad[o:o+4]: (value lam^T H_i lam, half rate
    a^T H_i lam, half second rate a^T H_i a, and the half gradient H_i lam as four
    floats), the one loop of :func:`director_rates` and :func:`mass_director`."""
    v = 0.0
    d = 0.0
    c = 0.0
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    h3 = 0.0
    for j in range(4):
        hl = (bases[k, b, i, j, 0] * xe[o] + bases[k, b, i, j, 1] * xe[o + 1]
              + bases[k, b, i, j, 2] * xe[o + 2] + bases[k, b, i, j, 3] * xe[o + 3])
        ha = (bases[k, b, i, j, 0] * ad[o] + bases[k, b, i, j, 1] * ad[o + 1]
              + bases[k, b, i, j, 2] * ad[o + 2] + bases[k, b, i, j, 3] * ad[o + 3])
        v += hl * xe[o + j]
        d += hl * ad[o + j]
        c += ha * ad[o + j]
        if j == 0:
            h0 = hl
        elif j == 1:
            h1 = hl
        elif j == 2:
            h2 = hl
        else:
            h3 = hl
    return v, d, c, h0, h1, h2, h3


@kernel(inline=True)
def director_rates(xe, ad, o, bases, k, b, Q, r):
    """All of row r: value, rate and second rate along a = ad[o:o+4], gradient."""
    for i in range(3):
        v, d, c, h0, h1, h2, h3 = director_component(xe, ad, o, bases, k, b, i)
        Q[r, i, 3] = 2.0 * h0
        Q[r, i, 4] = 2.0 * h1
        Q[r, i, 5] = 2.0 * h2
        Q[r, i, 6] = 2.0 * h3
        Q[r, i, 0] = v
        Q[r, i, 1] = 2.0 * d
        Q[r, i, 2] = 2.0 * c


@kernel(inline=True)
def mass_point(xe, ad, o, n, v, r, g, gr, s):
    """Mass coordinates v[r:r+n] = xe[o:o+n] (a node's position): gradient rows gr.. of g
    the unit vectors (g zeroed by the caller), second rate 0."""
    for i in range(n):
        v[r + i] = xe[o + i]
        g[gr + i, o + i] = 1.0
        s[r + i] = 0.0


@kernel(inline=True)
def mass_director(xe, ad, o, bases, k, b, scale, v, r, g, gr, s):
    """Mass coordinates v[r:r+3] = scale R(lam) b, lam = xe[o:o+4]: gradient rows gr..gr+2 of
    g in columns o..o+3 (g zeroed by the caller), second rate along ad into s[r:r+3]
    (:func:`director_component`)."""
    for i in range(3):
        val, d, c, h0, h1, h2, h3 = director_component(xe, ad, o, bases, k, b, i)
        g[gr + i, o] = 2.0 * scale * h0
        g[gr + i, o + 1] = 2.0 * scale * h1
        g[gr + i, o + 2] = 2.0 * scale * h2
        g[gr + i, o + 3] = 2.0 * scale * h3
        v[r + i] = scale * val
        s[r + i] = 2.0 * scale * c
