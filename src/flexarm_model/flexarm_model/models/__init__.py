"""Built-in models (YAML files beside this module), loadable by name.

>>> from flexarm_model.models import load_model, builtin_names
>>> mech = load_model("cantilever")        # or load_model("path/to/my_arm.yaml")
"""
import os

from ..modelfile import load_file

_HERE = os.path.dirname(os.path.abspath(__file__))


def builtin_names():
    """Names of the built-in models (sorted)."""
    return sorted(f[:-5] for f in os.listdir(_HERE) if f.endswith(".yaml"))


def builtin_path(name):
    """Path of the YAML file of built-in model ``name``."""
    if name not in builtin_names():
        raise FileNotFoundError(f"no built-in model {name!r}{_did_you_mean(name)}; built-in "
                                f"models: {', '.join(builtin_names())}")
    return os.path.join(_HERE, name + ".yaml")


def load_model(name_or_path, overrides=None):
    """Load a finalized mechanism from a built-in name or a YAML file path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A built-in name (:func:`builtin_names`) or a path to a model file.
        An existing file takes precedence over a built-in of the same name.
    overrides : dict, optional
        {path: value} fields of the model file set before it is built
        (:func:`flexarm_model.overrides.apply_overrides`), e.g.
        ``{"elements.beam.elements": 64}`` (the meshing of a beam).

    Returns
    -------
    Mechanism
        Finalized, with ``mech.task`` (dict, possibly empty) and ``mech.source``.

    Raises
    ------
    FileNotFoundError
        Neither a built-in name nor an existing file.
    ModelError
        The file is malformed or the mechanism is not well posed.
    """
    s = os.fspath(name_or_path)
    path = s if os.path.isfile(s) else (os.path.join(_HERE, s + ".yaml")
                                         if s in builtin_names() else None)
    if path is not None:
        if not overrides:
            return load_file(path)
        from ..modelfile import build, parse_file
        from ..overrides import apply_overrides
        return build(apply_overrides(parse_file(path), overrides, path), path)
    raise FileNotFoundError(f"model {s!r} is neither a built-in model nor an existing file"
                            f"{_did_you_mean(s)}; built-in models: {', '.join(builtin_names())}")


def _did_you_mean(name):
    """`` (did you mean 'x'?)`` for the closest built-in names (difflib), or ''."""
    import difflib
    base = os.path.basename(name)
    stem = base[:-5] if base.endswith((".yaml", ".yml")) and len(base) > 5 else base
    close = difflib.get_close_matches(stem, builtin_names(), n=3, cutoff=0.6)
    if not close:
        return ""
    return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"


__all__ = ["load_model", "builtin_names", "builtin_path"]
