"""Exceptions raised by flexarm_model.

All subclass built-in exceptions so that callers may catch either the
specific class or the generic one (STYLE.md, python-control habit).
Their messages are one line: :func:`fmt_array` prints a vector for them.
"""
import numpy as np


def fmt_array(a, precision=6, separator=" "):
    """A vector for an error message, on one line however long (numpy wraps at 75)."""
    return np.array2string(np.asarray(a, float), precision=precision, separator=separator,
                           max_line_width=10 ** 9)


class ModelError(ValueError):
    """A mechanism or model file is malformed or not well posed."""


class ConvergenceError(RuntimeError):
    """An iterative solve (kinematics, statics, implicit step) did not converge."""


class SingularConfigurationError(ConvergenceError):
    """The constraint Jacobian is singular at the requested configuration."""


class TrajectoryError(ValueError):
    """A trajectory is malformed, unreachable or passes through a singularity."""


def require_finite(what, **arrays):
    """Raise ConvergenceError if any named result is not finite: a result that is not
    finite is an error, never printed as a result."""
    import numpy as np
    for name, a in arrays.items():
        a = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ConvergenceError(f"{what}: the result {name} is not finite "
                                   f"({int(np.count_nonzero(~np.isfinite(a)))} of {a.size} "
                                   f"entries); the model's numbers are beyond what the "
                                   f"solvers resolve")


def massless_message(M, q, names=None):
    """One line naming the generalized coordinate that carries (almost) no mass in ``M``."""
    import numpy as np
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    k = int(np.argmax(np.abs(V[:, 0])))
    which = names[k] if names is not None else f"q[{k}]"
    return (f"reduced mass matrix is not positive definite at q = "
            f"{fmt_array(q)}: {which!r} carries no mass "
            f"(smallest eigenvalue {lam[0]:.3g}); give the element rotary inertia, a point mass "
            f"or a drive inertia")
