#!/usr/bin/env python3
"""Why a turning beam of flexarm's planar beam elements converges with the order 2 (docs/
benchmarks.md, Convergence): a static check with numpy only, no flexarm.

A cantilever of the spin-up's beam (L = 10 m, EI = 1.4e4 N m^2, rhoA = 1.2 kg/m) turning at
Omega = 2.5 rad/s with the angular acceleration alpha = 0.8 rad/s^2 (about the state at the
spin-up's peak deflection), as a linear static problem: the transverse load rhoA alpha x and
the centrifugal axial force N(x) = rhoA Omega^2 (L^2 - x^2) / 2, whose work on the slopes,
the integral of N w'^2 / 2, is the geometric stiffening. Cubic Hermite elements for w
(the element stiffness EI/h^3 [12 6h -12 6h; ...] and the geometric stiffness integral of
N H' H'^T, 8-point Gauss), with N either

* ``constant``: constant in each element (its mean), as with one elongation per element, or
* ``exact``: N(x) at the quadrature points.

Prints the tip deflection for 1 to 64 elements and the observed orders: about 2 for the
constant N, 4 for the exact N.

Usage: ``python bench/static_axial_force_order.py``
"""
import numpy as np

L, EI, RHOA, OMEGA, ALPHA = 10.0, 1.4e4, 1.2, 2.5, 0.8
G, GW = np.polynomial.legendre.leggauss(8)
S, W = (G + 1) / 2, GW / 2          # on [0, 1]


def axial_force(x):
    return RHOA * OMEGA ** 2 * (L ** 2 - x ** 2) / 2


def hermite(s, h):
    """Shape functions and their x-derivatives at s in [0, 1], dofs (w_p, w'_p, w_q, w'_q)."""
    n = np.array([1 - 3 * s ** 2 + 2 * s ** 3, h * (s - 2 * s ** 2 + s ** 3),
                  3 * s ** 2 - 2 * s ** 3, h * (-s ** 2 + s ** 3)])
    dn = np.array([-6 * s + 6 * s ** 2, h * (1 - 4 * s + 3 * s ** 2), 6 * s - 6 * s ** 2,
                   h * (-2 * s + 3 * s ** 2)]) / h
    return n, dn


def tip_deflection(ne, mode):
    h = L / ne
    K = np.zeros((2 * ne + 2, 2 * ne + 2))
    f = np.zeros(2 * ne + 2)
    kb = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    for e in range(ne):
        x = e * h + h * S
        mean = float(W @ axial_force(x))
        ke, fe = kb.copy(), np.zeros(4)
        for xk, sk, wk in zip(x, S, W):
            n, dn = hermite(sk, h)
            ke += (mean if mode == "constant" else axial_force(xk)) * np.outer(dn, dn) * wk * h
            fe += RHOA * ALPHA * xk * n * wk * h
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
        f[2 * e:2 * e + 4] += fe
    return np.linalg.solve(K[2:, 2:], f[2:])[-2]     # clamped root


def main():
    counts = (1, 2, 4, 8, 16, 32, 64)
    for mode in ("constant", "exact"):
        P = [tip_deflection(n, mode) for n in counts]
        orders = [np.log2(abs(a - b) / abs(b - c)) for a, b, c in zip(P, P[1:], P[2:])]
        print(f"N {mode}: tip deflection (m) " + " ".join(f"{p:.12f}" for p in P))
        print("  observed orders from N, 2N, 4N = " + ", ".join(
            f"{n}: {o:.2f}" for n, o in zip(counts, orders)))


if __name__ == "__main__":
    main()
