"""Element base class and the primitive jets elements are built from.

An element knows only its own nodal coordinates ``xe`` (its slots, in
order) and maps them to

* deformation parameters ``e = D(xe)`` (n_def of them, invariant under rigid
  motion, zero in the reference configuration), and/or
* mass coordinates ``w = W(xe)`` with a constant mass matrix ``M_w`` and a
  constant gravity load pattern, so that the element's virtual power of
  inertia and gravity is ``<M_w (g_w - w_dd), delta w_dot>``.

Assembly (:mod:`flexarm_model.mechanism`) owns the global coordinate map.
"""
import numpy as np

from ..jets import Jet
from ..rotations import direction_quadratic_forms, rotation_matrix

# node kinds: 'point' (2 or 3 coordinates) and 'frame' (1 angle or 4 Euler parameters)
POINT, FRAME = "point", "frame"


def slot_size(kind, dim):
    """Number of coordinates of a node of ``kind`` in a ``dim``-D mechanism."""
    if kind == POINT:
        return dim
    return 1 if dim == 2 else 4


class Element:
    """Base class of all elements.

    Attributes
    ----------
    name : str
    nodes : tuple of str
        Node names, one per slot.
    slots : tuple of str
        Node kind of each slot (``'point'`` or ``'frame'``).
    def_names : tuple of str
        Local names of the deformation parameters (length n_def).
    """

    slots = ()
    def_names = ()
    angular = ()  # indices of deformations that are angles kept continuous over turns
    default_role = "rigid"  # role of a deformation not given one (mechanism.ROLES)
    #: e = D(x0) at the nodes' positions when not zero (a spring-damper off its free length)
    reference_deformations = None

    def __init__(self, name, nodes, dim):
        if len(nodes) != len(self.slots):
            raise ValueError(f"element {name!r}: expected {len(self.slots)} nodes "
                             f"({', '.join(self.slots)}), got {len(nodes)}")
        self.name = name
        self.nodes = tuple(nodes)
        self.dim = dim
        sizes = [slot_size(k, dim) for k in self.slots]
        self.offsets = np.concatenate(([0], np.cumsum(sizes))).astype(int)
        self.n_x = int(self.offsets[-1])
        self.stiffness = None  # (n_def, n_def) matrix S, sigma = S e
        self.damping = None    # (n_def, n_def) matrix, sigma_d = S_d e_dot
        self.section = {}
        self.damping_ratio_k = 0.0

    section_keys = ()

    def set_section(self, **props):
        """Store section properties (SI: EA N, EI N m^2, GJ N m^2, kGA N, rhoA kg/m).

        Stiffness and mass are built from them when the mechanism is finalized.
        """
        for k, v in props.items():
            if k not in self.section_keys:
                raise ValueError(f"element {self.name!r}: unknown section property {k!r}; "
                                 f"valid: {', '.join(self.section_keys) or 'none'}")
            if v is None:
                continue
            v = float(v)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"element {self.name!r}: section property {k} must be "
                                 f"positive and finite, got {v}")
            self.section[k] = v

    def set_damping(self, alpha):
        """Stiffness-proportional damping sigma_d = alpha S e_dot (alpha in s)."""
        if not alpha >= 0:
            raise ValueError(f"element {self.name!r}: damping coefficient must be >= 0, got {alpha}")
        self.damping_ratio_k = float(alpha)

    def _set_stiffness(self, S):
        self.stiffness = S
        self.damping = self.damping_ratio_k * S if self.damping_ratio_k else None

    def _build_stiffness(self):
        pass

    def _build_mass(self):
        pass

    @property
    def n_def(self):
        return len(self.def_names)

    # -- hooks ----------------------------------------------------------
    def initialize(self, xe0):
        """Take reference geometry (lengths, frames) from initial coordinates."""

    def deformations(self, xe, second):
        """Jet of e = D(xe); ``second`` asks for the Hessian too."""
        raise NotImplementedError

    # mass: None means the element carries no mass
    mass_matrix = None   # (n_w, n_w) constant
    gravity_pattern = None  # callable(g) -> (n_w,) coordinates of uniform translation g

    def mass_coordinates(self, xe, second):
        """Jet of the mass coordinates w = W(xe)."""
        raise NotImplementedError

    # -- the compiled tables ---------------------------------------------
    def kernel_layout(self):
        """``(code, par, bases)`` of the deformations in the compiled tables: the name of the
        element type code (:mod:`flexarm_model.kernels.codes`) and the attributes stored in
        ``par[k, :]`` and ``bases[k, :]`` (``'_b[0]'``: an item of a list attribute). The
        kernel generator (:mod:`flexarm_model.codegen`) reads the same layout, so the
        compiled passes index the parameters exactly where :meth:`kernel_data` puts them."""
        raise NotImplementedError

    def mass_kernel_layout(self):
        """As :meth:`kernel_layout`, for the mass coordinates."""
        raise NotImplementedError

    def kernel_data(self):
        """``(type code, par, bases)`` of this element's deformations (the compiled tables)."""
        return _data(self, self.kernel_layout())

    def mass_kernel_data(self):
        """``(type code, par, bases)`` of this element's mass coordinates."""
        return _data(self, self.mass_kernel_layout())

    # -- primitives for subclasses -------------------------------------
    # The deformation and mass functions are written only with these and the jet algebra
    # (flexarm_model.jets): called with elements.symbolic.SymbolicCoordinates they give the
    # symbolic functions the compiled passes are generated from.
    def _slot(self, i):
        return slice(self.offsets[i], self.offsets[i + 1])

    def coordinates(self, xe, i, second):
        """Jet of the coordinates of slot ``i`` (a position, an angle or Euler parameters)."""
        s = self._slot(i)
        if getattr(xe, "symbolic", False):
            return xe.coordinates(s.start, s.stop - s.start)
        g = np.zeros((s.stop - s.start, self.n_x))
        g[:, s] = np.eye(s.stop - s.start)
        return Jet.linear(xe[s].copy(), g, second)

    def point(self, xe, i, second):
        """Jet of the position vector in slot ``i``."""
        return self.coordinates(xe, i, second)

    def direction(self, xe, i, basis, second):
        """Jet of a unit vector fixed in the frame node of slot ``i``.

        Spatial: ``R(lam) a`` for a body vector a, given by ``basis`` =
        :func:`body_vector_forms` (a) of shape (3, 4, 4); exactly quadratic in lam.
        Planar: ``(cos(phi + a), sin(phi + a))`` with ``basis`` = a, an angle offset.
        """
        s = self._slot(i)
        if getattr(xe, "symbolic", False):
            return xe.direction3(s.start, basis) if self.dim == 3 else xe.direction2(s.start, basis)
        if self.dim == 3:
            Hq = basis
            lam = xe[s]
            Hl = Hq @ lam
            v = Hl @ lam
            g = np.zeros((3, self.n_x))
            g[:, s] = 2 * Hl
            H = None
            if second:
                H = np.zeros((3, self.n_x, self.n_x))
                H[:, s, s] = 2 * Hq
            return Jet(v, g, H)
        phi = xe[s][0] + basis
        c, sn = np.cos(phi), np.sin(phi)
        v = np.array([c, sn])
        g = np.zeros((2, self.n_x))
        g[:, s.start] = (-sn, c)
        H = None
        if second:
            H = np.zeros((2, self.n_x, self.n_x))
            H[:, s.start, s.start] = (-c, -sn)
        return Jet(v, g, H)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, nodes={self.nodes})"


def _resolve(name):
    """``'_b[2]'`` -> ('_b', 2); ``'l0'`` -> ('l0', None)."""
    if name.endswith("]"):
        base, idx = name[:-1].split("[")
        return base, int(idx)
    return name, None


def get_parameter(obj, name):
    """The value an element stores under a kernel-layout name (``'l0'``, ``'_b[0]'``)."""
    base, idx = _resolve(name)
    v = getattr(obj, base)
    return v if idx is None else v[idx]


def set_parameter(obj, name, value):
    """Store ``value`` under a kernel-layout name (a list attribute grows as needed)."""
    base, idx = _resolve(name)
    if idx is None:
        setattr(obj, base, value)
        return
    seq = list(getattr(obj, base, None) or [])
    seq.extend([None] * (idx + 1 - len(seq)))
    seq[idx] = value
    setattr(obj, base, seq)


def _data(el, layout):
    from .. import kernels
    code, par, bases = layout
    return (getattr(kernels, code), [get_parameter(el, n) for n in par],
            [get_parameter(el, n) for n in bases])


def body_basis(dim, node_x0, world):
    """Basis for :meth:`Element.direction` of a world vector/angle fixed in a node.

    Parameters
    ----------
    dim : int
        2 or 3.
    node_x0 : ndarray
        The frame node's initial coordinates (phi, or Euler parameters).
    world : ndarray or float
        Spatial: the vector in world axes at the reference configuration.
        Planar: its angle (rad) in the plane.
    """
    if dim == 3:
        a = rotation_matrix(node_x0).T @ np.asarray(world, float)
        return direction_quadratic_forms(a)
    return float(world) - float(node_x0[0])
