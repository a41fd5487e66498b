"""Variants of a model and of its gains that the study and the sweeps compare.

* the rigid-link variant of a model file (every flexible deformation rigid, no damping);
* the variant with the paper's pure force sources (every ``drive_inertia`` removed);
* constant gains designed at one point of the plan (eq. 20-23 from one linearization),
  the "fixed gains" row against the gain schedule.
"""
import copy

import numpy as np

from flexarm_model.defaults import BANDWIDTH_RATIO, BETA
from flexarm_model.linear import linearize_plan
from flexarm_model.modelfile import build, parse_file
from flexarm_model.models import builtin_names, builtin_path
from flexarm_model.schedule import assign_bandwidths


class FixedGains:
    """Constant gains (Kp, Kv) for every t: the schedule interface of PDCore."""

    def __init__(self, Kp, Kv, model):
        self.Kp, self.Kv, self.model = np.asarray(Kp), np.asarray(Kv), model

    def gains(self, t):
        return self.Kp, self.Kv


def fixed_gains_at(mech, table, t=0.0, beta=BETA, bandwidth_ratio=BANDWIDTH_RATIO):
    """Eq. 20-23 gains from one linearization at time t of the plan (default: at rest at A)."""
    lm = linearize_plan(mech, table, float(t))
    omega, _, _ = assign_bandwidths(lm, bandwidth_ratio)
    M0ee = lm.M0[:mech.n_m, :mech.n_m]
    beta = np.broadcast_to(np.asarray(beta, float), (mech.n_m,))
    return FixedGains(M0ee @ np.diag(omega ** 2), 2.0 * M0ee @ np.diag(beta * omega), lm)


def model_data(model):
    """The parsed YAML mapping of a built-in model name or a model file path."""
    path = builtin_path(model) if str(model) in builtin_names() else str(model)
    return parse_file(path), path


def rigid_variant(model):
    """The model with every flexible deformation rigid (and no structural damping)."""
    data, path = model_data(model)
    return build(rigid_data(data), f"{path} (rigid variant)")


def rigid_data(data):
    """A copy of parsed model data with every flexible deformation rigid, no damping."""
    data = copy.deepcopy(data)
    data["name"] = f"{data.get('name', 'model')}_rigid"
    for el in data.get("elements") or []:
        defs = el.get("deformations") or {}
        for key, val in list(defs.items()):
            role = val.get("role") if isinstance(val, dict) else val
            if role == "flexible":
                del defs[key]
        el.pop("damping", None)
    return data


def pure_variant(model):
    """The model with every ``drive_inertia`` removed: the paper's pure force sources."""
    data, path = model_data(model)
    data = copy.deepcopy(data)
    data["name"] = f"{data.get('name', 'model')}_pure"
    for el in data.get("elements") or []:
        for val in (el.get("deformations") or {}).values():
            if isinstance(val, dict):
                val.pop("drive_inertia", None)
    return build(data, f"{path} (pure force sources)")
