"""Well-posedness check of a mechanism (docs/formulation.md, partition).

A mechanism is well posed when dim x^c = dim e^o + dim e^m + dim eps^m and
the square constraint Jacobian A = dD^(o,m,eps)/dx^c is regular. The SVD
of A names the elements involved in an over- or under-constraint.
"""
import numpy as np

from .errors import ModelError

RANK_TOL = 1e-9


def _owner(mech):
    """Element name of each global deformation index."""
    names = np.empty(mech.n_e, dtype=object)
    for el, sl in zip(mech.elements, mech.def_slices):
        names[sl] = el.name
    return names


def _coord_owner(mech):
    names = np.empty(mech.n_x, dtype=object)
    for node in mech.nodes.values():
        names[node.index] = node.name
    return names


def constraint_jacobian(mech, x):
    """A = dD^(o,m,eps)/dx^c at x: rows idx_sel, columns idx_c."""
    _, De, _ = mech.deformations(x)
    return De[np.ix_(mech.idx_sel, mech.idx_c)]


def diagnose(mech, x=None):
    """Counts and SVD diagnosis; returns a dict and a list of problems (strings)."""
    x = mech.x0 if x is None else x
    A = constraint_jacobian(mech, x)
    n_rows, n_cols = A.shape
    problems = []
    U, s, Vt = np.linalg.svd(A)
    scale = max(1.0, s.max() if s.size else 1.0)
    rank = int(np.sum(s > RANK_TOL * scale))
    owner, cowner = _owner(mech), _coord_owner(mech)
    if rank < n_rows:
        # dependent constraints: left null space of A
        N = U[:, rank:]
        w = np.linalg.norm(N, axis=1)
        rows = mech.idx_sel[w > 1e-6]
        els = sorted(set(owner[rows]))
        defs = sorted(set(mech.def_name[k] for k in rows))
        problems.append(f"over-constrained: {n_rows - rank} redundant constraint(s) among "
                        f"elements {', '.join(els)} (deformations {', '.join(defs)}); "
                        f"release one of them")
    if rank < n_cols:
        N = Vt[rank:].T
        w = np.linalg.norm(N, axis=1)
        cols = mech.idx_c[w > 1e-6]
        nodes = sorted(set(cowner[cols]))
        els = sorted({el.name for el in mech.elements if set(el.nodes) & set(nodes)
                      and el.n_def > 0 and not el.name.endswith(".norm")})
        problems.append(f"under-constrained: {n_cols - rank} free motion(s) of nodes "
                        f"{', '.join(nodes)} (elements {', '.join(els)}); "
                        f"make a deformation rigid, an input or flexible, or fix a node")
    info = {"n_x_calculated": n_cols, "n_constraints": n_rows, "rank": rank,
            "n_rigid": mech.n_o, "n_inputs": mech.n_m, "n_flexible": mech.n_eps,
            "smallest_singular_value": float(s.min()) if s.size else 0.0}
    return info, problems


def check_well_posed(mech, x=None):
    """Raise :class:`ModelError` naming the elements if the mechanism is not well posed."""
    info, problems = diagnose(mech, x)
    if info["n_constraints"] != info["n_x_calculated"] and not problems:
        problems.append("coordinate count mismatch")
    if problems:
        counts = (f"{info['n_x_calculated']} calculated coordinates vs {info['n_constraints']} "
                  f"constraints ({info['n_rigid']} rigid + {info['n_inputs']} inputs + "
                  f"{info['n_flexible']} flexible)")
        raise ModelError(f"mechanism {mech.name!r} is not well posed: {counts}; " + "; ".join(problems))
    return info


#: A flexible coordinate whose share of the mass matrix is below this (relative to the
#: largest diagonal entry of Mbar, or as the smallest eigenvalue of the diagonally scaled
#: flexible block) carries no mass.
MASS_TOL = 1e-12


def massless_flexible(mech):
    """Names of flexible coordinates that carry no mass at the reference configuration.

    The flexible block of Mbar = DW^T M_w DW (eq. 10) at q = 0 must be positive
    definite for the equations of motion (eq. 13) and the constrained modes (eq. 18).
    Returns the flexible names of a null direction of that block (empty if it is
    regular), computed with the python element formulas (no compiled kernels).
    """
    n_m, n_eps = mech.n_m, mech.n_eps
    if n_eps == 0:
        return []
    x = mech.x0
    _, De, _ = mech.deformations(x)
    A = De[np.ix_(mech.idx_sel, mech.idx_c)]
    rhs = np.zeros((len(mech.idx_sel), mech.n_q))
    rhs[mech.n_o:, :] = np.eye(mech.n_q)
    DF = np.zeros((mech.n_x, mech.n_q))
    try:
        DF[mech.idx_c] = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        return []   # a singular A is reported by check_well_posed
    _, Dw, _ = mech.mass_coordinates(x)
    DW = Dw @ DF
    M = DW.T @ (mech.M_w @ DW)
    if not np.all(np.isfinite(M)):
        return list(mech.flexible_names)
    Mee = M[n_m:, n_m:]
    d = np.diag(Mee).copy()
    scale = max(float(np.abs(np.diag(M)).max()), 1e-300)
    zero = d <= MASS_TOL * scale
    if np.any(zero):
        return [mech.flexible_names[k] for k in np.flatnonzero(zero)]
    s = 1.0 / np.sqrt(d)
    lam, V = np.linalg.eigh(Mee * s[:, None] * s[None, :])
    if lam[0] > MASS_TOL * max(1.0, float(lam[-1])):
        return []
    v = np.abs(V[:, 0])
    return [mech.flexible_names[k] for k in np.flatnonzero(v > 0.1 * v.max())]
