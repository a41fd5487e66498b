"""Packing of a finalized mechanism into flat arrays for :mod:`flexarm_model.kernels`.

:class:`CompiledElements` evaluates all deformations (or all mass
coordinates) of a mechanism in one compiled call, returning the values, the
Jacobian with respect to x and the second derivative along a direction a:
``(D(x), D_x, ((D^2 D) a) a)``.
"""
import numpy as np

from . import kernels

MAX_COLS, MAX_PAR, MAX_BASES = 14, 4, 6


class CompiledElements:
    """Flat element tables for the compiled kernels.

    Parameters
    ----------
    mech : Mechanism
        Finalized.
    mass : bool
        Pack the mass elements (mass coordinates) instead of deformations.
    """

    def __init__(self, mech, mass=False):
        self.mass = bool(mass)
        self.dim = mech.dim
        self.n_x = mech.n_x
        if mass:
            idx = list(mech.mass_elements)
            starts = [mech.mass_slices[k].start for k in idx]
            sizes = [mech.mass_slices[k].stop - mech.mass_slices[k].start for k in idx]
            self.n_out = mech.n_w
        else:
            idx = [k for k, el in enumerate(mech.elements) if el.n_def > 0]
            starts = [mech.def_slices[k].start for k in idx]
            sizes = [mech.elements[k].n_def for k in idx]
            self.n_out = mech.n_e
        n = len(idx)
        self.types = np.zeros(n, dtype=np.int64)
        self.cols = np.zeros((n, MAX_COLS), dtype=np.int64)
        self.ncols = np.zeros(n, dtype=np.int64)
        self.rows = np.array(starts, dtype=np.int64)
        self.nrows = np.array(sizes, dtype=np.int64)
        self.par = np.zeros((n, MAX_PAR))
        self.bases = np.zeros((n, MAX_BASES, 3, 4, 4))
        for r, k in enumerate(idx):
            el = mech.elements[k]
            t, par, bases = el.mass_kernel_data() if mass else el.kernel_data()
            cols = mech.el_coords[k]
            self.types[r] = t
            self.cols[r, :len(cols)] = cols
            self.ncols[r] = len(cols)
            self.par[r, :len(par)] = par
            for b, B in enumerate(bases):
                self.bases[r, b] = B

    @property
    def table(self):
        """The :class:`~flexarm_model.kernels.ElementTable` the compiled kernels take."""
        return kernels.ElementTable(self.types, self.cols, self.ncols, self.rows, self.nrows,
                                    self.par, self.bases, self.n_out)

    def __call__(self, x, a):
        """Values (n_out,), Jacobian (n_out, n_x) and ((D^2 .) a) a (n_out,) at x."""
        v = np.empty(self.n_out)
        D = np.zeros((self.n_out, self.n_x))
        s = np.empty(self.n_out)
        kernels.evaluate_all(x, a, self.dim, self.types, self.cols, self.ncols, self.rows,
                             self.nrows, self.par, self.bases, self.mass, v, D, s)
        return v, D, s
