"""Assembly of nodes and elements into a mechanism (docs/formulation.md, partition).

A :class:`Mechanism` is built once (``add_*`` then :meth:`Mechanism.finalize`)
and is never mutated by the algorithms (STYLE.md: model versus data).
It owns the global coordinate vector x, the global deformation vector e and
the global mass-coordinate vector w, and partitions

* coordinates into fixed x^o and calculated x^c;
* deformations into rigid e^o (including Euler normalizations), released
  e^c, actuator inputs e^m and flexible eps^m.

The generalized coordinates are q = (e^m, eps^m) (paper eq. 4).
"""
import numpy as np
from scipy.linalg import block_diag

from .errors import ModelError
from .elements import EulerNormalization, POINT, FRAME
from .elements.base import slot_size

RIGID, RELEASED, INPUT, FLEXIBLE = "rigid", "released", "input", "flexible"
ROLES = (RIGID, RELEASED, INPUT, FLEXIBLE)


class Node:
    """A point (position) or frame (orientation) node with its initial coordinates."""

    __slots__ = ("name", "kind", "x0", "fixed", "index")

    def __init__(self, name, kind, x0, fixed):
        self.name, self.kind, self.x0, self.fixed = name, kind, np.asarray(x0, float), bool(fixed)
        self.index = None

    def __repr__(self):
        return f"Node({self.name!r}, {self.kind}, fixed={self.fixed})"


class Mechanism:
    """Finite-element mechanism: nodes, elements, deformation roles, masses.

    Parameters
    ----------
    dim : int
        2 (planar, nodes (x, y) and phi) or 3 (spatial, nodes (x, y, z) and Euler parameters).
    gravity : array_like, shape (dim,)
        Gravitational acceleration (m/s^2), applied to every mass.
    name : str
    """

    def __init__(self, dim=3, gravity=None, name="mechanism"):
        if dim not in (2, 3):
            raise ModelError(f"dim must be 2 or 3, got {dim!r}")
        self.dim = dim
        self.name = name
        self.gravity = np.zeros(dim) if gravity is None else np.asarray(gravity, float)
        if self.gravity.shape != (dim,):
            raise ModelError(f"gravity has shape {self.gravity.shape}, expected ({dim},)")
        self.nodes = {}
        self.elements = []
        self._roles = {}      # (element name, local index) -> (role, global name)
        self._outputs = {}    # name -> point node name
        self._loads = {}      # point node name -> constant force (N)
        self._release_loads = {}  # the same for loads that act in STATIC only (released at t = 0)
        self.drives = {}      # actuator name -> profiles.Drive (model file 'drives:')
        self.output_specs = {}  # name -> outputs.Output: in frames, rotations, deflections
        self.finalized = False

    # ------------------------------------------------------------------ build
    def add_point(self, name, position, fixed=False):
        """Add a point node at ``position`` (m)."""
        pos = np.asarray(position, float)
        if pos.shape != (self.dim,):
            raise ModelError(f"node {name!r}: position has shape {pos.shape}, expected ({self.dim},)")
        return self._add_node(Node(name, POINT, pos, fixed))

    def add_frame(self, name, orientation=None, fixed=False):
        """Add a frame node.

        ``orientation``: planar angle phi (rad), or spatial Euler parameters
        (4,), default identity / 0.
        """
        if self.dim == 2:
            x0 = np.array([0.0 if orientation is None else float(orientation)])
        else:
            x0 = np.array([1.0, 0, 0, 0]) if orientation is None else np.asarray(orientation, float)
            if x0.shape != (4,):
                raise ModelError(f"node {name!r}: Euler parameters have shape {x0.shape}, expected (4,)")
            n = np.linalg.norm(x0)
            if abs(n - 1.0) > 1e-9:
                raise ModelError(f"node {name!r}: Euler parameters must have unit norm, got {n:.6g}")
        return self._add_node(Node(name, FRAME, x0, fixed))

    def _add_node(self, node):
        self._check_open()
        if node.name in self.nodes:
            raise ModelError(f"duplicate node name {node.name!r}")
        self.nodes[node.name] = node
        return node

    def add_element(self, element, roles=None):
        """Add an element; ``roles`` maps local deformation names to roles.

        Every deformation is rigid unless given a role (or its element's
        ``default_role``: flexible for a spring-damper). A role value is a
        role string or a tuple (role, global name).
        """
        self._check_open()
        if any(e.name == element.name for e in self.elements):
            raise ModelError(f"duplicate element name {element.name!r}")
        if getattr(element, "dim", self.dim) != self.dim:
            raise ModelError(f"element {element.name!r}: built for dim {element.dim}, the "
                             f"mechanism has dim {self.dim}")
        if len(set(element.nodes)) != len(element.nodes):
            raise ModelError(f"element {element.name!r}: a node appears twice in "
                             f"{list(element.nodes)}")
        for node_name, kind in zip(element.nodes, element.slots):
            node = self.nodes.get(node_name)
            if node is None:
                raise ModelError(f"element {element.name!r}: unknown node {node_name!r}")
            if node.kind != kind:
                raise ModelError(f"element {element.name!r}: node {node_name!r} is a {node.kind} "
                                 f"node, the element needs a {kind} node there")
        self.elements.append(element)
        for key, val in (roles or {}).items():
            role, gname = (val, None) if isinstance(val, str) else val
            self.set_role(element.name, key, role, gname)
        return element

    def set_role(self, element_name, deformation, role, name=None):
        """Declare a deformation (local name or index) rigid, released, input or flexible."""
        self._check_open()
        el = self.element(element_name)
        if role not in ROLES:
            raise ModelError(f"element {element_name!r}: unknown role {role!r}; valid: {', '.join(ROLES)}")
        if isinstance(deformation, str):
            if deformation not in el.def_names:
                raise ModelError(f"element {element_name!r}: no deformation {deformation!r}; "
                                 f"valid: {', '.join(el.def_names)}")
            k = el.def_names.index(deformation)
        else:
            k = int(deformation)
            if not 0 <= k < el.n_def:
                raise ModelError(f"element {element_name!r}: deformation index {k} out of range")
        self._roles[(el.name, k)] = (role, name)

    def add_load(self, point, force, release=False):
        """Constant (dead) force (N) on a point node, in world axes.

        ``release=True``: the load holds the initial configuration only. It acts in STATIC
        (:func:`flexarm_model.statics.static_equilibrium`, ``f_release``) and not in the
        equations of motion (``f_x``): a simulation that starts from the static equilibrium
        is the structure released from that load at t = 0.
        """
        self._check_open()
        if point not in self.nodes or self.nodes[point].kind != POINT:
            raise ModelError(f"load: {point!r} is not a point node")
        f = np.asarray(force, float)
        if f.shape != (self.dim,):
            raise ModelError(f"load on {point!r}: force has shape {f.shape}, expected ({self.dim},)")
        loads = self._release_loads if release else self._loads
        loads[point] = loads.get(point, 0.0) + f

    def add_output(self, name, point):
        """Declare a monitored point (e.g. the tip) by node name."""
        if point not in self.nodes or self.nodes[point].kind != POINT:
            raise ModelError(f"output {name!r}: {point!r} is not a point node")
        self._outputs[name] = point

    def element(self, name):
        for e in self.elements:
            if e.name == name:
                return e
        raise ModelError(f"unknown element {name!r}")

    def _check_open(self):
        if self.finalized:
            raise ModelError("mechanism is finalized; build a new one to change it")

    # ------------------------------------------------------------------ finalize
    def finalize(self, check=True):
        """Number coordinates and deformations, assemble constant matrices, check well-posedness."""
        self._check_open()
        if not self.elements:
            raise ModelError("mechanism has no elements")
        # Euler normalization for every free spatial frame node
        if self.dim == 3:
            for node in list(self.nodes.values()):
                if node.kind == FRAME and not node.fixed:
                    self.elements.append(EulerNormalization(f"{node.name}.norm", (node.name,), 3))
        # coordinates
        i = 0
        for node in self.nodes.values():
            node.index = np.arange(i, i + slot_size(node.kind, self.dim))
            i += len(node.index)
        self.n_x = i
        self.x0 = np.concatenate([n.x0 for n in self.nodes.values()])
        fixed = np.concatenate([np.full(len(n.index), n.fixed) for n in self.nodes.values()])
        self.idx_fixed = np.flatnonzero(fixed)
        self.idx_c = np.flatnonzero(~fixed)
        # elements: coordinate maps, reference geometry
        self.def_slices, self.el_coords = [], []
        self.def_role, self.def_name = [], []
        j = 0
        for el in self.elements:
            cols = np.concatenate([self.nodes[n].index for n in el.nodes])
            self.el_coords.append(cols)
            try:
                el.initialize(self.x0[cols])
            except ValueError as exc:
                raise ModelError(str(exc)) from None
            self.def_slices.append(slice(j, j + el.n_def))
            for k, dn in enumerate(el.def_names):
                role, gname = self._roles.get((el.name, k), (el.default_role, None))
                self.def_role.append(role)
                self.def_name.append(gname or f"{el.name}.{dn}")
            j += el.n_def
        self.n_e = j
        self.def_role = np.array(self.def_role)
        roles = self.def_role
        self.idx_o = np.flatnonzero(roles == RIGID)
        self.idx_released = np.flatnonzero(roles == RELEASED)
        self.idx_m = np.flatnonzero(roles == INPUT)
        self.idx_eps = np.flatnonzero(roles == FLEXIBLE)
        # rows of the kinematic constraint system D^(o,m,eps)(x) = (0, q)
        self.idx_sel = np.concatenate((self.idx_o, self.idx_m, self.idx_eps))
        self.n_o = len(self.idx_o)
        self.n_m, self.n_eps = len(self.idx_m), len(self.idx_eps)
        self.n_q = self.n_m + self.n_eps
        self.input_names = [self.def_name[k] for k in self.idx_m]
        self.flexible_names = [self.def_name[k] for k in self.idx_eps]
        self.released_names = [self.def_name[k] for k in self.idx_released]
        self.q_names = self.input_names + self.flexible_names
        # q at the nodes' positions x0: zero, but for an element whose deformations are not
        # zero there (a spring-damper off its free length, ``reference_deformations``)
        e_x0 = np.zeros(self.n_e)
        for el, sl in zip(self.elements, self.def_slices):
            if el.reference_deformations is not None:
                e_x0[sl] = el.reference_deformations
        self.q_x0 = e_x0[np.concatenate((self.idx_m, self.idx_eps))]
        if len(set(self.q_names + self.released_names)) != len(self.q_names) + len(self.released_names):
            raise ModelError("input, flexible and released deformation names must be unique")
        # angular deformations to unwrap (global indices)
        ang = [self.def_slices[n].start + k for n, el in enumerate(self.elements) for k in el.angular]
        self.idx_angular = np.array(sorted(ang), dtype=int)
        self._assemble_constants()
        self.f_x = np.zeros(self.n_x)
        for point, f in self._loads.items():
            self.f_x[self.nodes[point].index] += f
        #: nodal forces of the released loads (N): in STATIC only, not in eq. 13
        self.f_release = np.zeros(self.n_x)
        for point, f in self._release_loads.items():
            self.f_release[self.nodes[point].index] += f
        self.outputs = dict(self._outputs)
        self.finalized = True
        if check:
            from .wellposed import check_well_posed
            check_well_posed(self)
        return self

    def _assemble_constants(self):
        # mass coordinates
        self.mass_elements = [n for n, el in enumerate(self.elements) if el.mass_matrix is not None]
        blocks, grav, self.mass_slices = [], [], {}
        k = 0
        for n in self.mass_elements:
            el = self.elements[n]
            m = el.mass_matrix.shape[0]
            self.mass_slices[n] = slice(k, k + m)
            blocks.append(el.mass_matrix)
            grav.append(el.gravity_pattern(self.gravity))
            k += m
        self.n_w = k
        self.M_w = block_diag(*blocks) if blocks else np.zeros((0, 0))
        self.f_w = self.M_w @ np.concatenate(grav) if blocks else np.zeros(0)
        # stiffness and damping of the flexible deformations: sigma_eps = K eps + C eps_dot
        pos = -np.ones(self.n_e, dtype=int)
        pos[self.idx_eps] = np.arange(self.n_eps)
        self.K_eps = np.zeros((self.n_eps, self.n_eps))
        self.C_eps = np.zeros((self.n_eps, self.n_eps))
        for n, el in enumerate(self.elements):
            sl = self.def_slices[n]
            rows = pos[sl]
            loc = np.flatnonzero(rows >= 0)
            if len(loc) == 0:
                continue
            g = rows[loc]
            if el.stiffness is None:
                raise ModelError(f"element {el.name!r}: deformation "
                                 f"{el.def_names[loc[0]]!r} is flexible but the element has no stiffness")
            S = el.stiffness[np.ix_(loc, loc)]
            if np.any(np.diag(S) <= 0):
                bad = el.def_names[loc[int(np.argmin(np.diag(S)))]]
                raise ModelError(f"element {el.name!r}: flexible deformation {bad!r} has "
                                 f"non-positive stiffness")
            self.K_eps[np.ix_(g, g)] += S
            if el.damping is not None:
                self.C_eps[np.ix_(g, g)] += el.damping[np.ix_(loc, loc)]

    # ------------------------------------------------------------------ evaluate
    def deformations(self, x, second=False):
        """Global e = D(x), De (n_e, n_x) and, if asked, the element Hessian jets.

        Returns
        -------
        e : ndarray (n_e,)
        De : ndarray (n_e, n_x)
        jets : list of element jets (with Hessians when ``second``)
        """
        e = np.empty(self.n_e)
        De = np.zeros((self.n_e, self.n_x))
        jets = []
        for el, sl, cols in zip(self.elements, self.def_slices, self.el_coords):
            if el.n_def == 0:
                jets.append(None)
                continue
            jet = el.deformations(x[cols], second)
            e[sl] = jet.v
            De[sl, cols] = jet.g
            jets.append(jet)
        return e, De, jets

    def deformation_curvature(self, jets, a, b=None):
        """((D^2 D) a) b for global coordinate vectors a, b (b defaults to a)."""
        b = a if b is None else b
        out = np.zeros(self.n_e)
        for jet, sl, cols in zip(jets, self.def_slices, self.el_coords):
            if jet is None:
                continue
            out[sl] = np.einsum("ijk,j,k->i", jet.H, a[cols], b[cols])
        return out

    def mass_coordinates(self, x, second=False):
        """Global w = W(x), its Jacobian (n_w, n_x) and the element jets."""
        w = np.empty(self.n_w)
        Dw = np.zeros((self.n_w, self.n_x))
        jets = {}
        for n in self.mass_elements:
            el, cols, sl = self.elements[n], self.el_coords[n], self.mass_slices[n]
            jet = el.mass_coordinates(x[cols], second)
            w[sl] = jet.v
            Dw[sl, cols] = jet.g
            jets[n] = jet
        return w, Dw, jets

    def mass_curvature(self, jets, a):
        """((D^2 W) a) a for a global coordinate vector a."""
        out = np.zeros(self.n_w)
        for n, jet in jets.items():
            ac = a[self.el_coords[n]]
            out[self.mass_slices[n]] = np.einsum("ijk,j,k->i", jet.H, ac, ac)
        return out

    def compiled(self, mass=False):
        """Compiled element tables (cached): see :class:`flexarm_model.compiled.CompiledElements`."""
        key = "_compiled_mass" if mass else "_compiled_def"
        ce = self.__dict__.get(key)
        if ce is None:
            from .compiled import CompiledElements
            ce = CompiledElements(self, mass=mass)
            self.__dict__[key] = ce
        return ce

    # ------------------------------------------------------------------ info
    def q0(self):
        """Generalized coordinates of the reference configuration (all zero)."""
        return np.zeros(self.n_q)

    def node_coordinates(self, x, node):
        """Slice of ``x`` belonging to ``node`` (name)."""
        return x[self.nodes[node].index]

    def output_position(self, x, name):
        """Position (m) of a declared output point."""
        return x[self.nodes[self.outputs[name]].index]

    def summary(self):
        """Counts and names (the ``flexarm info`` payload)."""
        return {
            "name": self.name,
            "dim": self.dim,
            "n_nodes": len(self.nodes),
            "n_elements": len([e for e in self.elements if not isinstance(e, EulerNormalization)]),
            "n_x": self.n_x,
            "n_x_fixed": len(self.idx_fixed),
            "n_x_calculated": len(self.idx_c),
            "n_e": self.n_e,
            "n_rigid": self.n_o,
            "n_released": len(self.idx_released),
            "n_q": self.n_q,
            "actuators": list(self.input_names),
            "flexible": list(self.flexible_names),
            "released": list(self.released_names),
            "outputs": dict(self.outputs),
            "total_mass_kg": self.total_mass(),
        }

    def total_mass(self):
        """Total translational mass (kg): the mass that gravity acts on."""
        g = np.zeros(self.dim)
        g[0] = 1.0
        m = 0.0
        for n in self.mass_elements:
            el = self.elements[n]
            p = el.gravity_pattern(g)
            m += float(p @ el.mass_matrix @ p)
        return m
