"""The cohesive traction-separation law of the crack faces (docs/method.md §18), per quadrature point,
components first: an opening ``d[a]``, a unit normal ``n[a]`` (each an ``(m,)`` vector on the numpy
driver), the history ``kappa`` and the penalty stiffness ``k`` per point.

The law (§18.2): the effective opening ``delta = sqrt(beta^2 |d_s|^2 + <d_n>^2)`` (``d_n = d . n``,
``d_s = d - d_n n``, ``<.>`` the positive part) has the envelope ``T(delta) = k delta`` up to
``delta_0 = sigma_c / k``, then ``sigma_c (delta_c - delta) / (delta_c - delta_0)`` down to 0 at
``delta_c = 2 G_c / sigma_c``; the history ``kappa = max(kappa_old, delta)``; the traction is the
secant ``S(kappa) = T(kappa) / kappa`` (``k`` for ``kappa <= delta_0``) times
``beta^2 d_s + <d_n> n``, plus the contact penalty ``k min(d_n, 0) n`` where the faces still face
each other. The area under the envelope is ``sigma_c delta_c / 2 = G_c``.
"""

from __future__ import annotations

from . import ops

__all__ = ["envelope", "secant", "dissipation_density", "effective_opening", "traction"]


def envelope(kappa, k, sigma_c, delta_c):
    """The loading envelope ``T(kappa)`` [Pa]: ``k kappa`` up to ``delta_0 = sigma_c / k``, then the
    linear softening ``sigma_c (delta_c - kappa) / (delta_c - delta_0)``, 0 beyond ``delta_c``."""
    d0 = sigma_c / k
    soft = ops.maximum(sigma_c * (delta_c - kappa) / (delta_c - d0), 0.0)
    return ops.where(kappa <= d0, k * kappa, soft)


def secant(kappa, k, sigma_c, delta_c):
    """The secant stiffness ``S(kappa) = T(kappa) / kappa`` [Pa/m] of the unloading line to the origin
    (``k`` on the rising branch, ``kappa <= delta_0``, where ``kappa = 0`` is included)."""
    d0 = sigma_c / k
    return ops.where(kappa <= d0, k, envelope(kappa, k, sigma_c, delta_c) / kappa)


def dissipation_density(kappa, k, sigma_c, delta_c):
    """Energy dissipated per unit area at history ``kappa`` [J/m^2]: the area between the envelope
    and the unloading line, ``(min(kappa, delta_c) sigma_c - delta_0 T(kappa)) / 2`` (0 on the
    rising branch, ``G_c = sigma_c delta_c / 2`` at full separation)."""
    d0 = sigma_c / k
    D = 0.5 * (ops.minimum(kappa, delta_c) * sigma_c - d0 * envelope(kappa, k, sigma_c, delta_c))
    return ops.where(kappa <= d0, 0.0, D)


def effective_opening(d, n, beta2):
    """The effective opening ``delta = sqrt(beta^2 |d_s|^2 + <d_n>^2)`` [m] of opening ``d`` at unit
    normal ``n`` (3-vectors, components first), with its parts: returns ``delta, d_n, s0, s1, s2``
    (``d_n = d . n`` and the components of the tangential opening ``d_s = d - d_n n``)."""
    dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
    s0 = d[0] - dn * n[0]
    s1 = d[1] - dn * n[1]
    s2 = d[2] - dn * n[2]
    dnp = ops.maximum(dn, 0.0)
    return ops.sqrt(beta2 * (s0 * s0 + s1 * s1 + s2 * s2) + dnp * dnp), dn, s0, s1, s2


def traction(d, n, kappa_old, k, facing, sigma_c, delta_c, beta2, t):
    """The traction on the first face of a pair at opening ``d`` (second face minus first), into ``t``.

    Parameters
    ----------
    d, n : 3-vectors (components first)
        Opening and the first face's unit outward normal (towards the second face).
    kappa_old : scalar per point
        The largest effective opening so far [m].
    k : scalar per point
        Penalty stiffness [Pa/m]: the rising branch and the contact in compression.
    facing : bool per point
        Whether the contact penalty acts (the faces still face each other, docs/method.md §18.4).
    sigma_c, delta_c, beta2 : float
        Fracture stress [Pa], critical opening [m], squared shear factor.
    t : 3-vector, out
        The traction [Pa] on the first face (the second face gets ``-t``).

    Returns
    -------
    delta, kappa, psi, psi_contact, D : scalars per point
        The effective opening [m], the new history, the stored cohesive energy ``S delta^2 / 2`` and
        contact energy ``k min(d_n, 0)^2 / 2`` per unit area [J/m^2], and the dissipation density at
        ``kappa``.
    """
    delta, dn, s0, s1, s2 = effective_opening(d, n, beta2)
    dnp = ops.maximum(dn, 0.0)
    dnm = ops.where(facing, ops.minimum(dn, 0.0), 0.0)
    kappa = ops.maximum(kappa_old, delta)
    S = secant(kappa, k, sigma_c, delta_c)
    normal = S * dnp + k * dnm
    t[0] = S * beta2 * s0 + normal * n[0]
    t[1] = S * beta2 * s1 + normal * n[1]
    t[2] = S * beta2 * s2 + normal * n[2]
    psi = 0.5 * S * delta * delta
    psi_contact = 0.5 * k * dnm * dnm
    return delta, kappa, psi, psi_contact, dissipation_density(kappa, k, sigma_c, delta_c)
