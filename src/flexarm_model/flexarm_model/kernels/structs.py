"""The named structures the compiled kernels take: tables, workspaces and the plant's data.

Each is a :class:`typing.NamedTuple` of arrays and scalars, built once in Python. The hot
entry points take a handful of these instead of long positional lists (the plant's TR-BDF2
step took 42 parameters, the plant itself travelled as an 18-entry tuple).

They cross from Python into compiled code as their :func:`plain` twins (the same arrays in
plain tuples): numba's dispatcher types plain tuples in C but a named tuple in Python,
which cost 4 us per call, 6 % of an eq. 13 evaluation. Each kernel names its argument on
entry (``km = KinModel(*km)``, free in compiled code) and reads the fields by name; it
passes the plain tuple on, so every kernel is compiled for one type.
"""
from typing import NamedTuple

import numpy as np


def plain(value):
    """The plain-tuple twin of a structure (nested structures too; the arrays are shared)."""
    if isinstance(value, tuple):
        return tuple(plain(v) for v in value)
    return value


class ElementTable(NamedTuple):
    """Flat element table (:class:`flexarm_model.compiled.CompiledElements`)."""

    types: np.ndarray   #: (n_el,) element type codes (:mod:`.codes`)
    cols: np.ndarray    #: (n_el, 14) the element's coordinates in x
    ncols: np.ndarray   #: (n_el,) how many of cols are used
    rows: np.ndarray    #: (n_el,) first output row (deformation or mass coordinate)
    nrows: np.ndarray   #: (n_el,) output rows
    par: np.ndarray     #: (n_el, 4) scalar parameters (reference length, ...)
    bases: np.ndarray   #: (n_el, 6, 3, 4, 4) quadratic forms of the rotated unit vectors
    n_out: int          #: outputs of the whole table (n_e or n_w)


class LUFactors(NamedTuple):
    """Workspace of the sparse LU of KIN's Newton matrix (:func:`.sparse_lu.new_factors`)."""

    ud: np.ndarray      #: (n,) U's diagonal by pivot step
    uval: np.ndarray    #: (n, n) U's column values by step
    lval: np.ndarray    #: (n, n) L's column values by step
    w: np.ndarray       #: (n,) dense work column
    mark: np.ndarray    #: (n,) structural marks of the work column
    perm: np.ndarray    #: (n,) pivot row of each step
    pinv: np.ndarray    #: (n,) its inverse
    ucnt: np.ndarray    #: (n,) entries of U's structural column
    uidx: np.ndarray    #: (n, n) their steps
    lcnt: np.ndarray    #: (n,) entries of L's structural column
    lidx: np.ndarray    #: (n, n) their original rows
    qcol: np.ndarray    #: (n,) column order
    acol_ptr: np.ndarray  #: (n + 1,) structural pattern of A by columns
    acol_row: np.ndarray  #: its rows
    blocks: np.ndarray  #: (2, n) diagonal block of each row and of each pivot step
    ocnt: np.ndarray    #: (n,) entries of A's column below its diagonal block, by step
    oidx: np.ndarray    #: (n, n) their original rows
    oval: np.ndarray    #: (n, n) their values
    stats: np.ndarray   #: [pattern valid, full factorizations, refactorizations]


class KinModel(NamedTuple):
    """What KIN needs of a mechanism (:func:`.kin.kinematics_solve`)."""

    dim: int            #: 2 (planar) or 3 (spatial)
    tab: ElementTable   #: the deformation elements
    sel: np.ndarray     #: deformations that are fixed (rigid: first n_o) or inputs (q)
    c: np.ndarray       #: the calculable coordinates (the unknowns of KIN)
    n_o: int            #: rigid deformations (their target is zero)
    ang: np.ndarray     #: (n_sel,) True where the deformation is an angle (wrapped to 2 pi)
    tol: float          #: Newton tolerance on the residual
    max_iter: int       #: Newton iterations


class MassModel(NamedTuple):
    """What eq. 13 needs of a mechanism (:func:`.eom.eom_terms`)."""

    n_m: int            #: actuator (input) coordinates, the first entries of q
    dim: int            #: 2 or 3
    mtab: ElementTable  #: the mass elements (mass coordinates w)
    M_w: np.ndarray     #: (n_w, n_w) mass matrix of the mass coordinates
    f_w: np.ndarray     #: (n_w,) forces on w (gravity)
    f_x: np.ndarray     #: (n_x,) forces on x
    K_eps: np.ndarray   #: stiffness of the flexible deformations
    C_eps: np.ndarray   #: damping of the flexible deformations


class ProfileTable(NamedTuple):
    """The compiled drive profiles (:meth:`flexarm_model.dynamics.Dynamics.profile_table`)."""

    kinds_m: np.ndarray  #: (n_p,) motion profile kind of each prescribed actuator (idx_p order)
    par_m: np.ndarray    #: (n_p, PROFILE_NPAR) its parameters
    kinds_f: np.ndarray  #: (n_f,) force profile kinds
    par_f: np.ndarray    #: (n_f, PROFILE_NPAR) their parameters
    idx_f: np.ndarray    #: (n_f,) actuator of each force profile
    knots: np.ndarray    #: (n_knots, 4) shared table knots (t, value, rate, acceleration)


class KinWorkspace(NamedTuple):
    """The last KIN solution that predicts the next (advanced in place by the plant)."""

    x: np.ndarray       #: (n_x,) nodal coordinates
    q: np.ndarray       #: (n_q,) generalized coordinates
    DF: np.ndarray      #: (n_x, n_q) first-order transfer function
    e: np.ndarray       #: (n_e,) deformations
    fac: LUFactors      #: sparse LU of A at that solution
    have: np.ndarray    #: (1,) bool: fac belongs to that solution


class Plant(NamedTuple):
    """The compiled plant's constant data (:class:`flexarm_model.dynamics.CompiledPlant`)."""

    max_jump: float     #: largest step in q from the last KIN solution
    idx_d: np.ndarray   #: free (dynamic) entries of q
    idx_p: np.ndarray   #: prescribed actuators
    kin: KinModel
    mass: MassModel
    prof: ProfileTable


class NewtonControl(NamedTuple):
    """Stopping rules of the TR-BDF2 stages' simplified Newton."""

    atol: float
    rtol: float
    max_iter: int


class TRBDF2Coefficients(NamedTuple):
    """gamma = 2 - sqrt 2, d = gamma / 2 and the BDF2 stage's c1, c0."""

    gamma: float
    d: float
    c1: float
    c0: float


class MassPattern(NamedTuple):
    """The nodal mass matrix M_x = W_x^T M_w W_x of the banded path as precomputed products
    (:class:`flexarm_model.sparse.SparseStructure`): per mass element k, the terms
    t = ptr[k] .. ptr[k + 1] - 1 of its block, each W[i1, j1] M_w[i1, i2] W[i2, j2] with
    W = the element's Jacobian block, over the entries of W that can be nonzero and the
    nonzero entries of M_w; the first nlo[k] of them fall on or below the diagonal."""

    ptr: np.ndarray     #: (n_mel + 1,) first term of each mass element
    nlo: np.ndarray     #: (n_mel,) its terms on or below the diagonal (listed first)
    a: np.ndarray       #: (n_t, 2) the two factors' flat positions in the blocks: those of
                        #: MB[k, i1, j1] and MB[k, i2, j2] in MB.reshape(-1)
    m: np.ndarray       #: (n_t,) M_w[i1, i2]
    at: np.ndarray      #: (n_t, 2) band position: row p1, column p2 - p1 + kg
    wptr: np.ndarray    #: (n_mel + 1,) first entry of each element's nonzero pattern of W
    wij: np.ndarray     #: (n_w_nz, 3) i, j and the augmented position gx of coordinate j


class BandedScratch(NamedTuple):
    """Scratch arrays of one banded right-hand side (:func:`.banded_eom.banded_plant_rhs`,
    :func:`.banded_eom.banded_accelerations`): allocated once with the structure
    (:class:`flexarm_model.sparse.SparseStructure`), overwritten by every evaluation. e and
    qdd are what banded_accelerations returns: a caller that keeps them copies them."""

    x: np.ndarray       #: (n_x,) the predicted, then the new nodal coordinates
    target: np.ndarray  #: (n_sel,) KIN's target deformations
    r: np.ndarray       #: (n_sel,) KIN's residual, A's right-hand side
    b: np.ndarray       #: (n_sel,) A's solution (:func:`.banded_eom._a_solve`)
    xd: np.ndarray      #: (n_x,) x_dot
    e: np.ndarray       #: (n_e,) deformations
    s: np.ndarray       #: (n_e,) ((D^2 D) x_dot) x_dot
    w: np.ndarray       #: (n_w,) mass coordinates
    sw: np.ndarray      #: (n_w,) ((D^2 W) x_dot) x_dot
    GBl: np.ndarray     #: (n_g, kg + 1) the lower band of M_x (no constraint rows)
    GBf: np.ndarray     #: (n_g, 3 kg + 1) the augmented matrix's band and LU
    gpiv: np.ndarray    #: (n_g,) its pivots
    rhs: np.ndarray     #: (n_g,) the augmented system's right-hand side and solution
    g: np.ndarray       #: (rows,) one mass element's forces
    Q: np.ndarray       #: (n_q,) generalized forces
    qdd: np.ndarray     #: (n_q,) accelerations
    q: np.ndarray       #: (n_q,) q with the prescribed entries
    qd: np.ndarray      #: (n_q,) q_dot with the prescribed entries
    uu: np.ndarray      #: (n_m,) inputs with the force profiles
    qdd_p: np.ndarray   #: (n_p,) prescribed accelerations


class BandedModel(NamedTuple):
    """The banded structure of a mechanism (:class:`flexarm_model.sparse.SparseStructure`):
    what the augmented eq. 13 (:func:`.banded_eom.banded_accelerations`) and its Newton
    matrices (:mod:`.banded_newton`) need. Positions are in the banded orders: A's rows
    (arow_sel) and columns (acol, acol_c), the augmented matrix's unknowns (gx, gcon)."""

    dim: int            #: 2 or 3
    tab: ElementTable   #: the deformation elements
    sel: np.ndarray     #: KIN's selected deformations (as :class:`KinModel`)
    c: np.ndarray       #: the calculable coordinates
    n_o: int            #: rigid deformations
    ang: np.ndarray     #: angular deformations (wrapped to 2 pi)
    tol: float          #: KIN's Newton tolerance
    max_iter: int       #: KIN's Newton iterations
    mtab: ElementTable  #: the mass elements
    M_w: np.ndarray     #: (n_mel, r, r) the diagonal blocks of M_w, one per mass element
    f_w: np.ndarray     #: (n_w,) forces on w
    f_x: np.ndarray     #: (n_x,) forces on x
    kidx: np.ndarray    #: (nnz, 2) nonzero entries of K_eps
    kval: np.ndarray    #: their values
    cidx: np.ndarray    #: (nnz, 2) nonzero entries of C_eps
    cval: np.ndarray    #: their values
    n_m: int            #: actuator coordinates
    idx_d: np.ndarray   #: free entries of q
    idx_p: np.ndarray   #: prescribed actuators
    kla: int            #: A's lower half-bandwidth
    kua: int            #: A's upper half-bandwidth
    ablk: np.ndarray    #: (n_c,) end (exclusive) of the diagonal block of each of A's rows
    #: in its block lower triangular form (:func:`.banded_lu.band_factor_blocks`)
    acol: np.ndarray    #: (n_x,) A's column of each coordinate (-1 fixed)
    arow_sel: np.ndarray  #: (n_sel,) A's row of each selected deformation
    acol_c: np.ndarray  #: (n_c,) A's column of each calculable coordinate
    amap: np.ndarray    #: (n_t, 2) A's structural entries: flat index in DB, flat index in
    #: A's band storage (:func:`.banded_eom.assemble_A`)
    def_el: np.ndarray  #: (n_e,) table element of each deformation
    def_loc: np.ndarray  #: (n_e,) its row in the element
    gx: np.ndarray      #: (n_x,) augmented position of a free coordinate (-1 fixed)
    gcon: np.ndarray    #: (n_sel,) augmented position of a constrained row (-1 free)
    kg: int             #: the augmented matrix's half-bandwidth
    n_g: int            #: its size
    eps_sel: np.ndarray  #: sel position of each flexible coordinate
    DB: np.ndarray      #: (n_el, rows, 14) deformation Jacobian blocks (scratch, last state)
    MB: np.ndarray      #: (n_mel, rows, 14) mass-coordinate Jacobian blocks (scratch)
    mpat: MassPattern   #: M_x as precomputed products of the blocks MB
    sym: bool           #: the augmented matrix is symmetric: no constraint rows, K_eps and
                        #: C_eps symmetric (the Newton matrices are factored by LDL^T)
    scr: BandedScratch  #: scratch of one evaluation


class BandedWorkspace(NamedTuple):
    """The banded path's last KIN solution (as :class:`KinWorkspace`, A's banded LU in place
    of DF and the sparse factors)."""

    x: np.ndarray       #: (n_x,) nodal coordinates
    q: np.ndarray       #: (n_q,) generalized coordinates
    e: np.ndarray       #: (n_e,) deformations
    AB: np.ndarray      #: banded LU of A at that solution (:mod:`.banded_lu` storage)
    apiv: np.ndarray    #: its pivots
    have: np.ndarray    #: (1,) bool: AB belongs to that solution


class BandedPlant(NamedTuple):
    """The compiled plant's constant data on the banded path (as :class:`Plant`)."""

    max_jump: float     #: largest step in q from the last KIN solution
    idx_p: np.ndarray   #: prescribed actuators
    prof: ProfileTable
    model: BandedModel
