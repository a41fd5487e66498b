"""Drive profiles on the compiled path: the compiled Radau and the compiled TR-BDF2 stages
evaluate the profiles inside the kernels (no Python per step) and agree with the Python
paths (scipy's Radau, the Python TR-BDF2 loop) on the same equations."""
import numpy as np
from numpy.testing import assert_allclose

from flexarm_model import Dynamics
from flexarm_model.modelfile import load_string
from flexarm_model.profiles import make_profile
from flexarm_model.simulation import simulate

ARM = """\
name: two_joint
dim: 2
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  E:  {position: [1.0, 0.0]}
  fE: {type: frame}
  f2: {type: frame}
  T:  {position: [2.0, 0.0]}
  fT: {type: frame}
elements:
  - {name: j1, type: planar_hinge, nodes: [fO, f1], deformations: {rotation: {role: input, name: a1}}}
  - {name: j2, type: planar_hinge, nodes: [fE, f2], deformations: {rotation: {role: input, name: a2}}}
  - name: l1
    type: planar_beam
    nodes: [O, f1, E, fE]
    elements: 2
    section: {EA: 1.0e6, EI: 200.0, rhoA: 2.0}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: flexible}
  - {name: l2, type: planar_beam, nodes: [E, f2, T, fT], section: {EA: 1.0e6, EI: 200.0, rhoA: 2.0},
     deformations: {bending_p: flexible, bending_q: flexible}}
masses:
  - {node: T, mass: 0.5}
outputs: {tip: T}
"""


def _dyn(mech, forces=False):
    cyc = make_profile("cycloidal", {"to": 1.2, "duration": 0.4})
    if forces:
        return Dynamics(mech, prescribed={"a1": cyc},
                        forces={"a2": make_profile("ramp", {"to": 2.0, "duration": 0.3})})
    return Dynamics(mech, prescribed={"a1": cyc,
                                      "a2": make_profile("spin_up", {"omega": 2.0, "ts": 0.3})})


def test_compiled_radau_runs_profiles_like_scipy():
    mech = load_string(ARM)
    for forces in (False, True):
        t_eval = np.linspace(0.0, 0.5, 11)
        s0 = np.zeros(2 * mech.n_q)
        dc = _dyn(mech, forces)
        assert dc.compiled_plant_ok
        # rtol 1e-8: the two differ by at most 9e-10 in q and 1.5e-8 in q_dot, each within
        # 1e-9 in q of a compiled run at rtol 1e-12 (measured); at 1e-10 scipy took 40 s
        rc = simulate(dc, 0.5, s0, rtol=1e-8, atol=1e-10, t_eval=t_eval, compiled=True)
        rp = simulate(_dyn(mech, forces), 0.5, s0, rtol=1e-8, atol=1e-10, t_eval=t_eval,
                      compiled=False)
        assert rc.stats["integrator"] == "compiled Radau" and rp.stats["integrator"] == "scipy Radau"
        assert_allclose(rc.q, rp.q, atol=2e-8)
        assert_allclose(rc.q_dot, rp.q_dot, atol=2e-6)
        # the prescribed entries are the profile
        assert_allclose(rc.q[:, 0], [dc.prescribed[0](t)[0] for t in t_eval], atol=1e-15)
        assert_allclose(rc.q_dot[:, 0], [dc.prescribed[0](t)[1] for t in t_eval], atol=1e-15)
        assert np.abs(rc.q[:, 2:]).max() > 1e-4   # the links deflect


def test_compiled_trbdf2_stages_run_profiles_like_the_python_loop():
    mech = load_string(ARM)
    for forces in (False, True):
        ys = []
        for compiled in (True, False):
            dyn = _dyn(mech, forces)
            dyn.use_compiled_stages = compiled
            assert (dyn._compiled_plant("trbdf2") is not None) == compiled
            y = np.zeros(2 * mech.n_q)
            dyn.fix_prescribed(0.0, y)
            for k in range(250):
                y = dyn.step(y, None, 2e-3, t=k * 2e-3)
            ys.append(y)
        # same steps, Newton stopped within its tolerance (atol 1e-8 + rtol 1e-6 |y|) on
        # either path: the prescribed rows differ (zero in the kernel, the profile's rates in
        # Python), so the iterations may stop one apart
        n = mech.n_q
        assert_allclose(ys[0][:n], ys[1][:n], atol=1e-8)
        assert_allclose(ys[0][n:], ys[1][n:], atol=1e-8, rtol=1e-6)
        assert np.abs(ys[0][2:mech.n_q]).max() > 1e-4
