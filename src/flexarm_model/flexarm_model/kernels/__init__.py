"""Compiled (numba) evaluation of all elements and the integrators: the DYN/KIN hot path.

One module per job:

=====================  ==================================================================
:mod:`.codes`          element type codes, the numba options of every kernel
:mod:`.structs`        the named tables, workspaces and plant data the kernels take
:mod:`.directors`      the spatial director primitive R(lam) b of the generated passes
:mod:`.element_kernels` every element type's passes, GENERATED from its class (codegen)
:mod:`.assembly`       all elements of a table: values, Jacobian, second rates, scatter
:mod:`.sparse_lu`      sparse LU of KIN's Newton matrix (factor, refactor, solve)
:mod:`.kin`            KIN: positions, DF, velocities, convective term (eq. 3-8)
:mod:`.eom`            eq. 13: reduced mass matrix, forces, accelerations
:mod:`.drive_profiles` the actuators' prescribed motions and forces as functions of t
:mod:`.plant`          the plant's state derivative, KIN warm-started (TR-BDF2 and RADAU5)
:mod:`.trbdf2`         one TR-BDF2 step of the plant (both stages)
:mod:`.rate_jacobian`  d q_dd / d q_dot of the plant at a KIN solution (RADAU5's J_v)
:mod:`.dense_lu`       dense LU, real and complex (RADAU5's Newton systems)
:mod:`.banded_lu`      banded LU, real and complex (the banded path's systems)
:mod:`.banded_eom`     KIN and eq. 13 through the banded augmented nodal system, its plant
:mod:`.banded_newton`  RADAU5's Newton matrices on the banded path
:mod:`.radau5`         RADAU5 over a whole run of the plant
:mod:`.banded_radau5`  the same source on the banded path (its hooks, ``specialize``)
:mod:`.banded_trbdf2`  the TR-BDF2 step's source on the banded path (its hooks)
=====================  ==================================================================

The element passes are generated (:mod:`flexarm_model.codegen`) from the element classes'
own deformation functions and mass coordinates in :mod:`flexarm_model.elements`, their one
source: for each type the values, values and gradient, and second rate along one direction
a (the velocity x_dot), i.e. e, De and ((D^2 e) a) a -- all that KIN and DYN need (eq. 6-8,
13) -- without full Hessians. Full Hessians (for LINEAR and the tests) come from the same
source evaluated with :class:`flexarm_model.jets.Jet`; tests check that both agree.

Every name is re-exported here (``kernels.plant_rhs``, ``kernels.TRUSS``, ...). The on-disk
cache of every module is one directory keyed on all of this subpackage's sources
(:mod:`flexarm_model.numba_cache`): an edit in one module recompiles its callers in the
others. A new module only has to be a ``.py`` file in this directory.
"""
from ..numba_cache import register as _register_cache

_register_cache()   # before any kernel is defined: the shared per-source cache directory

from .codes import (  # noqa: E402,F401
    BEAM_MASS, BEAM_MASS_ROTARY, DRIVE_BASE, EULER_NORM, NODE_INERTIA, PLANAR_BEAM, PLANAR_HINGE, POINT_MASS,
    SPATIAL_BEAM, SPATIAL_HINGE, TRUSS, _opts, kernel, specialize)
from .structs import (  # noqa: E402,F401
    BandedModel, BandedPlant, BandedScratch, BandedWorkspace, ElementTable, KinModel, KinWorkspace,
    LUFactors, MassModel, MassPattern, NewtonControl, Plant, ProfileTable, TRBDF2Coefficients, plain)
from .directors import (  # noqa: E402,F401
    director_gradient, director_rates, director_values)
from .element_kernels import (  # noqa: E402,F401
    MAX_COORDS, MAX_DIRECTORS, MAX_ROWS, element_all, element_curvature, element_jacobian, element_values,
    mass_all)
from .assembly import (  # noqa: E402,F401
    evaluate_all, evaluate_curvature, evaluate_jacobian, evaluate_values)
from .sparse_lu import (  # noqa: E402,F401
    REFACTOR_THRESHOLD, _full_factor, _refactor, new_factors, sparse_lu_factor,
    sparse_lu_solve)
from .kin import (  # noqa: E402,F401
    KIN_NOT_CONVERGED, KIN_OK, KIN_SINGULAR, _kin_newton, kinematics_positions, kinematics_solve,
    unwrap_angles)
from .eom import (  # noqa: E402,F401
    accelerations_and_input_map, eom_terms, rhs_accelerations, spd_back, spd_factor, spd_solve)
from .drive_profiles import (  # noqa: E402,F401
    PROFILE_CONST, PROFILE_CYCLOIDAL, PROFILE_NPAR, PROFILE_RAMP, PROFILE_SPIN_UP,
    PROFILE_TABLE, PROFILE_TRAPEZOIDAL, _hermite5_scalar, profile_eval, profile_values)
from .plant import (  # noqa: E402,F401
    PLANT_JUMP, PLANT_SLOW, plant_rhs, plant_rhs_map)
from .trbdf2 import (  # noqa: E402,F401
    NEWTON_GO_ON, carried_f0, end_derivative, newton_verdict, plant_newton, plant_trbdf2)
from .dense_lu import (  # noqa: E402,F401
    _radau_lu_factor, _radau_lu_solve)
from .banded_lu import (  # noqa: E402,F401
    band_factor, band_solve)
from .banded_eom import (  # noqa: E402,F401
    MASSLESS, assemble_A, assemble_G, banded_accelerations, banded_plant_rhs, jacobian_blocks,
    kinematics_banded, mass_blocks, predict_banded)
from .banded_newton import (  # noqa: E402,F401
    banded_factor, banded_keep_blocks, banded_newton_storage, banded_solve)
from .rate_jacobian import (  # noqa: E402,F401
    curvature_gradients, plant_rate_jacobian)
from .radau5 import (  # noqa: E402,F401
    NEWTON_MAX_ITER, RADAU_MAX_STEPS, RADAU_OK, RADAU_PLANT_FAILED, RADAU_STEP_TOO_SMALL,
    _radau_dense, _radau_f, _radau_factor, _radau_initial_step, _radau_jacobian, _radau_refresh,
    _radau_rms, _radau_solve, radau5_plant)
from .banded_radau5 import (  # noqa: E402,F401
    _banded_f, _banded_initial_step, banded_jacobian, radau5_banded)
from .banded_trbdf2 import (  # noqa: E402,F401
    banded_apply, banded_newton_stage, banded_trbdf2)
