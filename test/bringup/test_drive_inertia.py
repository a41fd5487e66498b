"""Drive inertia (elements.DriveInertia, model-file ``drive_inertia``) against closed forms.

A drive of inertia m_d on an actuator coordinate e adds the kinetic energy
m_d e_dot^2 / 2 and nothing else (no weight), so eq. 10 gains exactly m_d on
the diagonal of Mbar, and the pendulum's Lagrange equation becomes
(m L^2 + J_d) theta_dd = -m g L cos(theta) + u.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model import Dynamics, ModelError, static_equilibrium
from pathlib import Path

from flexarm_model.models import builtin_path, load_model


def model_path(name):
    return Path(builtin_path(name))

J_D = 0.7  # kg m^2


def _variant(tmp_path, name, old, new):
    src = model_path(name).read_text()
    assert old in src
    p = tmp_path / f"{name}_variant.yaml"
    p.write_text(src.replace(old, new))
    return p


@pytest.fixture(scope="module")
def pendulum_drive(tmp_path_factory):
    p = _variant(tmp_path_factory.mktemp("m"), "pendulum",
                 "rotation: {role: input, name: theta}",
                 f"rotation: {{role: input, name: theta, drive_inertia: {J_D}}}")
    return load_model(p)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_pendulum_with_drive_inertia_matches_lagrange(pendulum_drive, backend):
    """(m L^2 + J_d) theta_dd = -m g L cos(theta) + u with m = 1 kg, L = 1 m (pendulum.yaml);
    kinetic energy (m L^2 + J_d) theta_dot^2 / 2; potential m g L sin(theta) (no drive weight)."""
    dyn = Dynamics(pendulum_drive, backend=backend)
    m, L, g = 1.0, 1.0, 9.81
    for th, thd, u in ((0.3, 1.2, 0.5), (-1.1, -0.4, 2.0), (2.5, 3.0, -1.0)):
        qdd = dyn.accelerations(0.0, np.array([th]), np.array([thd]), np.array([u]))
        assert_allclose(qdd, [(-m * g * L * np.cos(th) + u) / (m * L ** 2 + J_D)], rtol=1e-10)
        T, V = dyn.energy(np.array([th]), np.array([thd]))
        assert_allclose(T, 0.5 * (m * L ** 2 + J_D) * thd ** 2, rtol=1e-12)
        assert_allclose(V, m * g * L * np.sin(th), rtol=1e-9, atol=1e-12)


def test_paper_manipulator_drive_inertia_adds_exactly_to_mbar(tmp_path):
    """Mbar with the drives minus Mbar without = diag(m_d) on the actuator block, zero
    elsewhere; the holding forces (statics) do not change, the drives carry no weight."""
    with_d = load_model("paper_manipulator")
    src = model_path("paper_manipulator").read_text()
    p = tmp_path / "nodrive.yaml"
    p.write_text(src.replace(", drive_inertia: 600.0", "").replace(", drive_inertia: 60.0", ""))
    without = load_model(p)
    assert len(with_d.elements) == len(without.elements) + 3
    st = static_equilibrium(without, e_m=np.array([0.05, -0.02, 0.3]))
    q, qd = st.q, np.linspace(-0.3, 0.4, with_d.n_q)
    for backend in ("compiled", "python"):
        Ma = Dynamics(with_d, backend=backend).terms(q, qd)
        Mb = Dynamics(without, backend=backend).terms(q, qd)
        diff = Ma.Mbar - Mb.Mbar
        expect = np.zeros_like(diff)
        expect[:3, :3] = np.diag([600.0, 600.0, 60.0])
        assert_allclose(diff, expect, atol=1e-8 * np.abs(Mb.Mbar).max())
        assert_allclose(Ma.h, Mb.h, rtol=1e-9, atol=1e-9 * np.abs(Mb.h).max())
    st2 = static_equilibrium(with_d, e_m=np.array([0.05, -0.02, 0.3]))
    assert_allclose(st2.u, st.u, rtol=1e-9, atol=1e-9 * np.abs(st.u).max())


@pytest.mark.parametrize("spec, match", [
    ("rotation: {role: released, name: theta, drive_inertia: 1.0}", "belongs to an actuator"),
    ("rotation: {role: input, name: theta, drive_inertia: -1.0}", "must not be negative"),
    ("rotation: {role: input, name: theta, drive_inertia: heavy}", "expected a number"),
])
def test_drive_inertia_bad_input(tmp_path, spec, match):
    p = _variant(tmp_path, "pendulum", "rotation: {role: input, name: theta}", spec)
    with pytest.raises(ModelError, match=match):
        load_model(p)
