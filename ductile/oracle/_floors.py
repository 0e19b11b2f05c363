"""The floor terms shared by the tolerance rules (docs/oracle-tolerance.md, "The floors"): the per-element
shape terms and the first-order floors of each element field, used by :mod:`ductile.oracle.compare` (element
and separation files) and :mod:`ductile.oracle._trace_compare` (the trace)."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

__all__ = ["FLOOR_RTOL", "EPS", "CONDITION_FACTOR"]

_PAIRS = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def _edge_max(a: np.ndarray) -> np.ndarray:
    """Largest |component| of the six edge vectors of each element ((m, 4, 3) -> (m,)): numbering-free."""
    return np.abs(a[:, _PAIRS[:, 1]] - a[:, _PAIRS[:, 0]]).max(axis=(1, 2))


#: The relative accuracy the floors assume for each term (the tolerance of a well-conditioned
#: float64 computation, as DEFAULT_RTOL); a file's own rtol may be larger (slivers), the floors are not.
FLOOR_RTOL = 1e-12
#: float64 unit roundoff
EPS = 2.0 ** -52
#: inv(Dm) is accurate to about ``CONDITION_FACTOR * eps * kappa`` relative (LAPACK's bound for a 3x3
#: inverse is a small multiple of ``n eps cond``; 10 covers it with room)
CONDITION_FACTOR = 10.0


def _shape_terms(rest: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per element ``(|B|, kappa, vol)``: the largest |entry| of the shape gradients (all four rows),
    ``kappa = 3 |Dm|_edges |B|`` (a condition number of the edge matrix, numbering-free) and the volume."""
    Dm = rest[:, 1:] - rest[:, :1]
    inv = np.linalg.inv(np.swapaxes(Dm, 1, 2))          # rows: gradients of nodes 2-4 (docs/method.md §4.2)
    B = np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1)
    b = np.abs(B).max(axis=(1, 2))
    return b, 3 * _edge_max(rest) * b, np.abs(np.linalg.det(Dm)) / 6.0


def _floor_arrays(rest: np.ndarray, pos: np.ndarray, vel: np.ndarray, F: np.ndarray, S: np.ndarray,
                  m: Mapping[str, Any], r: float, conditioning: bool = True) -> dict[str, Any]:
    """Per-element floors of :func:`ductile.oracle.compare.element_floors` ((m,) arrays); with ``conditioning`` every term that
    contains ``B`` also carries ``CONDITION_FACTOR eps kappa`` (the separation floors, whose files state
    no conditioning rtol)."""
    b, kappa, vol = _shape_terms(rest)
    lam, mu, phi, psi = (float(m.get(k, 0.0)) for k in ("lambda", "mu", "phi", "psi"))
    tF, tFd = 3 * _edge_max(pos) * b, 3 * _edge_max(vel) * b
    rB = r + (CONDITION_FACTOR * EPS * kappa if conditioning else 0.0)
    aF, aFd = rB * tF, rB * tFd
    ae = r * (3 * F ** 2 + 1) + 6 * F * aF
    an = 6 * (F * aFd + tFd * aF) + 6 * r * F * tFd
    a_s = (3 * lam + 2 * mu) * ae + (3 * phi + 2 * psi) * an + r * S
    af = 4.5 * vol * b * (aF * S + F * a_s + F * S * rB)
    A: dict[str, Any] = {"volume": 0.0, "beta": 0.0, "F": aF, "strain": ae, "strain_rate": an,
                         "plastic_strain": ae, "elastic_strain": ae}
    A.update({k: a_s for k in ("stress", "stress_tensile", "stress_compressive")})
    A.update({k: af for k in ("forces", "forces_tensile", "forces_compressive")})
    return A
