"""flexarm_model: nonlinear finite-element models of manipulators with flexible links.

The SPACAR method (docs/formulation.md, docs/paper-arm.md): nodal coordinates
x, deformations e = D(x) invariant under rigid motion, the geometric transfer
function x = F(q) (KIN), reduced equations of motion (DYN, paper eq. 13),
static equilibrium (STATIC). Pure Python (numpy, scipy, python-control);
never imports rclpy. Importing it changes nothing outside it (no environment
variables, no thread pools); the programs built on it limit BLAS to one thread
themselves (:func:`flexarm_model.threads.single_threaded_blas`).
"""
from .errors import ModelError, ConvergenceError, SingularConfigurationError, TrajectoryError
from .mechanism import Mechanism, RIGID, RELEASED, INPUT, FLEXIBLE
from .kinematics import Kinematics, KinematicResult
from .dynamics import Dynamics, Hold
from .results import SimulationResult
from .simulation import simulate
from .statics import static_equilibrium, StaticResult

__version__ = "0.1.0"

__all__ = ["ModelError", "ConvergenceError", "SingularConfigurationError", "TrajectoryError",
           "Mechanism", "RIGID", "RELEASED", "INPUT", "FLEXIBLE", "Kinematics",
           "KinematicResult", "Dynamics", "Hold", "simulate", "SimulationResult",
           "static_equilibrium", "StaticResult"]
