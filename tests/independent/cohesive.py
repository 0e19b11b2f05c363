"""The cohesive oracle from docs/oracle-cohesive.md, point by point (scalar Python and numpy)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

GAUSS = [[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]]
LOCATE_RTOL = 1e-7


def _bary(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of p in the plane of tri (the normal equations of its two edges)."""
    e1, e2, d = tri[1] - tri[0], tri[2] - tri[0], p - tri[0]
    a, b, c = e1 @ e1, e1 @ e2, e2 @ e2
    det = a * c - b * b
    l1 = (c * (d @ e1) - b * (d @ e2)) / det
    l2 = (a * (d @ e2) - b * (d @ e1)) / det
    return np.array([1 - l1 - l2, l1, l2])


def _unit_normal(tri: np.ndarray) -> np.ndarray:
    c = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    return c / np.linalg.norm(c)


def _twin(p: np.ndarray, n: np.ndarray, others: list[np.ndarray]) -> tuple[int, np.ndarray]:
    """The face of the other side containing p: coplanar, anti-parallel, inside; best smallest coordinate."""
    best = None
    for g, tri in enumerate(others):
        ng = _unit_normal(tri)
        longest = max(np.linalg.norm(tri[i] - tri[i - 1]) for i in range(3))
        if n @ ng >= -(1 - 1e-6) or abs((p - tri[0]) @ ng) > LOCATE_RTOL * longest:
            continue
        mu = _bary(p, tri)
        if mu.min() >= -LOCATE_RTOL and (best is None or mu.min() > best[1].min()):
            best = (g, mu)
    if best is None:
        raise ValueError("a Gauss point has no twin")
    return best


class Law:
    def __init__(self, d: dict[str, Any]) -> None:
        self.sc, self.beta2 = float(d["sigma_c"]), float(d["shear_factor"]) ** 2
        self.k = float(d["penalty"]) * float(d["young"]) / float(d["size"])
        self.size = float(d["size"])
        self.dc, self.d0 = 2 * float(d["fracture_energy"]) / self.sc, self.sc / self.k

    def T(self, kap: float) -> float:
        if kap <= self.d0:
            return self.k * kap
        return max(self.sc * (self.dc - kap) / (self.dc - self.d0), 0.0)

    def S(self, kap: float) -> float:
        return self.k if kap <= self.d0 else self.T(kap) / kap

    def D(self, kap: float) -> float:
        return 0.0 if kap <= self.d0 else 0.5 * (min(kap, self.dc) * self.sc - self.d0 * self.T(kap))


def _point(law: Law, d: np.ndarray, n: np.ndarray, n_other: np.ndarray, kap_old: float) -> dict[str, Any]:
    dn = float(d @ n)
    ds = d - dn * n
    facing = bool(n @ n_other < 0 and np.linalg.norm(d) < law.size)
    delta = math.sqrt(law.beta2 * float(ds @ ds) + max(dn, 0.0) ** 2)
    kap = max(kap_old, delta)
    S = law.S(kap)
    dneg = min(dn, 0.0) if facing else 0.0
    t = S * (law.beta2 * ds + max(dn, 0.0) * n) + law.k * dneg * n
    return {"facing": facing, "effective_opening": delta, "kappa": kap, "traction": t,
            "stored_energy_density": 0.5 * S * delta * delta, "contact_energy_density": 0.5 * law.k * dneg * dneg,
            "dissipation_density": law.D(kap), "_increment": law.D(kap) - law.D(kap_old)}


def _pair(law: Law, pair: dict[str, Any]) -> dict[str, Any]:
    faces = [pair["first"], *pair["second"]]
    rest = [np.array(f["rest"], float) for f in faces]
    pos = [np.array(f["position"], float) for f in faces]
    forces = [np.zeros((3, 3)) for _ in faces]
    out_faces: list[dict[str, Any]] = []
    stored = contact = increment = 0.0
    for f in range(len(faces)):
        others = list(range(1, len(faces))) if f == 0 else [0]
        n = _unit_normal(rest[f])
        pts = []
        for j, lam in enumerate(GAUSS):
            lam = np.array(lam)
            p = lam @ rest[f]
            g_local, mu = _twin(p, n, [rest[o] for o in others])
            g = others[g_local]
            d = mu @ pos[g] - lam @ pos[f]
            w = 0.5 * np.linalg.norm(np.cross(rest[f][1] - rest[f][0], rest[f][2] - rest[f][0])) / 6
            n_now = _unit_normal(pos[f])
            q = _point(law, d, n_now, _unit_normal(pos[g]), float(faces[f].get("kappa", [0.0] * 3)[j]))
            forces[f] += w * np.outer(lam, q["traction"])
            forces[g] -= w * np.outer(mu, q["traction"])
            stored += w * q["stored_energy_density"]
            contact += w * q["contact_energy_density"]
            increment += w * q.pop("_increment")
            pts.append({"rest_point": p.tolist(), "weight": w, "twin": g_local, "twin_barycentric": mu.tolist(),
                        "opening": d.tolist(), "normal": n_now.tolist(),
                        **{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in q.items()}})
        out_faces.append({"points": pts})
    for f, o in enumerate(out_faces):
        o["forces"] = forces[f].tolist()
    return {"first": out_faces[0], "second": out_faces[1:], "stored_energy": stored, "contact_energy": contact,
            "dissipation_increment": increment}


def cohesive_oracle(doc: dict[str, Any]) -> dict[str, Any]:
    law = Law(doc["law"])
    return {"pairs": [_pair(law, p) for p in doc["pairs"]]}
