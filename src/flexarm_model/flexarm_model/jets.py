"""Second-order forward-mode jets for deformation functions.

A :class:`Jet` holds the value ``v`` (m,), the gradient ``g`` (m, n) and,
optionally, the Hessian ``H`` (m, n, n) of m functions of the n element
coordinates. Element deformation functions e = D(x) are written once with
these operations and give e, De and D^2 e together (docs/formulation.md),
exactly: no finite differences are involved. The operations are the few
that deformation functions need (dot products, products, quotients, square
root, atan2), so a leaf element stays as short as its formula.
"""
import numpy as np


class Jet:
    """Values with first and (optionally) second derivatives.

    Parameters
    ----------
    v : ndarray, shape (m,)
    g : ndarray, shape (m, n)
    H : ndarray, shape (m, n, n) or None
        None when only first derivatives are wanted.
    """

    __slots__ = ("v", "g", "H")

    def __init__(self, v, g, H=None):
        self.v = v
        self.g = g
        self.H = H

    # -- construction -------------------------------------------------
    @staticmethod
    def linear(v, g, second):
        """Jet of a linear map (zero Hessian)."""
        H = np.zeros((g.shape[0], g.shape[1], g.shape[1])) if second else None
        return Jet(v, g, H)

    def __getitem__(self, i):
        s = slice(i, i + 1) if isinstance(i, (int, np.integer)) else i
        return Jet(self.v[s], self.g[s], None if self.H is None else self.H[s])

    # -- algebra --------------------------------------------------------
    def __add__(self, o):
        if isinstance(o, Jet):
            return Jet(self.v + o.v, self.g + o.g,
                       None if self.H is None else self.H + o.H)
        return Jet(self.v + o, self.g, self.H)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, Jet):
            return Jet(self.v - o.v, self.g - o.g,
                       None if self.H is None else self.H - o.H)
        return Jet(self.v - o, self.g, self.H)

    def __neg__(self):
        return Jet(-self.v, -self.g, None if self.H is None else -self.H)

    def scale(self, c):
        """Multiply by a constant scalar."""
        return Jet(c * self.v, c * self.g, None if self.H is None else c * self.H)

    def __mul__(self, o):
        """Elementwise product; a scalar jet (m = 1) broadcasts."""
        if not isinstance(o, Jet):
            return self.scale(o)
        a, b = self, o
        v = a.v * b.v
        g = a.g * b.v[:, None] + b.g * a.v[:, None]
        H = None
        if a.H is not None:
            H = (a.H * b.v[:, None, None] + b.H * a.v[:, None, None]
                 + a.g[:, :, None] * b.g[:, None, :] + b.g[:, :, None] * a.g[:, None, :])
        return Jet(v, g, H)

    __rmul__ = scale

    def dot(self, o):
        """Scalar jet (m = 1) of the dot product of two vector jets."""
        a, b = self, o
        v = np.array([a.v @ b.v])
        g = (b.v @ a.g + a.v @ b.g)[None, :]
        H = None
        if a.H is not None:
            H = (np.tensordot(b.v, a.H, 1) + np.tensordot(a.v, b.H, 1)
                 + a.g.T @ b.g + b.g.T @ a.g)[None]
        return Jet(v, g, H)

    def apply(self, f0, f1, f2):
        """Compose with a scalar function given by value f0 and derivatives f1, f2."""
        g = self.g * f1[:, None]
        H = None
        if self.H is not None:
            H = self.H * f1[:, None, None] + f2[:, None, None] * self.g[:, :, None] * self.g[:, None, :]
        return Jet(f0, g, H)

    def sqrt(self):
        s = np.sqrt(self.v)
        return self.apply(s, 0.5 / s, -0.25 / (s * self.v))

    def reciprocal(self):
        r = 1.0 / self.v
        return self.apply(r, -r * r, 2 * r * r * r)

    def __truediv__(self, o):
        if isinstance(o, Jet):
            return self * o.reciprocal()
        return self.scale(1.0 / o)

    def sin(self):
        s, c = np.sin(self.v), np.cos(self.v)
        return self.apply(s, c, -s)

    def cos(self):
        s, c = np.sin(self.v), np.cos(self.v)
        return self.apply(c, -s, -c)


def concat(jets):
    """Stack jets of equal n into one jet (symbolic jets: :meth:`.SymJet.concat`)."""
    if not isinstance(jets[0], Jet):
        return jets[0].concat(jets)
    v = np.concatenate([j.v for j in jets])
    g = np.concatenate([j.g for j in jets])
    H = None if jets[0].H is None else np.concatenate([j.H for j in jets])
    return Jet(v, g, H)


def atan2(y, x):
    """Scalar jet of atan2(y, x) (m = 1 each; symbolic jets: :meth:`.SymJet.atan2`)."""
    if not isinstance(y, Jet):
        return y.atan2(x)
    r2 = x.v * x.v + y.v * y.v
    v = np.arctan2(y.v, x.v)
    # d(atan2) = (x dy - y dx) / r2
    ax, ay = -y.v / r2, x.v / r2
    g = ax[:, None] * x.g + ay[:, None] * y.g
    H = None
    if x.H is not None:
        # second derivatives of atan2 with respect to (x, y)
        r4 = r2 * r2
        hxx = 2 * x.v * y.v / r4
        hyy = -2 * x.v * y.v / r4
        hxy = (y.v * y.v - x.v * x.v) / r4
        gx, gy = x.g, y.g
        H = (ax[:, None, None] * x.H + ay[:, None, None] * y.H
             + hxx[:, None, None] * gx[:, :, None] * gx[:, None, :]
             + hyy[:, None, None] * gy[:, :, None] * gy[:, None, :]
             + hxy[:, None, None] * (gx[:, :, None] * gy[:, None, :] + gy[:, :, None] * gx[:, None, :]))
    return Jet(v, g, H)
