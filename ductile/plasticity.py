"""Ductile extension: per-element plastic strain (docs/method.md §8).

After O'Brien, Bargteil & Hodgins (2002), in the papers' doubled-strain
convention. Pure, batched functions; the time loop applies
:func:`plastic_update` once per step *before* the elastic stress of that step
(project rule, as in a return mapping), and the stress then uses
``eps - eps_p`` with the updated ``eps_p``.
"""

from __future__ import annotations

import numpy as np

from .kernels import ops
from .kernels import plasticity as kp

__all__ = ["deviator", "frobenius", "plastic_update", "uniaxial_tension", "released_stretch", "plastic_summary"]

_I3 = np.eye(3)


def deviator(t: np.ndarray) -> np.ndarray:
    """Deviatoric part ``t - tr(t)/3 I`` of a stack of 3x3 tensors."""
    return t - np.trace(t, axis1=-2, axis2=-1)[..., None, None] / 3.0 * _I3


def frobenius(t: np.ndarray) -> np.ndarray:
    """Frobenius norms of a stack of 3x3 tensors."""
    return np.sqrt(np.einsum("...ab,...ab->...", t, t))


def plastic_update(eps: np.ndarray, eps_p: np.ndarray, gamma1: float, gamma2: float) -> np.ndarray:
    """One plastic update of the ductile model (docs/method.md §8.2): :func:`ductile.kernels.plasticity.plastic_update`.

    ::

        eps_e = eps - eps_p
        dev   = eps_e - tr(eps_e)/3 I
        if |dev|_F > gamma1:
            d_eps_p = (|dev| - gamma1) / |dev| * dev
            eps_p   = (eps_p + d_eps_p) * min(1, gamma2 / |eps_p + d_eps_p|)

    Parameters
    ----------
    eps : (m, 3, 3) array
        Current total strain ``F^T F - I`` (doubled convention).
    eps_p : (m, 3, 3) array
        Plastic strain before the update.
    gamma1 : float
        Elastic limit (on the doubled strain; see
        :func:`ductile.material.elastic_limit_from_yield`).
    gamma2 : float
        Plastic limit: cap on ``|eps_p|_F``.

    Returns
    -------
    (m, 3, 3) array
        The updated plastic strain (a new array). Elements that do not
        yield keep ``eps_p`` unchanged, bit for bit. ``gamma1 = gamma2 = 0``
        keeps ``eps_p = 0``: the brittle model. An element whose strain (or
        previous plastic strain) is not finite gets a non-finite plastic
        strain, never a silently kept old value, so that
        :func:`ductile.physics.check_finite` on the result names it. Any
        leading batch shape ``(..., 3, 3)`` works.
    """
    eps, eps_p = np.broadcast_arrays(np.asarray(eps, dtype=float), np.asarray(eps_p, dtype=float))
    shape = eps.shape
    e, p = eps.reshape(-1, 3, 3), eps_p.reshape(-1, 3, 3)
    out = np.empty(e.shape)
    with ops.ieee():
        kp.plastic_update(np.moveaxis(e, 0, -1), np.moveaxis(p, 0, -1), gamma1, gamma2, np.moveaxis(out, 0, -1))
    return out.reshape(shape)


def uniaxial_tension(stretch: np.ndarray | float, lam: float, mu: float, gamma1: float,
                     gamma2: float) -> tuple[np.ndarray, np.ndarray]:
    """Quasi-static closed form of a bar in uniaxial tension (monotone loading).

    The bar is stretched by ``s`` along x and free laterally:
    ``F = diag(s, t, t)``, lateral stress zero. In uniaxial loading the plastic
    strain stays ``eps_p = a N`` with ``N = diag(2, -1, -1) / sqrt(6)``.
    With ``x = s^2 - 1`` and ``u = t^2 - 1`` the lateral equilibrium
    ``lam tr(eps_e) + 2 mu (eps_e)_yy = 0`` gives
    ``u = -(lam x + 2 mu a / sqrt(6)) / (2 (lam + mu))``, and the deviator of
    the strain is ``sqrt(2/3) (x - u) N``. On the yield surface
    (``sqrt(2/3)(x - u) - a = gamma1``) these solve to

        a = sqrt(3/2) x - 3 (lam + mu) / (3 lam + 2 mu) * gamma1,

    clipped to ``[0, gamma2]`` (elastic below, cap above). ``a = 0`` exactly
    at the uniaxial second Piola-Kirchhoff stress ``S_xx = sigma_y`` of
    :func:`ductile.material.elastic_limit_from_yield`.

    Parameters
    ----------
    stretch : float or array
        Axial stretch ``s`` (peak of a monotone loading).
    lam, mu : float
        Lame constants.
    gamma1, gamma2 : float
        Elastic and plastic limit.

    Returns
    -------
    lateral : array
        Lateral stretch ``t``.
    a : array
        Plastic strain amplitude: ``eps_p = a N``. Released, the bar is
        stress-free at the axial stretch ``sqrt(1 + 2 a / sqrt(6))``
        (see :func:`released_stretch`).
    """
    x = np.asarray(stretch, dtype=float) ** 2 - 1.0
    a = np.clip(np.sqrt(1.5) * x - 3.0 * (lam + mu) / (3.0 * lam + 2.0 * mu) * gamma1, 0.0, gamma2)
    u = -(lam * x + 2.0 * mu * a / np.sqrt(6.0)) / (2.0 * (lam + mu))
    return np.sqrt(1.0 + u), a


def released_stretch(a: np.ndarray | float) -> np.ndarray:
    """Axial stretch of the stress-free state ``F^T F = I + a N`` (uniaxial plastic strain ``a N``)."""
    return np.sqrt(1.0 + 2.0 * np.asarray(a, dtype=float) / np.sqrt(6.0))


def plastic_summary(eps_p: np.ndarray, vol: np.ndarray, gamma2: float) -> dict:
    """Numbers that describe a plastic state, for ``summary.json``.

    Parameters
    ----------
    eps_p : (m, 3, 3) array
        Plastic strain per element.
    vol : (m,) array
        Rest volumes (weights of the mean).
    gamma2 : float
        Plastic limit (an element counts as capped at ``|eps_p| >= gamma2 (1 - 1e-12)``).

    Returns
    -------
    dict
        ``elements``, ``yielded_elements`` (``eps_p != 0``), ``capped_elements``,
        ``max_norm`` and volume-weighted ``mean_norm`` of ``|eps_p|_F``,
        ``max_abs_trace`` (0 to rounding: the update is deviatoric), and
        ``max_element`` (index of the largest ``|eps_p|``, or None).
    """
    eps_p = np.asarray(eps_p, dtype=float)
    vol = np.asarray(vol, dtype=float)
    n = frobenius(eps_p)
    m = len(n)
    return {
        "elements": int(m),
        "yielded_elements": int(np.count_nonzero(np.any(eps_p != 0, axis=(1, 2)))) if m else 0,
        "capped_elements": int(np.count_nonzero(n >= gamma2 * (1 - 1e-12))) if (m and gamma2 > 0) else 0,
        "max_norm": float(n.max()) if m else 0.0,
        "mean_norm": float(np.sum(n * vol) / np.sum(vol)) if m and np.sum(vol) > 0 else 0.0,
        "max_abs_trace": float(np.abs(np.trace(eps_p, axis1=1, axis2=2)).max()) if m else 0.0,
        "max_element": int(np.argmax(n)) if m else None,
    }
