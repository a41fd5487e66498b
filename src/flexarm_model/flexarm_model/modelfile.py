"""Model files: a YAML description of a mechanism (docs/model-files.md).

:func:`load_file` reads a file, :func:`load_string` a YAML text and
:func:`build` an already parsed mapping; each returns a finalized
:class:`~flexarm_model.mechanism.Mechanism` (well-posedness checked) with the
file's free-form ``task:`` mapping on ``mech.task`` and the source on
``mech.source``.

Every problem raises :class:`~flexarm_model.errors.ModelError` whose message
names the file, the entry and the field, e.g.::

    arm.yaml: elements[3] 'upper_arm': field 'section.EA': must be positive, got -1.0

All quantities are SI (m, kg, s, N, rad, Pa). Every number is checked against a
validated range (:data:`RANGES`, docs/model-files.md "Validated ranges and limits"):
finite, with a magnitude a manipulator can have, so that no product of them
overflows or loses all precision; an element shorter than
:data:`MIN_RELATIVE_LENGTH` times the model's size is degenerate; a file larger
than :data:`MAX_FILE_BYTES` is refused before it is parsed.
"""
import math
import os
import re

import numpy as np
import yaml

from .errors import ModelError
from .mechanism import Mechanism, ROLES
from .elements import (Truss, SliderTruss, PlanarBeam, SpatialBeam, PlanarHinge, SpatialHinge,
                       PointMass, NodeInertia, DriveInertia, FlexiblePlanarHinge,
                       FlexibleSpatialHinge, SpringDamper)
from .rotations import axis_angle
from .limits import MAX_LINEARIZATIONS
from . import sections

#: Element types of the file format -> (class, dims allowed, kind).
ELEMENT_TYPES = {
    "truss": (Truss, (2, 3), "truss"),
    "slider_truss": (SliderTruss, (2, 3), "truss"),
    "planar_beam": (PlanarBeam, (2,), "beam"),
    "spatial_beam": (SpatialBeam, (3,), "beam"),
    "planar_hinge": (PlanarHinge, (2,), "hinge"),
    "spatial_hinge": (SpatialHinge, (3,), "hinge"),
    "spring_damper": (SpringDamper, (2, 3), "spring"),
}
#: A hinge with a ``spring`` (a flexible rotation) is built as its flexible class.
FLEXIBLE_HINGES = {PlanarHinge: FlexiblePlanarHinge, SpatialHinge: FlexibleSpatialHinge}

TOP_KEYS = ("name", "description", "dim", "units", "gravity", "nodes", "elements", "masses",
            "loads", "outputs", "task", "drives")
NODE_KEYS = ("type", "position", "orientation", "fixed", "description")
ELEMENT_KEYS = ("name", "type", "nodes", "orientation", "axis", "section", "material", "tube",
                "rectangle", "shear_coefficient", "rotary_inertia", "damping", "spring",
                "deformations", "description")
#: ``spring:`` of a flexible hinge (stiffness, damping) or of a spring_damper (and free_length).
SPRING_KEYS = ("stiffness", "damping", "free_length")
MASS_KEYS = ("name", "node", "mass", "inertia", "description")
LOAD_KEYS = ("node", "force", "release", "description")
ROLE_KEYS = ("role", "name", "drive_inertia")
MATERIAL_KEYS = ("E", "G", "nu", "rho", "name")

#: Largest model file (bytes) the loader parses; a larger one is refused unread.
MAX_FILE_BYTES = 1_000_000
#: Most nodes and most elements of a model (the well-posedness SVD is dense, O(n^3)).
MAX_NODES = 2000
MAX_ELEMENTS = 2000
#: Shortest truss or beam, relative to the model's size (the diagonal of the bounding
#: box of its point nodes): bending stiffness grows as 1/l^3, so a shorter element makes
#: the equations stiffer than 1e9 : 1 against the rest of the model, beyond what the
#: tolerances of KIN (1e-11 m), of the rank test (1e-9) and of the integrators resolve.
MIN_RELATIVE_LENGTH = 1e-3
#: Shortest truss or beam in any model (m), whatever its size.
MIN_LENGTH = 1e-6
#: Task keys the loader checks (other task keys are kept as free-form data).
TASK_KEYS = ("tip", "A", "B", "duration", "t_acc", "n_linearizations", "initial_disturbance",
             "e_guess")

#: Validated ranges (SI): kind -> (low, high, unit). For signed kinds the bound is on the
#: magnitude; ``low`` None means zero is allowed (nonnegative) or sign is free (signed).
RANGES = {
    "coordinate": (None, 1e4, "m"),            # node positions, task A, B
    "gravity": (None, 1e3, "m/s^2"),
    "force": (None, 1e9, "N"),
    "angle": (None, 1e3, "rad"),
    "direction": (None, 1e6, ""),             # axis and orientation vectors (any scale)
    "modulus": (1e3, 1e13, "Pa"),             # E, G
    "density": (1e-2, 1e5, "kg/m^3"),
    "dimension": (1e-6, 1e2, "m"),             # tube and rectangle sizes
    "shear_coefficient": (1e-3, 10.0, ""),
    "section": (1e-12, 1e15, "SI"),            # EA, EI, GJ, kGA (N, N m^2), rhoA, rhoI
    "damping": (0.0, 10.0, "s"),
    "stiffness": (1e-9, 1e13, "N/m or N m/rad"),         # spring: k of a spring or joint
    "damping_coefficient": (0.0, 1e12, "N s/m or N m s/rad"),  # spring: c
    "length": (1e-6, 1e4, "m"),                           # spring: free length
    "mass": (1e-9, 1e9, "kg"),
    "inertia": (0.0, 1e9, "kg m^2"),
    "drive_inertia": (0.0, 1e9, "kg or kg m^2"),
    "duration": (1e-3, 1e6, "s"),
    "actuator": (None, 1e3, "m or rad"),       # initial disturbance, e_guess
}


# ---------------------------------------------------------------------- public API
def load_file(path):
    """Load a model file and return the finalized mechanism.

    Parameters
    ----------
    path : str or os.PathLike
        YAML file.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ModelError
        The file is malformed or describes an ill-posed mechanism (message names
        the file, the entry and the field).
    """
    path = os.fspath(path)
    return load_string(_read_text(path, "model file"), source=path)


def load_string(text, source="<string>"):
    """Parse YAML ``text`` (named ``source`` in messages) and build the mechanism."""
    if not isinstance(text, str):
        raise ModelError(f"{source}: expected the YAML text as a string, got {_tname(text)}")
    if len(text) > MAX_FILE_BYTES:
        raise ModelError(f"{source}: text of {len(text)} characters is larger than the limit "
                         f"of {MAX_FILE_BYTES} for a model file")
    return build(_parse_yaml(text, source), source)


def build(data, source="<model>"):
    """Build and finalize a mechanism from a parsed model mapping (meshed beams expanded)."""
    from .meshing import expand
    return _Builder(expand(data, source), source).build()


# ---------------------------------------------------------------------- YAML loader
class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe loader that rejects duplicate mapping keys (PyYAML silently keeps the last)."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:   # explicit keys only: '<<' merges may be overridden
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found duplicate key {key!r} (first at line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 (PyYAML) reads 210e9 or 2.1e11 as strings; accept them as floats like YAML 1.2.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


# ---------------------------------------------------------------------- context
class _Entry:
    """Where we are in the file, for messages: 'file: entry: field ...'."""

    def __init__(self, source, entry):
        self.source, self.entry = source, entry

    def fail(self, field, message):
        f = f"field {field!r}: " if field else ""
        e = f"{self.entry}: " if self.entry else ""
        raise ModelError(f"{self.source}: {e}{f}{message}")

    # -- typed getters -------------------------------------------------
    def mapping(self, value, field, keys=None):
        if not isinstance(value, dict):
            self.fail(field, f"expected a mapping, got {_tname(value)}")
        if keys is not None:
            for k in value:
                if k not in keys:
                    name = f"{field}.{k}" if field else str(k)
                    self.fail(name, f"unknown field; valid: {', '.join(keys)}")
        return value

    def require(self, spec, key, prefix=""):
        if key not in spec or spec[key] is None:
            self.fail(prefix + key, "missing required field")
        return spec[key]

    def number(self, value, field, positive=False, nonnegative=False, kind=None):
        """A finite number; ``kind`` (a key of :data:`RANGES`) bounds it."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f"expected a number, got {_tname(value)} {_short(value)}")
        try:
            v = float(value)
        except OverflowError:
            v = math.inf if value > 0 else -math.inf
        if not math.isfinite(v):
            self.fail(field, f"must be finite, got {v}")
        if positive and not v > 0:
            self.fail(field, f"must be positive, got {v}")
        if nonnegative and v < 0:
            self.fail(field, f"must not be negative, got {v}")
        if kind is not None:
            low, high, unit = RANGES[kind]
            u = f" {unit}" if unit else ""
            if positive or nonnegative:
                lo = 0.0 if low is None else low
                if not lo <= v <= high:
                    self.fail(field, f"expected a value in [{lo:g}, {high:g}]{u}, got {v:g}")
            elif abs(v) > high:
                self.fail(field, f"expected a value in [{-high:g}, {high:g}]{u}, got {v:g}")
        return v

    def vector(self, value, field, n, kind=None):
        if not isinstance(value, (list, tuple)):
            self.fail(field, f"expected a list of {n} numbers, got {_tname(value)} "
                             f"{_short(value)}")
        if len(value) != n:
            self.fail(field, f"expected {n} numbers, got {len(value)}")
        return np.array([self.number(v, f"{field}[{i}]", kind=kind)
                         for i, v in enumerate(value)])

    def matrix(self, value, field, n, kind=None):
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(field, f"expected {n} rows of {n} numbers, got {_tname(value)} "
                             f"{_short(value)}")
        return np.array([self.vector(r, f"{field}[{i}]", n, kind=kind)
                         for i, r in enumerate(value)])

    def boolean(self, value, field):
        if not isinstance(value, bool):
            self.fail(field, f"expected true or false, got {_tname(value)} {_short(value)}")
        return value

    def string(self, value, field):
        if not isinstance(value, str) or not value:
            self.fail(field, f"expected a non-empty string, got {_tname(value)} "
                             f"{_short(value)}")
        return value

    def name(self, value, field, what):
        """A hashable name (a non-empty string): node, element, output names."""
        if not isinstance(value, str) or not value:
            self.fail(field, f"{what} names must be non-empty strings, got {_tname(value)} "
                             f"{_short(value)}")
        return value

    def integer(self, value, field, low, high):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(field, f"expected an integer in [{low}, {high}], got {_tname(value)} "
                             f"{_short(value)}")
        if not low <= value <= high:
            self.fail(field, f"expected an integer in [{low}, {high}], got {_short(value)}")
        return value


def _tname(v):
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean",
            type(None): "nothing", int: "an integer", float: "a number"}.get(
                type(v), type(v).__name__)


def _short(v, limit=60):
    """repr of a value for a one-line message, cut to ``limit`` characters."""
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


# ---------------------------------------------------------------------- builder
class _Builder:
    def __init__(self, data, source):
        self.data, self.source = data, source
        self.top = _Entry(source, "")

    def build(self):
        top = self.top
        if self.data is None:
            top.fail(None, "empty model file")
        d = top.mapping(self.data, None, TOP_KEYS)
        units = d.get("units", "SI")
        if units != "SI":
            top.fail("units", f"only SI units are supported (m, kg, s, N, rad), got "
                              f"{_short(units)}")
        dim = d.get("dim")
        if dim is None:
            top.fail("dim", "missing required field (2 for planar, 3 for spatial)")
        if isinstance(dim, bool) or not isinstance(dim, int) or dim not in (2, 3):
            top.fail("dim", f"expected the integer 2 (planar) or 3 (spatial), got "
                            f"{_tname(dim)} {_short(dim)}")
        self.dim = dim
        name = top.string(d.get("name", os.path.splitext(os.path.basename(self.source))[0]),
                          "name")
        gravity = None
        if d.get("gravity") is not None:
            gravity = top.vector(d["gravity"], "gravity", dim, kind="gravity")
        mech = Mechanism(dim=dim, gravity=gravity, name=name)
        self.mech = mech
        self._nodes(top.require(d, "nodes"))
        self._elements(top.require(d, "elements"))
        self._masses(d.get("masses") or [])
        self._loads(d.get("loads") or [])
        self._outputs(d.get("outputs") or {})
        task = d.get("task") or {}
        task = top.mapping(task, "task")
        try:
            mech.finalize()
        except ModelError as exc:
            raise ModelError(f"{self.source}: {exc}") from None
        self._check_flexible_mass()
        self._task(task)
        if "description" in d and d["description"] is not None:
            if not isinstance(d["description"], str):
                top.fail("description", f"expected text, got {_tname(d['description'])}")
        mech.task = dict(task)
        mech.source = self.source
        mech.description = d.get("description") or ""
        self._drives(d.get("drives"))
        return mech

    def _drives(self, spec):
        """``drives:`` actuator -> profile (flexarm_model.profiles), after finalize."""
        if spec is None:
            return
        from .profiles import parse_drives
        from .invdyn import plan_task
        base = os.path.dirname(os.path.abspath(self.source)) if os.path.isfile(self.source) else None
        self.mech.drives = parse_drives(self.mech, spec, self.source, base_dir=base,
                                        plan_task=plan_task)

    # -- whole-model checks -----------------------------------------------
    def _model_size(self):
        """Diagonal of the bounding box of the point nodes (m): the model's size."""
        pts = [n.x0 for n in self.mech.nodes.values() if n.kind == "point"]
        if len(pts) < 2:
            return 0.0
        pts = np.array(pts)
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))

    def _check_flexible_mass(self):
        """Every flexible deformation must carry mass (docs/model-files.md, roles)."""
        from .wellposed import massless_flexible
        bad = massless_flexible(self.mech)
        if bad:
            self.top.fail(None, f"flexible deformation(s) {', '.join(bad)} carry no mass "
                                f"(expected a positive definite flexible block of Mbar at the "
                                f"reference configuration, got a singular one): give the "
                                f"element 'rhoA' (or a material with 'rho'), "
                                f"'rotary_inertia', or a mass or inertia at its nodes")

    def _task(self, task):
        """Check the task keys that planners read (others stay free-form)."""
        ent = _Entry(self.source, "task")
        mech = self.mech
        if "tip" in task:
            tip = task["tip"]
            if not isinstance(tip, str) or tip not in mech.outputs:
                known = ", ".join(mech.outputs) or "none declared"
                ent.fail("tip", f"expected the name of an output ({known}), "
                                f"got {_tname(tip)} {_short(tip)}")
        for k in ("A", "B"):
            if k in task:
                ent.vector(task[k], k, self.dim, kind="coordinate")
        duration = None
        if "duration" in task:
            duration = ent.number(task["duration"], "duration", positive=True, kind="duration")
        if "t_acc" in task:
            t_acc = ent.number(task["t_acc"], "t_acc", positive=True, kind="duration")
            if duration is not None and t_acc > duration / 2 * (1 + 1e-12):
                ent.fail("t_acc", f"expected at most half the duration ({duration:g} s / 2 = "
                                  f"{duration / 2:g} s), got {t_acc:g} s")
        if "n_linearizations" in task:
            ent.integer(task["n_linearizations"], "n_linearizations", 1, MAX_LINEARIZATIONS)
        if task.get("initial_disturbance") is not None:
            d = task["initial_disturbance"]
            if isinstance(d, dict):
                for name, v in d.items():
                    field = f"initial_disturbance.{name if isinstance(name, str) else _short(name, 30)}"
                    if not isinstance(name, str) or name not in mech.input_names:
                        ent.fail(field, f"expected an actuator name "
                                        f"({', '.join(mech.input_names) or 'none'})")
                    ent.number(v, field, kind="actuator")
            else:
                ent.vector(d, "initial_disturbance", mech.n_m, kind="actuator")
        if task.get("e_guess") is not None:
            ent.vector(task["e_guess"], "e_guess", mech.n_m, kind="actuator")

    # -- nodes -----------------------------------------------------------
    def _nodes(self, nodes):
        top = self.top
        top.mapping(nodes, "nodes")
        if not nodes:
            top.fail("nodes", "no nodes")
        if len(nodes) > MAX_NODES:
            top.fail("nodes", f"expected at most {MAX_NODES} nodes, got {len(nodes)}")
        for name, spec in nodes.items():
            ent = _Entry(self.source, f"nodes {_short(name)}")
            ent.name(name, None, "node")
            spec = ent.mapping(spec if spec is not None else {}, None, NODE_KEYS)
            kind = spec.get("type")
            if kind is None:
                if "position" in spec:
                    kind = "point"
                elif "orientation" in spec:
                    kind = "frame"
                else:
                    ent.fail("type", "missing: give 'position' for a point node, or "
                                     "'type: frame' (optionally 'orientation') for a frame node")
            if kind not in ("point", "frame"):
                ent.fail("type", f"unknown node type {kind!r}; valid: point, frame")
            fixed = ent.boolean(spec.get("fixed", False), "fixed")
            if kind == "point":
                if "orientation" in spec:
                    ent.fail("orientation", "a point node has no orientation (use a frame node)")
                pos = ent.vector(ent.require(spec, "position"), "position", self.dim,
                                 kind="coordinate")
                self.mech.add_point(name, pos, fixed=fixed)
            else:
                if "position" in spec:
                    ent.fail("position", "a frame node has no position (use a point node)")
                ori = self._orientation(ent, spec.get("orientation"))
                self.mech.add_frame(name, ori, fixed=fixed)

    def _orientation(self, ent, ori):
        if ori is None:
            return None
        if self.dim == 2:
            if isinstance(ori, dict):
                ent.mapping(ori, "orientation", ("angle",))
                return ent.number(ent.require(ori, "angle", "orientation."), "orientation.angle",
                                  kind="angle")
            return ent.number(ori, "orientation", kind="angle")
        if isinstance(ori, dict):
            ent.mapping(ori, "orientation", ("axis", "angle", "euler"))
            if "euler" in ori:
                if len(ori) > 1:
                    ent.fail("orientation", "give either 'euler' or 'axis' and 'angle'")
                return self._euler(ent, ori["euler"], "orientation.euler")
            axis = ent.vector(ent.require(ori, "axis", "orientation."), "orientation.axis", 3,
                              kind="direction")
            if np.linalg.norm(axis) < 1e-12:
                ent.fail("orientation.axis", "axis is zero")
            angle = ent.number(ent.require(ori, "angle", "orientation."), "orientation.angle",
                               kind="angle")
            return axis_angle(axis, angle)
        return self._euler(ent, ori, "orientation")

    def _euler(self, ent, value, field):
        lam = ent.vector(value, field, 4, kind="direction")
        n = np.linalg.norm(lam)
        if abs(n - 1.0) > 1e-6:
            ent.fail(field, f"Euler parameters must have unit norm, got norm {n:.6g}")
        return lam / n

    # -- elements --------------------------------------------------------
    def _elements(self, elements):
        top = self.top
        if not isinstance(elements, list):
            top.fail("elements", f"expected a list of elements, got {_tname(elements)}")
        if not elements:
            top.fail("elements", "no elements")
        if len(elements) > MAX_ELEMENTS:
            top.fail("elements", f"expected at most {MAX_ELEMENTS} elements, got {len(elements)}")
        self.size = self._model_size()
        for i, spec in enumerate(elements):
            label = f"elements[{i}]"
            if isinstance(spec, dict) and isinstance(spec.get("name"), str):
                label += f" {spec['name']!r}"
            ent = _Entry(self.source, label)
            spec = ent.mapping(spec, None, ELEMENT_KEYS)
            self._element(ent, spec)

    def _element(self, ent, spec):
        dim = self.dim
        name = ent.string(ent.require(spec, "name"), "name")
        if any(e.name == name for e in self.mech.elements):
            ent.fail("name", f"duplicate element name {name!r}")
        etype = ent.require(spec, "type")
        if not isinstance(etype, str) or etype not in ELEMENT_TYPES:
            ent.fail("type", f"unknown element type {_short(etype)}; valid: "
                             f"{', '.join(ELEMENT_TYPES)}")
        cls, dims, kind = ELEMENT_TYPES[etype]
        if dim not in dims:
            ent.fail("type", f"element type {etype!r} needs dim {' or '.join(map(str, dims))}, "
                             f"the model has dim {dim}")
        nodes = ent.require(spec, "nodes")
        slots = cls.slots
        if not isinstance(nodes, list) or len(nodes) != len(slots):
            ent.fail("nodes", f"expected a list of {len(slots)} node names ({', '.join(slots)}), "
                              f"got {_tname(nodes)} {_short(nodes)}")
        for k, (n, kind_k) in enumerate(zip(nodes, slots)):
            node = self.mech.nodes.get(n) if isinstance(n, str) else None
            if node is None:
                ent.fail(f"nodes[{k}]", f"unknown node {_short(n)}")
            if node.kind != kind_k:
                ent.fail(f"nodes[{k}]", f"node {n!r} is a {node.kind} node, slot {k} of a "
                                        f"{etype} needs a {kind_k} node")
        for k, n in enumerate(nodes):
            if nodes.index(n) != k:
                ent.fail(f"nodes[{k}]", f"node {n!r} appears twice; an element connects "
                                        f"distinct nodes")
        if kind in ("truss", "beam", "spring"):
            p, q = self.mech.nodes[nodes[0]], self.mech.nodes[nodes[2 if kind == "beam" else 1]]
            length = float(np.linalg.norm(q.x0 - p.x0))
            if length <= 1e-12:
                ent.fail("nodes", f"zero-length element: nodes {p.name!r} and {q.name!r} "
                                  f"are at the same position {p.x0.tolist()}")
            rel = MIN_RELATIVE_LENGTH * self.size
            if length < max(MIN_LENGTH, rel):
                why = (f"{MIN_RELATIVE_LENGTH:g} x the model's size {self.size:.6g} m"
                       if rel > MIN_LENGTH else "the shortest element allowed")
                ent.fail("nodes", f"degenerate element: expected a length of at least "
                                  f"{max(MIN_LENGTH, rel):.3g} m ({why}), got {length:.3g} m "
                                  f"between nodes {p.name!r} and {q.name!r}")
        # geometry options
        kwargs = {}
        if "orientation" in spec:
            if etype != "spatial_beam":
                ent.fail("orientation", "only spatial_beam takes an orientation vector")
            o = ent.vector(spec["orientation"], "orientation", 3, kind="direction")
            d = self.mech.nodes[nodes[2]].x0 - self.mech.nodes[nodes[0]].x0
            if np.linalg.norm(np.cross(o, d)) <= 1e-9 * np.linalg.norm(o) * np.linalg.norm(d):
                ent.fail("orientation", "orientation vector is zero or parallel to the element axis")
            kwargs["orientation"] = o
        if "axis" in spec:
            if etype != "spatial_hinge":
                ent.fail("axis", "only spatial_hinge takes an axis (a planar hinge turns about z)")
            a = ent.vector(spec["axis"], "axis", 3, kind="direction")
            if np.linalg.norm(a) < 1e-12:
                ent.fail("axis", "hinge axis is zero")
            kwargs["axis"] = a
        elif etype == "spatial_hinge":
            ent.fail("axis", "missing required field (hinge axis, world vector)")
        spring = self._spring(ent, spec, kind)
        if spring is not None:
            kwargs.update(spring)
            cls = FLEXIBLE_HINGES.get(cls, cls)
        try:
            el = cls(name, tuple(nodes), dim, **kwargs)
        except ValueError as exc:
            ent.fail(None, str(exc))
        # section
        sec = self._section(ent, spec, etype, kind, el)
        if sec:
            try:
                el.set_section(**sec)
            except ValueError as exc:
                ent.fail("section", str(exc))
        if "damping" in spec and kind in ("hinge", "spring"):
            ent.fail("damping", f"expected the damping coefficient in 'spring.damping' "
                                f"({'N m s/rad' if kind == 'hinge' else 'N s/m'}), got it as "
                                f"the element's stiffness-proportional 'damping' (s)")
        if "damping" in spec:
            alpha = ent.number(spec["damping"], "damping", nonnegative=True, kind="damping")
            el.set_damping(alpha)
        # roles
        roles = self._roles(ent, spec.get("deformations") or {}, el)
        if kind in ("hinge", "spring"):
            roles = self._spring_roles(ent, roles, kind, spring is not None)
        for key, (role, gname) in roles.items():
            if role != "flexible" or kind in ("hinge", "spring"):
                continue
            if not sec:
                ent.fail(f"deformations.{key}", "flexible deformation needs a section "
                                                "('section', or 'material' with 'tube' or "
                                                "'rectangle')")
        if kind not in ("hinge", "spring"):
            self._check_flexible_stiffness(ent, el, roles, sec)
        if "damping" in spec and not any(r == "flexible" for r, _ in roles.values()):
            ent.fail("damping", "damping acts on flexible deformations; this element has none")
        self.mech.add_element(el, roles={k: (r, g) for k, (r, g) in roles.items()})
        self._drive_inertias(ent, spec.get("deformations") or {}, roles, el)

    def _section(self, ent, spec, etype, kind, el):
        valid = el.section_keys
        sec = {}
        has_mat = "material" in spec
        shapes = [s for s in ("tube", "rectangle") if s in spec]
        if len(shapes) > 1:
            ent.fail("rectangle", "give either 'tube' or 'rectangle', not both")
        if (has_mat or shapes or "shear_coefficient" in spec) and kind in ("hinge", "spring"):
            f = "material" if has_mat else (shapes[0] if shapes else "shear_coefficient")
            ent.fail(f, "hinges take no section" if kind == "hinge" else
                     "a spring_damper takes no section; give 'spring' (stiffness, damping)")
        if has_mat != bool(shapes):
            ent.fail("material" if not has_mat else shapes[0] if shapes else "tube",
                     "a section from a material needs both 'material' and 'tube' or 'rectangle'")
        if has_mat:
            m = ent.mapping(spec["material"], "material", MATERIAL_KEYS)
            kinds = {"E": "modulus", "G": "modulus", "rho": "density", "nu": None}
            vals = {k: ent.number(m[k], f"material.{k}", positive=(k != "nu"), kind=kinds[k])
                    for k in ("E", "G", "nu", "rho") if m.get(k) is not None}
            if m.get("name") is not None:
                ent.string(m["name"], "material.name")
            if "E" not in vals:
                ent.fail("material.E", "missing required field (Young's modulus, Pa)")
            try:
                mat = sections.Material.from_values(**vals)
            except ValueError as exc:
                ent.fail("material", str(exc))
            shape_name = shapes[0]
            keys = ("outer_diameter", "wall") if shape_name == "tube" else ("width", "height")
            shp = ent.mapping(spec[shape_name], shape_name, keys)
            args = {k: ent.number(ent.require(shp, k, f"{shape_name}."), f"{shape_name}.{k}",
                                  positive=True, kind="dimension") for k in keys}
            try:
                shape = getattr(sections, shape_name)(**args)
            except ValueError as exc:
                ent.fail(shape_name, str(exc))
            k = None
            if "shear_coefficient" in spec:
                if kind != "beam":
                    ent.fail("shear_coefficient", "only beams have a shear stiffness")
                k = ent.number(spec["shear_coefficient"], "shear_coefficient", positive=True,
                               kind="shear_coefficient")
            rot = False
            if "rotary_inertia" in spec:
                if kind != "beam":
                    ent.fail("rotary_inertia", "only beams have a rotary inertia")
                rot = ent.boolean(spec["rotary_inertia"], "rotary_inertia")
                if rot and mat.rho is None:
                    ent.fail("rotary_inertia", "needs the density 'material.rho'")
            if kind == "truss":
                sec.update(sections.truss_section(mat, shape))
            else:
                sec.update(sections.beam_section(mat, shape, self.dim, k, rot))
        else:
            for f, direct in (("shear_coefficient", "kGA"), ("rotary_inertia", "rhoI")):
                if f in spec:
                    ent.fail(f, f"needs 'material' and 'tube' or 'rectangle'; give {direct}... "
                                f"directly in 'section' otherwise")
        if "section" in spec:
            if kind == "hinge":
                ent.fail("section", "hinges take no section")
            if kind == "spring":
                ent.fail("section", "a spring_damper takes no section; give 'spring' "
                                    "(stiffness, damping)")
            s = ent.mapping(spec["section"], "section", valid)
            for k, v in s.items():
                sec[k] = ent.number(v, f"section.{k}", positive=True, kind="section")
        return sec

    def _spring(self, ent, spec, kind):
        """The ``spring:`` mapping as keyword arguments of the element class, or None."""
        if "spring" not in spec:
            if kind == "spring":
                ent.fail("spring", "missing required field (stiffness N/m, damping N s/m, "
                                   "optionally free_length m)")
            return None
        if kind not in ("hinge", "spring"):
            ent.fail("spring", "only hinges and spring_damper elements take a spring; a truss "
                               "or beam is flexible through 'section' (and 'damping', s)")
        s = ent.mapping(spec["spring"], "spring",
                        SPRING_KEYS if kind == "spring" else SPRING_KEYS[:2])
        rot = kind == "hinge"
        out = {"stiffness": self._spring_value(ent, ent.require(s, "stiffness", "spring."),
                                               "stiffness", "N m/rad" if rot else "N/m", True)}
        out["damping"] = (0.0 if s.get("damping") is None else self._spring_value(
            ent, s["damping"], "damping", "N m s/rad" if rot else "N s/m", False))
        if s.get("free_length") is not None:
            out["free_length"] = self._spring_value(ent, s["free_length"], "free_length", "m",
                                                    True)
        return out

    @staticmethod
    def _spring_value(ent, raw, key, unit, positive):
        """A spring's stiffness, damping or free length: sign, then range (RANGES)."""
        field = f"spring.{key}"
        v = ent.number(raw, field)
        if (positive and not v > 0) or v < 0:
            ent.fail(field, f"expected a {'positive' if positive else 'nonnegative'} "
                            f"{key.replace('_', ' ')} ({unit}), got {v:g}")
        kind = {"stiffness": "stiffness", "damping": "damping_coefficient",
                "free_length": "length"}[key]
        return ent.number(v, field, positive=positive, nonnegative=not positive, kind=kind)

    def _spring_roles(self, ent, roles, kind, has_spring):
        """Roles of a hinge or spring_damper: only a hinge's rotation may be flexible, and only
        with a spring; a spring_damper's elongation is flexible (its default)."""
        if kind == "spring":
            role, gname = roles.get("elongation", ("flexible", None))
            if role != "flexible":
                ent.fail("deformations.elongation", f"expected flexible (a spring_damper is "
                                                    f"passive), got {role}")
            return {"elongation": ("flexible", gname)}
        for key, (role, _) in roles.items():
            if role == "flexible" and key != "rotation":
                ent.fail(f"deformations.{key}", "expected rigid, released or input, got flexible "
                                                "(only a hinge's rotation can be flexible)")
        rot = roles.get("rotation", ("rigid", None))[0]
        if rot == "flexible" and not has_spring:
            ent.fail("spring", "missing required field: a flexible rotation needs its "
                               "torsional stiffness (spring: {stiffness: N m/rad, damping: "
                               "N m s/rad})")
        if has_spring and rot != "flexible":
            ent.fail("spring", f"a spring acts on a flexible rotation; expected "
                               f"'deformations.rotation: flexible', got {rot}")
        return roles

    def _check_flexible_stiffness(self, ent, el, roles, sec):
        need = {
            "elongation": ("EA",), "torsion": ("GJ",),
            "bending_p": ("EI",), "bending_q": ("EI",),
            "bending_xz_p": ("EIy",), "bending_xz_q": ("EIy",),
            "bending_xy_p": ("EIz",), "bending_xy_q": ("EIz",),
        }
        for key, (role, _) in roles.items():
            if role != "flexible":
                continue
            for s in need.get(key, ()):
                if s not in sec:
                    ent.fail(f"section.{s}", f"missing: deformation {key!r} is flexible")

    def _roles(self, ent, defs, el):
        ent.mapping(defs, "deformations")
        out = {}
        for key, val in defs.items():
            field = f"deformations.{key}"
            if not isinstance(key, str) or key not in el.def_names:
                ent.fail(field, f"unknown deformation {_short(key)} of a {type(el).__name__}; "
                                f"valid: {', '.join(el.def_names)}")
            gname = None
            if isinstance(val, dict):
                ent.mapping(val, field, ROLE_KEYS)
                role = ent.require(val, "role", field + ".")
                if val.get("name") is not None:
                    gname = ent.string(val["name"], field + ".name")
            else:
                role = val
            if not isinstance(role, str) or role not in ROLES:
                ent.fail(field, f"unknown role {_short(role)}; valid: {', '.join(ROLES)}")
            out[key] = (role, gname)
        return out

    def _drive_inertias(self, ent, defs, roles, el):
        """``drive_inertia`` of an input deformation: a DriveInertia element '<element>.drive'."""
        for key, val in defs.items():
            if not isinstance(val, dict) or val.get("drive_inertia") is None:
                continue
            field = f"deformations.{key}.drive_inertia"
            if roles[key][0] != "input":
                ent.fail(field, "a drive inertia belongs to an actuator (role input)")
            m_d = ent.number(val["drive_inertia"], field, nonnegative=True, kind="drive_inertia")
            if m_d > 0:
                self.mech.add_element(DriveInertia(f"{el.name}.drive", el, key, m_d))

    # -- masses, loads, outputs -------------------------------------------
    def _masses(self, masses):
        if not isinstance(masses, list):
            self.top.fail("masses", f"expected a list, got {_tname(masses)}")
        for i, spec in enumerate(masses):
            label = f"masses[{i}]"
            if isinstance(spec, dict) and isinstance(spec.get("name"), str):
                label += f" {spec['name']!r}"
            ent = _Entry(self.source, label)
            spec = ent.mapping(spec, None, MASS_KEYS)
            node = ent.require(spec, "node")
            n = self.mech.nodes.get(node) if isinstance(node, str) else None
            if n is None:
                ent.fail("node", f"unknown node {_short(node)}")
            has_m, has_j = "mass" in spec, "inertia" in spec
            if has_m == has_j:
                ent.fail("mass", "give either 'mass' (kg, on a point node) or 'inertia' "
                                 "(kg m^2, on a frame node)")
            if has_m:
                if n.kind != "point":
                    ent.fail("node", f"node {node!r} is a frame node; a point mass needs a point node")
                m = ent.number(spec["mass"], "mass", positive=True, kind="mass")
                name = spec.get("name") or f"mass_{node}"
                self._check_name(ent, name)
                self.mech.add_element(PointMass(name, (node,), self.dim, m))
            else:
                if n.kind != "frame":
                    ent.fail("node", f"node {node!r} is a point node; an inertia needs a frame node")
                J = self._inertia(ent, spec["inertia"])
                name = spec.get("name") or f"inertia_{node}"
                self._check_name(ent, name)
                try:
                    self.mech.add_element(NodeInertia(name, (node,), self.dim, J))
                except ValueError as exc:
                    ent.fail("inertia", str(exc))

    def _inertia(self, ent, J):
        if self.dim == 2:
            return ent.number(J, "inertia", positive=True, kind="inertia")
        if isinstance(J, (int, float)) and not isinstance(J, bool):
            return ent.number(J, "inertia", positive=True, kind="inertia") * np.eye(3)
        if isinstance(J, list) and len(J) == 3 and not any(isinstance(r, list) for r in J):
            d = ent.vector(J, "inertia", 3, kind="inertia")
            if np.any(d < 0) or not np.any(d > 0):
                ent.fail("inertia", f"principal moments must be >= 0 and not all zero, got {d.tolist()}")
            return np.diag(d)
        M = ent.matrix(J, "inertia", 3, kind="inertia")
        if not np.allclose(M, M.T):
            ent.fail("inertia", "inertia tensor must be symmetric")
        return M

    def _check_name(self, ent, name):
        ent.string(name, "name")
        if any(e.name == name for e in self.mech.elements):
            ent.fail("name", f"duplicate element name {name!r}")

    def _loads(self, loads):
        if not isinstance(loads, list):
            self.top.fail("loads", f"expected a list, got {_tname(loads)}")
        for i, spec in enumerate(loads):
            ent = _Entry(self.source, f"loads[{i}]")
            spec = ent.mapping(spec, None, LOAD_KEYS)
            node = ent.require(spec, "node")
            n = self.mech.nodes.get(node) if isinstance(node, str) else None
            if n is None:
                ent.fail("node", f"unknown node {_short(node)}")
            if n.kind != "point":
                ent.fail("node", f"node {node!r} is a frame node; loads act on point nodes")
            f = ent.vector(ent.require(spec, "force"), "force", self.dim, kind="force")
            release = ent.boolean(spec.get("release", False), "release")
            self.mech.add_load(node, f, release=release)

    def _outputs(self, outputs):
        self.top.mapping(outputs, "outputs")
        for name, node in outputs.items():
            ent = _Entry(self.source, f"outputs {_short(name)}")
            ent.name(name, None, "output")
            if isinstance(node, dict):
                self._output_spec(name, node, ent)
                continue
            n = self.mech.nodes.get(node) if isinstance(node, str) else None
            if n is None:
                ent.fail(None, f"unknown node {_short(node)}")
            if n.kind != "point":
                ent.fail(None, f"node {node!r} is a frame node; an output must be a point node "
                               f"(a frame's rotation: {{rotation: {node}}})")
            self.mech.add_output(name, node)

    def _output_spec(self, name, spec, ent):
        """A mapping output (flexarm_model.outputs): position in a frame, rotation, deflection."""
        from .outputs import parse_output
        if name in self.mech.output_specs:
            ent.fail(None, f"duplicate output name {name!r}")
        self.mech.output_specs[name] = parse_output(self.mech, name, spec,
                                                    f"{self.source}: {ent.entry}")


# ---------------------------------------------------------------------- parsing only
def parse_file(path, kind="model file"):
    """The parsed YAML mapping of a file, read as :func:`load_file` reads a model file.

    With the model files' loader (duplicate keys refused, ``2.1e11`` a float as in YAML
    1.2), UTF-8 and the size limit ``MAX_FILE_BYTES``; nothing is built. Used for the
    model variants and the sweep specs, which edit the mapping before building.

    Parameters
    ----------
    path : str or os.PathLike
        YAML file.
    kind : str
        What the file is, in messages (``model file``, ``sweep spec``).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ModelError
        Too large, not UTF-8 or malformed YAML: one line naming the file (and the line
        and column).
    """
    path = os.fspath(path)
    return _parse_yaml(_read_text(path, kind), path)


def parse_value(text, source):
    """One value written in YAML (``64``, ``2.1e11``, ``[0.0, -1.0]``), read with the model
    files' loader; a one-line ModelError naming ``source`` when it is malformed."""
    return _parse_yaml(text, source)


def _read_text(path, kind):
    """The UTF-8 text of a file of at most ``MAX_FILE_BYTES``; one-line ModelError else."""
    size = os.path.getsize(path)
    if size > MAX_FILE_BYTES:
        raise ModelError(f"{path}: file of {size} bytes is larger than the limit of "
                         f"{MAX_FILE_BYTES} bytes for a {kind}")
    with open(path, "rb") as fh:
        raw = fh.read(MAX_FILE_BYTES + 1)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: not a UTF-8 text file (byte {exc.start}: "
                         f"{exc.reason})") from None


def _parse_yaml(text, source):
    """The mapping of YAML ``text`` with the model files' loader; one-line ModelError naming
    ``source`` (and the line and column) when it is malformed."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (safe loader subclass)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = " ".join(p for p in (exc.context, exc.problem) if p)
        raise ModelError(f"{source}: {where}malformed YAML: {what}") from None
    except yaml.YAMLError as exc:
        raise ModelError(f"{source}: malformed YAML: {exc}") from None
    except RecursionError:
        raise ModelError(f"{source}: malformed YAML: nested too deeply") from None
