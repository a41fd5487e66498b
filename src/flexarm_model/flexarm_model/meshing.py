"""Meshing of a model file's beams: ``elements: N`` on a planar or spatial beam.

A beam entry with ``elements: N`` between its end nodes P (with frame fP) and Q (with fQ)
becomes N equal beam elements on the straight line P -> Q, with generated nodes and
elements of predictable names (docs/model-files.md, Meshing), for a beam named ``arm``:

* elements ``arm.1`` ... ``arm.N`` (from P to Q), each with the entry's section, material,
  damping, orientation and deformation roles; their deformations are ``arm.k.<name>``
  (``arm.3.bending_q``), a deformation given a name ``X`` is ``X.k``;
* interior point nodes ``arm.1`` ... ``arm.(N-1)`` (node ``arm.k`` is the far end of element
  ``arm.k``) and their frame nodes ``arm.f1`` ... ``arm.f(N-1)``.

:func:`expand` rewrites the parsed mapping before the model file is built, so every
generated entry is checked like a written one. ``elements: 1`` is the entry itself.
"""
import math

from .errors import ModelError

BEAMS = ("planar_beam", "spatial_beam")


def expand(data, source):
    """The parsed model mapping with every meshed beam replaced by its elements and nodes.

    Returns ``data`` itself when nothing is meshed (or the mapping is malformed: the model
    file's own checks then report it).

    Raises
    ------
    ModelError
        ``elements`` not a positive integer, on an element that is not a beam, end nodes
        without positions, an actuator deformation on a meshed beam, a generated name that
        is already taken.
    """
    if not isinstance(data, dict):
        return data
    elements, nodes = data.get("elements"), data.get("nodes")
    if not isinstance(elements, list) or not isinstance(nodes, dict):
        return data
    if not any(isinstance(e, dict) and "elements" in e for e in elements):
        return data
    nodes = dict(nodes)
    out = []
    for i, spec in enumerate(elements):
        if not (isinstance(spec, dict) and "elements" in spec):
            out.append(spec)
            continue
        label = f"elements[{i}]"
        if isinstance(spec.get("name"), str):
            label += f" {spec['name']!r}"
        out.extend(_mesh(spec, nodes, data.get("dim"), f"{source}: {label}"))
    new = dict(data)
    new["nodes"], new["elements"] = nodes, out
    return new


def _fail(where, field, message):
    raise ModelError(f"{where}: field {field!r}: {message}")


def _mesh(spec, nodes, dim, where):
    n = spec["elements"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        _fail(where, "elements", f"expected a positive integer (the number of beam elements), "
                                 f"got {n!r}")
    etype = spec.get("type")
    if etype not in BEAMS:
        _fail(where, "elements", f"only a planar_beam or spatial_beam is meshed, got type "
                                 f"{etype!r}")
    name = spec.get("name")
    if not isinstance(name, str) or not name:
        _fail(where, "name", f"a meshed beam needs a name (its elements are NAME.1 ... "
                             f"NAME.{n}), got {name!r}")
    base = {k: v for k, v in spec.items() if k != "elements"}
    if n == 1:
        return [base]
    ends = spec.get("nodes")
    if not (isinstance(ends, list) and len(ends) == 4 and all(isinstance(e, str) for e in ends)):
        _fail(where, "nodes", f"expected a list of 4 node names (point, frame, point, frame), "
                              f"got {ends!r}")
    p0 = _position(nodes, ends[0], dim, where, "nodes[0]")
    p1 = _position(nodes, ends[2], dim, where, "nodes[2]")
    defs = spec.get("deformations") or {}
    if isinstance(defs, dict):
        for key, val in defs.items():
            role = val.get("role") if isinstance(val, dict) else val
            if role == "input":
                _fail(where, f"deformations.{key}", "expected rigid, released or flexible on a "
                                                    "meshed beam (an actuator is one element's "
                                                    "deformation), got input")
    chain = [(ends[0], ends[1])]
    for k in range(1, n):
        pt, fr = f"{name}.{k}", f"{name}.f{k}"
        for nm in (pt, fr):
            if nm in nodes:
                _fail(where, "elements", f"generated node {nm!r} is already a node of the model; "
                                         f"rename the beam or that node")
        s = k / n
        nodes[pt] = {"position": [a + s * (b - a) for a, b in zip(p0, p1)]}
        nodes[fr] = {"type": "frame"}
        chain.append((pt, fr))
    chain.append((ends[2], ends[3]))
    out = []
    for k in range(1, n + 1):
        el = dict(base)
        el["name"] = f"{name}.{k}"
        el["nodes"] = [chain[k - 1][0], chain[k - 1][1], chain[k][0], chain[k][1]]
        if isinstance(defs, dict):
            el["deformations"] = {key: _suffixed(val, k) for key, val in defs.items()}
        out.append(el)
    return out


def _suffixed(val, k):
    if isinstance(val, dict) and isinstance(val.get("name"), str):
        val = dict(val)
        val["name"] = f"{val['name']}.{k}"
    return val


def _position(nodes, name, dim, where, field):
    spec = nodes.get(name)
    pos = spec.get("position") if isinstance(spec, dict) else None
    ok = (isinstance(pos, list) and len(pos) == dim
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                  for v in pos))
    if not ok:
        _fail(where, field, f"expected a point node with a position of {dim} numbers to mesh "
                            f"from, got node {name!r}")
    return [float(v) for v in pos]
