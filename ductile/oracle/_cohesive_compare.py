"""The floors and the comparison of cohesive-oracle outputs (docs/oracle-cohesive.md, "Comparing").

Every field ``k`` agrees when, entry by entry, ``|got - expected| <= rtol * S_k + atol_k[pair]`` with
``S_k = max |expected[k]|`` over the document (the rule of docs/oracle-tolerance.md) and one floor per
**pair**, from the scale of the terms that pair's fields are formed from (:func:`cohesive_floors`);
``twin`` and ``facing`` must be equal.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._fields import compare_fields

__all__ = ["POINT_FIELDS", "cohesive_floors", "compare_cohesive"]

#: the numeric per-point fields (``twin`` and ``facing`` are compared exactly)
POINT_FIELDS = ["rest_point", "weight", "twin_barycentric", "opening", "normal", "effective_opening", "kappa",
                "traction", "stored_energy_density", "contact_energy_density", "dissipation_density"]
PAIR_FIELDS = ["stored_energy", "contact_energy", "dissipation_increment"]


def _faces(pair: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    return [pair["first"], *pair["second"]]


def cohesive_floors(inp: Mapping[str, Any], r: float = 1e-12) -> dict[str, list[float]]:
    """Absolute floors per pair and field (lists, one entry per pair).

    With ``X`` the largest absolute coordinate of the pair's nodes (rest or current), ``L`` the shortest edge
    of its faces (rest or current) and ``d_max`` the largest opening of its points (ductile's oracle on
    the input): positions and openings carry ``a_x = r X`` (barycentric combinations of coordinates of
    size ``X``); a normal and barycentric coordinates ``a_n = r X / L`` (a cross product or a 2x2 solve
    of edges ``>= L``); the effective opening and ``kappa`` ``a_k = a_x + d_max a_n`` (``d . n`` moves
    with ``n``); the traction ``a_t = 4 max(1, beta^2) (k + sigma_c / (delta_c - delta_0)) a_k + T_max a_n``
    (the secant's slope in ``kappa`` is at most ``k + sigma_c / (delta_c - delta_0)``; ``T_max =
    max(sigma_c, k d_max)`` times the normal's error); the energy densities ``4 T_max a_k``; a nodal
    force ``3 w_max (a_t + T_max a_n)``; the pair's energies ``3 F w_max 4 T_max a_k`` over its ``F``
    faces. ``r`` is the accuracy assumed for each term (docs/oracle-tolerance.md's ``FLOOR_RTOL``).
    """
    law = inp["law"]
    sc, gc, beta, k = (float(law[x]) for x in ("sigma_c", "fracture_energy", "shear_factor", "penalty"))
    k = k * float(law["young"]) / float(law["size"])
    d0, dc = sc / k, 2 * gc / sc
    out: dict[str, list[float]] = {f: [] for f in [*POINT_FIELDS, "forces", *PAIR_FIELDS]}
    from .cohesive import cohesive_oracle

    for pair, ours in zip(inp["pairs"], cohesive_oracle(inp)["pairs"]):
        faces = _faces(pair)
        rest = np.array([f["rest"] for f in faces], dtype=float)
        pos = np.array([f["position"] for f in faces], dtype=float)
        X = max(float(np.abs(rest).max()), float(np.abs(pos).max()))
        L = min(float(np.linalg.norm(a - np.roll(a, 1, axis=1), axis=2).min()) for a in (rest, pos))
        dmax = max(float(np.linalg.norm(q["opening"])) for f in _faces(ours) for q in f["points"])
        a_x, a_n = r * X, r * X / max(L, 1e-300)
        a_k = a_x + dmax * a_n
        t_max = max(sc, k * dmax)
        a_t = 4 * max(1.0, beta ** 2) * (k + sc / (dc - d0)) * a_k + t_max * a_n
        c = np.cross(rest[:, 1] - rest[:, 0], rest[:, 2] - rest[:, 0])
        w_max = float(np.linalg.norm(c, axis=1).max()) / 12.0
        a_e = 4 * t_max * a_k
        for f, a in (("rest_point", a_x), ("weight", r * w_max), ("twin_barycentric", a_n), ("opening", a_x),
                     ("normal", a_n), ("effective_opening", a_k), ("kappa", a_k), ("traction", a_t),
                     ("stored_energy_density", a_e), ("contact_energy_density", a_e),
                     ("dissipation_density", a_e), ("forces", 3 * w_max * (a_t + t_max * a_n))):
            out[f].append(a)
        for f in PAIR_FIELDS:
            out[f].append(3 * len(faces) * w_max * a_e)
    return out


def _per(atol: Mapping[str, Any], k: str, counts: np.ndarray) -> Any:
    """The floor of field ``k`` repeated per entry (``counts[i]`` entries of pair ``i``)."""
    a = np.asarray(atol.get(k, 0.0), dtype=float)
    if not a.ndim:
        return float(a)
    if len(a) != len(counts):
        raise OracleInputError(f"tolerance.atol.{k}: {len(a)} floors for {len(counts)} pairs")
    return np.repeat(a, counts)


def compare_cohesive(expected: Mapping[str, Any], got: Mapping[str, Any], rtol: float,
                     atol: Mapping[str, Any]) -> tuple[list[str], float]:
    """Cohesive-oracle outputs (ACTUAL already schema-valid): the same pairs and faces, ``twin`` and
    ``facing`` equal, every numeric field under the rule; returns (problems, worst fraction)."""
    e_p, g_p = expected["pairs"], got["pairs"]
    if len(e_p) != len(g_p):
        return [f"{len(g_p)} pairs, expected {len(e_p)}"], np.inf
    for i, (a, b) in enumerate(zip(e_p, g_p)):
        if len(a["second"]) != len(b["second"]):
            return [f"pair {i}: {len(b['second'])} second faces, expected {len(a['second'])}"], np.inf
    if not e_p:
        return [], 0.0
    e_f = [f for p in e_p for f in _faces(p)]
    g_f = [f for p in g_p for f in _faces(p)]
    faces_per = np.array([len(_faces(p)) for p in e_p])
    e_pt = [q for f in e_f for q in f["points"]]
    g_pt = [q for f in g_f for q in f["points"]]
    problems: list[str] = []
    for k in ("twin", "facing"):
        diff = [i for i, (a, b) in enumerate(zip(e_pt, g_pt)) if a[k] != b[k] or type(a[k]) is not type(b[k])]
        if diff:
            problems.append(f"field '{k}' point {diff[0]}: {g_pt[diff[0]][k]}, expected {e_pt[diff[0]][k]}; "
                            f"{len(diff)} points differ")
    worst = 0.0
    blocks = [(POINT_FIELDS, e_pt, g_pt, 3 * faces_per, "point"), (["forces"], e_f, g_f, faces_per, "face"),
              (PAIR_FIELDS, e_p, g_p, np.ones(len(e_p), dtype=int), "pair")]
    for fields, e, g, counts, what in blocks:
        for k in fields:
            E = np.array([x[k] for x in e], dtype=float)
            G = np.array([x[k] for x in g], dtype=float)
            p, w = compare_fields(E, G, k, rtol, _per(atol, k, counts), what)
            problems += p
            worst = max(worst, w)
    return problems, (np.inf if problems and worst <= 1 else worst)
