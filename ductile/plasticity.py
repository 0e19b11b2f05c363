"""Ductile extension: per-element plastic strain (spec section 6).

After O'Brien, Bargteil & Hodgins (2002), in the papers' doubled-strain
convention. Pure, batched functions; the time loop applies
:func:`plastic_update` once per step *before* the elastic stress of that step
(project rule, as in a return mapping), and the stress then uses
``eps - eps_p`` with the updated ``eps_p``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["deviator", "frobenius", "plastic_update"]

_I3 = np.eye(3)


def deviator(t: np.ndarray) -> np.ndarray:
    """Deviatoric part ``t - tr(t)/3 I`` of a stack of 3x3 tensors."""
    return t - np.trace(t, axis1=-2, axis2=-1)[..., None, None] / 3.0 * _I3


def frobenius(t: np.ndarray) -> np.ndarray:
    """Frobenius norms of a stack of 3x3 tensors."""
    return np.sqrt(np.einsum("...ab,...ab->...", t, t))


def plastic_update(eps: np.ndarray, eps_p: np.ndarray, gamma1: float, gamma2: float) -> np.ndarray:
    """One plastic update of the ductile model (spec section 6).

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
    eps_p = np.asarray(eps_p, dtype=float)
    dev = deviator(np.asarray(eps, dtype=float) - eps_p)
    nd = frobenius(dev)
    # "not <=" rather than ">": a NaN norm counts as yielding and poisons the
    # result instead of being skipped (spec: NaN never travels silently).
    yielded = ~(nd <= gamma1)
    safe = np.where(yielded & (nd > 0), nd, 1.0)
    trial = eps_p + (np.where(yielded, (nd - gamma1) / safe, 0.0))[..., None, None] * dev
    nt = frobenius(trial)
    scale = np.where(nt > 0, np.minimum(1.0, gamma2 / np.where(nt > 0, nt, 1.0)), 1.0)
    capped = trial * scale[..., None, None]
    return np.where(yielded[..., None, None], capped, eps_p)
