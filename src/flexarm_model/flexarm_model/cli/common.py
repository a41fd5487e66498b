"""Helpers shared by the subcommands: model loading, arguments, output."""
import argparse
import json
import math

import numpy as np

from ..errors import require_finite  # noqa: F401 (the commands' import point)


def add_model_argument(parser):
    """The positional MODEL argument (a built-in name or a YAML path) and ``--set``."""
    from ..models import builtin_names
    parser.add_argument("model", metavar="MODEL",
                        help="built-in model name (" + ", ".join(builtin_names())
                             + ") or path to a YAML model file")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="override one field of the model file before it is built, "
                             "e.g. elements.beam.elements=64 (the number of meshed "
                             "elements) or masses.payload.mass=2.0; PATH as in "
                             "docs/model-files.md (Overrides), VALUE in YAML; repeatable")


def add_json_argument(parser):
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")


def load(args):
    """Load and finalize the mechanism named by ``args.model``, with the ``--set`` overrides."""
    from ..models import load_model
    items = getattr(args, "set", None) or []
    if not items:
        return load_model(args.model)
    return load_model(args.model, overrides=parse_set(items))


def parse_set(items):
    """{path: value} from ``PATH=VALUE`` strings (VALUE read as YAML, as in a model file)."""
    from . import CommandError
    from ..modelfile import parse_value
    out = {}
    for item in items:
        path, sep, text = item.partition("=")
        if not sep or not path.strip() or not text.strip():
            raise CommandError(f"--set expects PATH=VALUE (e.g. elements.beam.elements=64), "
                               f"got {item!r}")
        out[path.strip()] = parse_value(text, f"--set {path.strip()}")
    return out


def to_jsonable(obj):
    """Convert numpy scalars/arrays (and non-finite floats) for ``json.dumps``."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(payload):
    print(json.dumps(to_jsonable(payload), indent=2))


def fmt_vec(v, unit="m", prec=6):
    return "(" + ", ".join(f"{float(c):.{prec}g}" for c in v) + f") {unit}"


def named(names, values):
    """{name: float} in order."""
    return {n: float(v) for n, v in zip(names, values)}


def positive(text):
    """argparse type: a finite number > 0."""
    v = number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return v


def nonnegative(text):
    """argparse type: a finite number >= 0."""
    v = number(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text}")
    return v


def number(text):
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not np.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return v


