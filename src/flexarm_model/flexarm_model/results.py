"""The result of a simulation, shared by every integrator (a leaf module: it imports nothing
of flexarm_model, so the integrators and :mod:`.simulation` can all return it)."""


class SimulationResult:
    """Time history of a simulation: t (N,), q and q_dot (N, n_q), solver stats.

    ``stats`` holds the integrator's name ('integrator') and its counters (njev, nlu,
    and for the compiled Radau also n_steps, n_accepted, n_rejected, n_newton).
    """

    def __init__(self, t, q, q_dot, nfev, message, success, stats=None):
        self.t, self.q, self.q_dot = t, q, q_dot
        self.nfev, self.message, self.success = nfev, message, success
        self.stats = {} if stats is None else stats
