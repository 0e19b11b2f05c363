"""Seeded generated cases per oracle, for ``ductile oracle conform`` (beside the golden files).

Each generator returns ``(name, input, rtol)`` triples from a numpy PCG64 stream of a fixed seed,
so a report names the same cases on every machine. The inputs cover what the golden files show one
instance of: random well-shaped elements, large rotations, degenerate world shapes (flat, collapsed,
inverted), slivers far from the origin with plastic strain; meshes under random, rigid and uniaxial
motion with velocities and plastic strain; fracture events on a structured cube mesh at random nodes
with random planes, snaps and quality bounds, half of them far from the origin.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

__all__ = ["generated_cases", "grid_mesh", "SLIVER_RTOL"]

REF = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
#: rtol of the generated slivers (aspect up to 1e4, far from the origin): beta loses log10 cond(Dm)
#: digits (docs/oracle-tolerance.md)
SLIVER_RTOL = 1e-8
#: the six tets of a cube (Kuhn), local corners i + 2j + 4k, all positively oriented
_KUHN = [[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]]


def _rot(rng: np.random.Generator) -> np.ndarray:
    q = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    return q * np.sign(np.linalg.det(q))


def _material(rng: np.random.Generator, plastic: bool = True) -> dict[str, float]:
    m = {"lambda": float(rng.uniform(1e3, 1e5)), "mu": float(rng.uniform(1e3, 1e5)),
         "phi": float(rng.uniform(0, 50)), "psi": float(rng.uniform(0, 50))}
    if plastic:
        m.update(elastic_limit=0.02, plastic_limit=0.1)
    return m


def grid_mesh(k: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit cube of ``k^3`` cells, six tets each (a conforming Kuhn triangulation)."""
    g = np.arange(k + 1)
    pts = np.array([[i, j, m] for m in g for j in g for i in g], dtype=float) / k
    idx = lambda i, j, m: i + (k + 1) * (j + (k + 1) * m)  # noqa: E731
    tets = []
    for m in range(k):
        for j in range(k):
            for i in range(k):
                c = [idx(i + a, j + b, m + d) for d in (0, 1) for b in (0, 1) for a in (0, 1)]
                tets += [[c[v] for v in t] for t in _KUHN]
    return pts, np.array(tets, dtype=np.int64)


def _element(kind: str, rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    m = 6
    rest = REF + 0.15 * rng.standard_normal((m, 4, 3))
    A = np.eye(3) + 0.2 * rng.standard_normal((m, 3, 3))
    if kind == "large_rotation":
        A = np.array([_rot(rng) @ a for a in A])
    if kind == "degenerate":             # world shapes nearly flat, collapsed or inverted
        A[:, :, 2] *= np.array([1e-9, 0.0, -1.0, 1e-6, 1e-3, -1e-9])[:, None]
    if kind == "sliver_far":
        rest = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, h]] for h in 10.0 ** -rng.uniform(2, 4, m)])
        rest = np.einsum("ab,eib->eia", _rot(rng), rest) + rng.uniform(-1e3, 1e3, 3)
    pos = np.einsum("eab,eib->eia", A, rest) + rng.standard_normal((m, 1, 3))
    ep = 0.01 * rng.standard_normal((m, 3, 3))
    els = [{"rest": rest[e].tolist(), "position": pos[e].tolist(), "velocity": rng.standard_normal((4, 3)).tolist(),
            "plastic_strain": (0.5 * (ep[e] + ep[e].T)).tolist()} for e in range(m)]
    return {"material": _material(rng), "elements": els}, SLIVER_RTOL if kind == "sliver_far" else 1e-12


def _separation(kind: str, rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    pts, tets = grid_mesh(2)
    pts = pts + (0.02 * rng.standard_normal(pts.shape) if kind != "uniaxial" else 0.0)
    x = pts @ (np.eye(3) + 0.2 * rng.standard_normal((3, 3))).T
    if kind == "rigid":
        x = pts @ _rot(rng).T + rng.standard_normal(3)
    if kind == "uniaxial":
        x = pts * [1.0, 1.0, 1.2]
    doc: dict[str, Any] = {"points": pts.tolist(), "positions": x.tolist(), "tets": tets.tolist(),
                           "material": _material(rng, plastic=kind == "plastic")}
    if kind in ("random", "plastic"):
        doc["velocities"] = (0.3 * rng.standard_normal(pts.shape)).tolist()
    if kind == "plastic":
        ep = 0.01 * rng.standard_normal((len(tets), 3, 3))
        doc["plastic_strain"] = (0.5 * (ep + np.swapaxes(ep, 1, 2))).tolist()
    return doc, 1e-12


def _fracture(i: int, rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    pts, tets = grid_mesh(3)
    pts = pts + 0.03 * rng.uniform(-1, 1, pts.shape)
    x = pts @ (np.eye(3) + 0.1 * rng.standard_normal((3, 3))).T
    if i % 2:
        pts, x = pts + [1e3, 2e2, -5e2], x @ _rot(rng).T + 1e3
    return {"points": pts.tolist(), "positions": x.tolist(), "velocities": rng.standard_normal(pts.shape).tolist(),
            "tets": tets.tolist(), "node": int(rng.integers(len(pts))), "normal": rng.standard_normal(3).tolist(),
            "snap": float(rng.choice([0.0, 0.05, 0.1, 0.3])),
            "min_quality": float(rng.choice([0.0, 0.01, 0.05]))}, 1e-12


def generated_cases(oracle: str, count: int, seed: int = 2026) -> Iterator[tuple[str, dict[str, Any], float]]:
    """``count`` seeded cases ``(name, input, rtol)`` of ``oracle`` (kinds taken in turn)."""
    rng = np.random.default_rng([seed, ("element", "separation", "fracture").index(oracle)])
    kinds = {"element": ("random", "large_rotation", "degenerate", "sliver_far"),
             "separation": ("random", "rigid", "uniaxial", "plastic"), "fracture": ("event",)}[oracle]
    for i in range(count):
        kind = kinds[i % len(kinds)]
        doc, rtol = _fracture(i, rng) if oracle == "fracture" else \
            (_element if oracle == "element" else _separation)(kind, rng)
        yield f"generated/{oracle}_{kind}_{i:02d}", doc, rtol
