"""TR-BDF2 on the banded Newton matrix (``kernels.banded_trbdf2``): on a large model of the
banded path the fixed-step integrator's iteration matrix is the banded LU of the plant's,
never a dense 2 n_q x 2 n_q matrix, and its steps are those of the dense path.
"""
import numpy as np

from flexarm_model import Dynamics, static_equilibrium
from flexarm_model.models import load_model
from flexarm_model.sparse import BandedCompiledPlant

N = 24          # n_q = 72: the banded path by the automatic choice
H = 1e-3
STEPS = 200


def run(mech, structure):
    dyn = Dynamics(mech, structure=structure)
    stepper = dyn._stepper("trbdf2")
    # tight Newton tolerances: both runs solve the same stage equations to far below the
    # differences the two right-hand sides make, so what is left is their round-off
    stepper.rtol, stepper.atol = 1e-12, 1e-14
    y = np.concatenate((static_equilibrium(mech).q, np.zeros(mech.n_q)))
    for k in range(STEPS):
        y = dyn.step(y, None, H, t=k * H)
    return dyn, stepper, y


def test_banded_trbdf2_equals_dense_on_the_released_cantilever():
    mech = load_model("cantilever_release", overrides={"elements.beam.elements": N})
    dyn_b, st_b, y_b = run(mech, "auto")
    dyn_d, st_d, y_d = run(mech, "dense")
    n = mech.n_q
    # the banded plant ran, and its iteration matrix was never dense
    assert dyn_b.banded is not None and isinstance(dyn_b._plant, BandedCompiledPlant)
    assert st_b.newton_structure == "banded" and st_b.J is None and st_b._Minv is None
    assert dyn_b._plant.n_factor >= st_b.n_jacobians >= 1
    assert dyn_b._plant._S.shape[0] * dyn_b._plant._S.shape[1] < (2 * n) ** 2 / 4
    # the dense run did form one (the check above can fail)
    assert dyn_d.banded is None and st_d.newton_structure == "dense"
    assert st_d.J.shape == (2 * n, 2 * n)
    assert np.abs(y_d[:n]).max() > 5e-6 and np.abs(y_d[n:]).max() > 4e-4   # it moves
    # same steps to the round-off of the right-hand sides: the banded and dense eq. 13 give
    # q_dd equal to about 1.4e-10 m/s^2 (7.5e-14 relative) here, which accumulates to
    # about STEPS * H * 1.4e-10 = 2.8e-11 in the velocities (measured 2.7e-11, positions
    # 1.5e-14); with the default Newton tolerances the runs differ by 1.5e-8
    assert np.abs(y_b[:n] - y_d[:n]).max() < 1e-13
    assert np.abs(y_b[n:] - y_d[n:]).max() < 2e-10


def test_banded_trbdf2_with_a_prescribed_hub_equals_dense():
    """The spin-up beam (N = 12, n_q = 37: the hub angle prescribed by its drive profile,
    1.6 rad after 5 s): the prescribed rows of the banded Newton matrix and a large rotation,
    whose geometric terms that matrix leaves out (more refreshes, the same steps)."""
    mech = load_model("spin_up_beam", overrides={"elements.beam.elements": 12})
    pres = {name: d.profile for name, d in mech.drives.items()}
    out = {}
    for structure in ("auto", "dense"):
        dyn = Dynamics(mech, prescribed=pres, structure=structure)
        stepper = dyn._stepper("trbdf2")
        stepper.rtol, stepper.atol = 1e-12, 1e-14
        y = np.zeros(2 * mech.n_q)
        dyn.fix_prescribed(0.0, y)
        for k in range(1000):
            y = dyn.step(y, None, 5e-3, t=k * 5e-3)
        out[structure] = (dyn, stepper, y)
    dyn_b, st_b, y_b = out["auto"]
    _, st_d, y_d = out["dense"]
    n = mech.n_q
    assert isinstance(dyn_b._plant, BandedCompiledPlant) and st_b.newton_structure == "banded"
    assert st_b.J is None and st_d.newton_structure == "dense"
    assert abs(y_d[0] - 1.5804) < 1e-3 and np.abs(y_d[n:]).max() > 1.0
    # measured 1.9e-14 (positions, rad and m) and 4.0e-13 (rates)
    assert np.abs(y_b[:n] - y_d[:n]).max() < 1e-12
    assert np.abs(y_b[n:] - y_d[n:]).max() < 1e-11
