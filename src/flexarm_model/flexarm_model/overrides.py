"""Field overrides of a parsed model file, addressed by path (used by ``flexarm sweep``).

A path names one field of the model file's mapping (docs/model-files.md),
with dots between the levels; the lists of named entries (``elements``,
``masses``) are addressed by the entry's ``name``, other lists by an index
in brackets::

    masses.end_effector.mass            # kg
    elements.forearm.section.EIy        # N m^2 (a section value overrides the tube's)
    elements.upper_arm.damping          # s
    gravity[2]                          # m/s^2
    task.duration                       # s
    task.initial_disturbance.e2         # m

:func:`apply_overrides` returns a new mapping with the values set (the input is
not changed; YAML aliases are unshared first, so that overriding one element
never changes another that was written with ``<<: *anchor``). A path must lead
through existing entries; its last key may be new (``section.EIy`` on a beam
given by material and tube), and :func:`flexarm_model.modelfile.build` then
checks the value like any value in a file. Problems raise
:class:`~flexarm_model.errors.ModelError` with a one-line message naming the
path.
"""
import re

from .errors import ModelError

#: Lists whose entries are addressed by their ``name`` field.
NAMED_LISTS = ("elements", "masses")

_SEGMENT = re.compile(r"([^.\[\]]+)((?:\[\d+\])*)")


def parse_path(path):
    """Split ``path`` into keys (str) and list indices (int).

    >>> parse_path("gravity[2]")
    ['gravity', 2]
    >>> parse_path("elements.forearm.section.EIy")
    ['elements', 'forearm', 'section', 'EIy']
    """
    if not isinstance(path, str) or not path:
        raise ModelError(f"parameter path must be a non-empty string, got {path!r}")
    keys = []
    for part in path.split("."):
        m = _SEGMENT.fullmatch(part)
        if m is None:
            raise ModelError(f"parameter path {path!r}: malformed segment {part!r} "
                             f"(expected name or name[index], separated by dots)")
        keys.append(m.group(1))
        keys.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return keys


def unshared(data):
    """A copy of parsed YAML data in which no mapping or list is shared (aliases unfolded)."""
    if isinstance(data, dict):
        return {k: unshared(v) for k, v in data.items()}
    if isinstance(data, list):
        return [unshared(v) for v in data]
    return data


def _names(entries):
    return [e.get("name") for e in entries if isinstance(e, dict)]


def _step(node, key, path, where):
    """The child of ``node`` at ``key`` (for a walk that continues below it)."""
    if isinstance(key, int):
        if not isinstance(node, list):
            raise ModelError(f"parameter {path!r}: {where} is not a list, cannot index [{key}]")
        if key >= len(node):
            raise ModelError(f"parameter {path!r}: index [{key}] out of range, {where} has "
                             f"{len(node)} entries")
        return node[key]
    if isinstance(node, list):
        for e in node:
            if isinstance(e, dict) and e.get("name") == key:
                return e
        raise ModelError(f"parameter {path!r}: no entry named {key!r} in {where}; valid: "
                         f"{', '.join(map(str, _names(node))) or 'none'}")
    if not isinstance(node, dict):
        raise ModelError(f"parameter {path!r}: {where} is a value, not a mapping "
                         f"(no field {key!r} below it)")
    if key not in node:
        raise ModelError(f"parameter {path!r}: no field {key!r} in {where}; valid: "
                         f"{', '.join(map(str, node)) or 'none'}")
    return node[key]


def set_path(data, path, value):
    """Set the field at ``path`` of ``data`` (in place) to ``value``.

    Missing mappings on the way are made (the model builder then rejects a
    field that the format does not have); missing named entries and indices
    are errors.
    """
    keys = parse_path(path)
    node, where = data, "the model"
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        if isinstance(node, dict) and not isinstance(key, int) and (last or key not in node
                                                                      or node[key] is None):
            if last:
                node[key] = value
                return data
            if isinstance(keys[i + 1], int):
                raise ModelError(f"parameter {path!r}: no list {key!r} in {where}")
            node[key] = {}
        if last:
            if isinstance(node, list) and isinstance(key, int):
                _step(node, key, path, where)
                node[key] = value
                return data
            _step(node, key, path, where)      # a named entry or a value: cannot be replaced
            raise ModelError(f"parameter {path!r}: names an entry, not a field")
        node = _step(node, key, path, where)
        where = f"'{'.'.join(map(str, keys[:i + 1]))}'"
    return data


def apply_overrides(data, overrides, source="<model>"):
    """A copy of the parsed model ``data`` with ``overrides`` ({path: value}) applied.

    Raises
    ------
    ModelError
        A path that does not lead to a field (message names the path and the
        valid names there); the values are checked when the model is built.
    """
    if not isinstance(data, dict):
        raise ModelError(f"{source}: expected a model mapping, got {type(data).__name__}")
    out = unshared(data)
    for path, value in overrides.items():
        try:
            set_path(out, path, unshared(value))
        except ModelError as exc:
            raise ModelError(f"{source}: {exc}") from None
    return out
