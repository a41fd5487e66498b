"""One TR-BDF2 step of the compiled plant on the banded path (:mod:`.banded_eom`), for
:class:`flexarm_model.integrators.TRBDF2` on large models.

:func:`banded_trbdf2` is :func:`.trbdf2.plant_trbdf2`'s source (and
:func:`banded_newton_stage` :func:`.trbdf2.plant_newton`'s) compiled with the right-hand
side :func:`.banded_eom.banded_plant_rhs` and the iteration matrix I - d h J applied
through the banded LU of RADAU5's Newton matrices (:func:`.banded_newton.banded_factor`,
:func:`.banded_newton.banded_solve`: I - d h J = d h (mu I - J) with mu = 1 / (d h), J
from the element blocks at the Jacobian's state, without the geometric and convective
terms, which changes the convergence rate of the simplified Newton iteration, not its
solution); :func:`.codes.specialize`. The predictors, iterations, stopping rule,
first-same-as-last carry-over and end derivative are written once, in :mod:`.trbdf2`.
"""

from .banded_eom import banded_plant_rhs
from .banded_newton import banded_solve
from .codes import kernel, specialize
from .structs import BandedPlant
from .trbdf2 import carried_f0, plant_newton, plant_trbdf2


@kernel
def banded_apply(NM, v, plant):
    """(I - d h J)^-1 v from the banded factors NM = (Jb, S, piv, free_q, mu) of
    mu I - J, mu = 1 / (d h): (mu I - J)^-1 (mu v), a new array."""
    Jb, S, piv, free_q, mu = NM
    x = v * mu
    banded_solve(S, piv, Jb, mu, free_q, plant, x)
    return x


@kernel(inline=True)
def _banded_rhs_map(t, y, u, ws, plant, mb, kept_df):
    """banded_plant_rhs as the Newton stages' right-hand side: the banded path gives no
    input map (``mb`` is left as it is) and solves KIN in full at every call (``kept_df``
    is not used)."""
    return banded_plant_rhs(t, y, u, ws, plant)


@kernel
def _banded_carried_f0(y, y_end, f0, u, u_end, mb_end, idx_p):
    """:func:`.trbdf2.carried_f0` without an input map: f0 carries over only to the same
    held input (where u differs from u_end, (False, f0): f0 is evaluated)."""
    for j in range(u.shape[0]):
        if u[j] != u_end[j]:
            return False, f0
    return carried_f0(y, y_end, f0, u, u_end, mb_end, idx_p)


#: :func:`.trbdf2.plant_newton` on the banded path: simplified Newton on
#: y - dh f(t, y) = b with the banded factors NM (:func:`banded_apply`) in place of Minv
banded_newton_stage = specialize(plant_newton, "banded_newton_stage",
                                 plant_rhs_map=_banded_rhs_map, _apply=banded_apply)

_DOC = """:func:`.trbdf2.plant_trbdf2` on the banded path: the same source, predictors,
    iterations, stopping rules and results, with NM = (Jb, S, piv, free_q, mu) the banded
    factors of the Newton matrix in place of Minv (:func:`banded_apply`), ``ws`` and
    ``plant`` those of :func:`.banded_eom.banded_plant_rhs`. The banded right-hand side
    gives no input map: ``mb`` is not written, ``mb_end`` is zero, and f0 carries over
    (``carry``) only to the same held input. Returns as plant_trbdf2; ``f1`` receives the
    end derivative.
    """

#: both TR-BDF2 stages of the banded plant in one call (see ``_DOC``)
banded_trbdf2 = specialize(plant_trbdf2, "banded_trbdf2", doc=_DOC, Plant=BandedPlant,
                           plant_rhs=banded_plant_rhs, carried_f0=_banded_carried_f0,
                           plant_newton=banded_newton_stage, _apply=banded_apply)
