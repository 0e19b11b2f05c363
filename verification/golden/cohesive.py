"""The cohesive-oracle golden file ``cohesive_pairs.json`` (written by ``verification/golden/generate.py``).

One input with one face pair per case of the law (docs/method.md §18): normal, shear and mixed
openings, unloading below the history, past ``delta_c``, compression (the contact penalty), a
rotated pair far from the origin whose opening varies over the face (part open, part in contact)
and a pair whose second side is subdivided into three faces. The law is the verification case
``cohesive_law_exact``'s (demo_brittle's E with the notched plate's sigma_c and G_c).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

#: the law: verification/cases/cohesive.py's LAW and SIZE (k = 2.5e9 Pa/m, delta_0 = 4e-5 m, delta_c = 2e-3 m)
LAW = {"sigma_c": 1e5, "fracture_energy": 100.0, "shear_factor": 0.7, "penalty": 10.0, "young": 5e6, "size": 0.02}
DELTA_C = 2 * LAW["fracture_energy"] / LAW["sigma_c"]
DELTA_0 = LAW["sigma_c"] * LAW["size"] / (LAW["penalty"] * LAW["young"])
#: the first face: a scalene triangle in z = 0, normal +z (the lower side's outward normal)
TRI = np.array([[0.0, 0.0, 0.0], [0.031, 0.004, 0.0], [0.009, 0.027, 0.0]])
#: a point inside TRI off its medians, to subdivide the second side without Gauss points on the cuts
#: (barycentric (0.5, 0.3, 0.2): the ratios of its cut lines are none of the Gauss points' 1, 4, 1/4)
SPLIT = np.array([0.5, 0.3, 0.2]) @ TRI


def _r(a: Any) -> list:
    return np.vectorize(lambda x: float(f"{x:.12g}"))(np.asarray(a, dtype=float)).tolist()


def _face(rest: np.ndarray, pos: np.ndarray, kappa: float | None = None) -> dict[str, Any]:
    f: dict[str, Any] = {"rest": _r(rest), "position": _r(pos)}
    if kappa is not None:
        f["kappa"] = _r([kappa] * 3)
    return f


def _rigid(d: Any, kappa: float | None = None, tri: np.ndarray = TRI, R: np.ndarray | None = None,
           shift: Any = (0.0, 0.0, 0.0)) -> dict[str, Any]:
    """The pair of ``tri``: the second side moved by ``d`` per node (a 3-vector or 3x3), rotated by ``R``."""
    R = np.eye(3) if R is None else R
    second = tri[[0, 2, 1]]                      # its own node order: normal -z
    dd = np.broadcast_to(np.asarray(d, dtype=float), (3, 3))[[0, 2, 1]]
    place = lambda p: p @ R.T + np.asarray(shift)  # noqa: E731
    return {"first": _face(place(tri), place(tri), kappa),
            "second": [_face(place(second), place(second + dd), kappa)]}


def _subdivided(d: Any, kappa: float) -> dict[str, Any]:
    """The second side cut into three faces at SPLIT (each in its own order, normal -z), opened by ``d``."""
    p0, p1, p2 = TRI
    subs = [np.array([p0, SPLIT, p1]), np.array([p1, SPLIT, p2]), np.array([p2, SPLIT, p0])]
    d = np.asarray(d, dtype=float)
    return {"first": _face(TRI, TRI, kappa), "second": [_face(s, s + d, kappa) for s in subs]}


def cases() -> dict[str, dict[str, Any]]:
    """Name -> pair (in the order of the input's ``pairs``)."""
    dc, d0, b = DELTA_C, DELTA_0, LAW["shear_factor"]
    mix = np.array([0.6, 0.3, 0.74]) / np.linalg.norm([0.6, 0.3, 0.74])
    R = np.linalg.qr(np.random.default_rng(18).standard_normal((3, 3)))[0]
    R = R * np.sign(np.linalg.det(R))
    tilt = np.array([[0, 0, -0.01 * dc], [0.2 * dc, 0.1 * dc, 0.5 * dc], [0, -0.1 * dc, 0.9 * dc]])
    return {
        "rising_branch": _rigid([0, 0, 0.5 * d0]),
        "normal_softening": _rigid([0, 0, 0.3 * dc]),
        "shear_softening": _rigid([0.5 * dc / b, 0, 0]),
        "mixed_softening": _rigid(0.6 * dc * mix),
        "unloading_below_kappa": _rigid([0, 0, 0.2 * dc], kappa=0.6 * dc),
        "past_delta_c": _rigid([0, 0, 1.3 * dc], kappa=0.5 * dc),
        "compression": _rigid([0.05 * dc, 0, -0.01 * dc], kappa=0.3 * dc),
        "rotated_far_varying": _rigid(tilt, kappa=0.2 * dc, R=R, shift=[3.0, -1.0, 2.0]),
        "second_side_subdivided": _subdivided([0.1 * dc, 0.05 * dc, 0.4 * dc], kappa=0.1 * dc),
    }


def cohesive_docs(version: str, tolerance: Any) -> dict[str, dict[str, Any]]:
    """The cohesive golden document; ``tolerance(oracle, inp, expected, rtol, reason)`` forms its tolerance."""
    from ductile.oracle.cohesive import cohesive_oracle

    c = cases()
    inp = {"comment": "pairs: " + ", ".join(c), "law": LAW, "pairs": list(c.values())}
    inp = json.loads(json.dumps(inp))
    expected = json.loads(json.dumps(_plain(cohesive_oracle(inp))))
    return {"cohesive_pairs.json": {
        "oracle": "cohesive",
        "description": "the cohesive law of crack face pairs (docs/method.md §18): " + ", ".join(c).replace("_", " ")
                       + " (one pair each, in that order)",
        "produced_by": f"verification/golden/generate.py from ductile {version} "
                       "(ductile.oracle.cohesive.cohesive_oracle: ductile.fracture.cohesive.CohesiveInterface)",
        "tolerance": tolerance("cohesive", inp, expected, 1e-12,
                               "each point is one interpolation, a cross product and a few dozen operations of the "
                               "law (~1e-15); the floors carry the rounding of coordinates far from the origin"),
        "input": inp, "expected": expected}}


def _plain(doc: Any) -> Any:
    from ductile.oracle._json import to_json

    return to_json(doc)
