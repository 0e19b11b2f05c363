"""St. Venant-Kirchhoff and viscous stress, nodal forces, the step check's health test and the
viscous power (docs/method.md §4.5-§4.9), per element, components first."""

from __future__ import annotations

from . import ops
from .geometry import det3

__all__ = ["elastic_strain", "svk_stress", "add_viscous_stress", "nodal_forces", "healthy",
           "viscous_power_density", "elastic_energy_density"]


def elastic_strain(eps, eps_p, out):
    """``eps_e = eps - eps_p``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = eps[i, j] - eps_p[i, j]


def svk_stress(eps_e, lam, mu, out):
    """``sigma_e = lam tr(eps_e) I + 2 mu eps_e`` (paper convention: twice the second
    Piola-Kirchhoff stress of St. Venant-Kirchhoff), docs/method.md §4.5."""
    tr = lam * (eps_e[0, 0] + eps_e[1, 1] + eps_e[2, 2])
    for i in range(3):
        for j in range(3):
            if i == j:
                out[i, j] = (2.0 * mu) * eps_e[i, j] + tr
            else:
                out[i, j] = (2.0 * mu) * eps_e[i, j]


def add_viscous_stress(nu, phi, psi, sigma):
    """``sigma += phi tr(nu) I + 2 psi nu`` (the viscous stress, docs/method.md §4.6), in place."""
    tr = phi * (nu[0, 0] + nu[1, 1] + nu[2, 2])
    for i in range(3):
        for j in range(3):
            if i == j:
                sigma[i, j] = sigma[i, j] + ((2.0 * psi) * nu[i, j] + tr)
            else:
                sigma[i, j] = sigma[i, j] + (2.0 * psi) * nu[i, j]


def nodal_forces(F, S, B, vol, G, out):
    """Forces the element exerts on its nodes, ``f = -(vol/2) F S B^T`` (docs/method.md §4.7).

    ``out[i, a]`` the force on node ``i``; ``G`` (3x3) scratch for ``F S``.
    """
    for a in range(3):
        for c in range(3):
            G[a, c] = F[a, 0] * S[0, c] + F[a, 1] * S[1, c] + F[a, 2] * S[2, c]
    h = -0.5 * vol
    for i in range(4):
        for a in range(3):
            out[i, a] = h * (B[i, 0] * G[a, 0] + B[i, 1] * G[a, 1] + B[i, 2] * G[a, 2])


def healthy(F, f):
    """Finite ``F`` and forces and ``det F > 0``: what the simulation's step check accepts."""
    J = det3(F)
    ok = ops.isfinite(J) & (J > 0.0)
    for a in range(3):
        for b in range(3):
            ok = ok & ops.isfinite(F[a, b])
        for i in range(4):
            ok = ok & ops.isfinite(f[i, a])
    return ok


def _trace_and_square(t):
    """``tr(t)`` and ``t:t`` (summed row by row)."""
    tr = t[0, 0] + t[1, 1] + t[2, 2]
    tt = t[0, 0] * t[0, 0]
    for i in range(3):
        for j in range(3):
            if i + j > 0:
                tt = tt + t[i, j] * t[i, j]
    return tr, tt


def viscous_power_density(nu, phi, psi):
    """``phi tr(nu)^2 + 2 psi nu:nu``: ``4 / vol`` times the element's viscous power
    ``(vol/4) sigma_v : nu`` (docs/method.md §4.6)."""
    tr, nn = _trace_and_square(nu)
    return phi * tr * tr + 2.0 * psi * nn


def elastic_energy_density(eps_e, lam, mu):
    """Energy per rest volume ``lam/8 tr(eps_e)^2 + mu/4 eps_e:eps_e`` (docs/method.md §4.5)."""
    tr, ee = _trace_and_square(eps_e)
    return lam / 8.0 * tr * tr + mu / 4.0 * ee
