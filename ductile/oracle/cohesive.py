"""The cohesive oracle: the force of face pairs at given openings, JSON in, JSON out.

``ductile oracle cohesive [FILE|-]`` calls :func:`cohesive_oracle`. For each pair of crack faces
(a face on one side and the face or faces of the other side that cover it in the rest
configuration) it builds ductile's own :class:`~ductile.fracture.cohesive.CohesiveInterface` on
exactly those faces, gives it the stated histories and reports, per Gauss point of every face
(both sides carry points, docs/method.md §18.1), the opening, normal, effective opening, new
history, traction and energy densities, and the nodal forces of every face. The law is not
restated here. The contract is ``docs/oracle-cohesive.md`` and the schemas
``ductile/schemas/cohesive_oracle_input.json`` / ``..._output.json``.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError, ParamError
from ._json import check_keys, matrix, number, require, type_name
from ._schema import load_schema, validate

__all__ = ["cohesive_oracle", "DEGENERATE_FACE_RTOL"]

#: A rest face counts as degenerate when twice its area is at most this fraction of the square of its
#: longest edge (the sine of its smallest angle, about): its normal and Gauss points would be rounding.
#: The element oracle's 1e-13 for the same reason (docs/oracle-element.md).
DEGENERATE_FACE_RTOL = 1e-13
_LAW_KEYS = ("sigma_c", "fracture_energy", "shear_factor", "penalty", "young", "size")


def _face(item: Any, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rest, position, kappa)`` of one input face, shape and range checked."""
    check_keys(item, ("rest", "position", "kappa"), where)
    rest = matrix(require(item, "rest", where), 3, 3, f"{where}.rest")
    pos = matrix(require(item, "position", where), 3, 3, f"{where}.position")
    kappa = np.zeros(3)
    if "kappa" in item:
        k = item["kappa"]
        if not isinstance(k, list) or len(k) != 3:
            raise OracleInputError(f"{where}.kappa: expected 3 numbers (one per Gauss point), got {type_name(k)}")
        kappa = np.array([number(v, f"{where}.kappa[{j}]") for j, v in enumerate(k)])
        if (kappa < 0).any():
            raise OracleInputError(f"{where}.kappa: must be >= 0 (a largest opening), got {kappa.tolist()}")
    c = np.cross(rest[1] - rest[0], rest[2] - rest[0])
    longest = max(float(np.linalg.norm(rest[i] - rest[i - 1])) for i in range(3))
    if not float(np.linalg.norm(c)) > DEGENERATE_FACE_RTOL * longest ** 2:
        raise OracleInputError(f"{where}.rest: degenerate rest triangle (twice its area {np.linalg.norm(c):.3g} "
                               f"m^2, longest edge {longest:.3g} m)")
    return rest, pos, kappa


def _law(data: Mapping[str, Any]) -> tuple[Any, float]:
    from ..fracture.cohesive import CohesiveLaw

    law = require(data, "law", "input")
    check_keys(law, _LAW_KEYS, "law")
    v = {k: number(require(law, k, "law"), f"law.{k}") for k in _LAW_KEYS}
    for k, x in v.items():
        if not x > 0:
            raise OracleInputError(f"law.{k}: must be > 0, got {x:g}")
    cl = CohesiveLaw(v["sigma_c"], v["fracture_energy"], v["shear_factor"], v["penalty"], v["young"])
    try:
        cl.check(np.array([v["size"]]))
    except ParamError as e:
        raise OracleInputError(f"law: {str(e).splitlines()[0]}") from None
    return cl, v["size"]


def _pair_interface(law: Any, size: float, faces: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
                    where: str) -> tuple[Any, np.ndarray]:
    """ductile's interface on one pair's faces (first, then the second side's), its history set;
    and the current positions. Every point must find its twin (else the faces are no pair)."""
    from ..fracture.cohesive import CohesiveInterface

    rest = np.concatenate([f[0] for f in faces])
    x = np.concatenate([f[1] for f in faces])
    ifc = CohesiveInterface(law)
    ifc.rebuild(rest, x, np.arange(3 * len(faces)).reshape(-1, 3), np.full(len(faces), size))
    ifc.set_history(np.concatenate([f[2] for f in faces]))
    lone = np.flatnonzero(ifc.twin < 0)
    if lone.size:
        f, j = divmod(int(lone[0]), 3)
        face = "first" if f == 0 else f"second[{f - 1}]"
        other = "the faces of 'second'" if f == 0 else "the first face"
        raise OracleInputError(f"{where}.{face}: its Gauss point {j} lies on no face of the other side ({other}) in "
                               "the rest configuration (coplanar, normal anti-parallel, inside): not a pair")
    wrong = np.flatnonzero((np.arange(ifc.n_points) >= 3) & (ifc.twin != 0))
    if wrong.size:   # a second face's point on another second face: normals of one side disagree
        raise OracleInputError(f"{where}.second[{int(wrong[0]) // 3 - 1}]: faces one side face each other")
    return ifc, x


def _point(p: Any, ifc: Any, rest_pts: np.ndarray, i: int, twin: int) -> dict[str, Any]:
    return {"rest_point": rest_pts[i], "weight": float(ifc.weight[i]), "twin": twin,
            "twin_barycentric": ifc.twin_bary[i], "opening": p.opening[i], "normal": p.normal[i],
            "facing": bool(p.facing[i]), "effective_opening": float(p.effective_opening[i]),
            "kappa": float(p.kappa[i]), "traction": p.traction[i], "stored_energy_density": float(p.stored[i]),
            "contact_energy_density": float(p.contact[i]), "dissipation_density": float(p.dissipation[i])}


def _pair(law: Any, size: float, item: Any, where: str) -> dict[str, Any]:
    from ..fracture.cohesive import GAUSS

    check_keys(item, ("first", "second"), where)
    second = require(item, "second", where)
    if not isinstance(second, list) or not second:
        raise OracleInputError(f"{where}.second: expected a list of one or more faces, got {type_name(second)}")
    faces = [_face(require(item, "first", where), f"{where}.first")]
    faces += [_face(f, f"{where}.second[{j}]") for j, f in enumerate(second)]
    ifc, x = _pair_interface(law, size, faces, where)
    p = ifc.point_state(x)
    r = ifc.evaluate(x, update=True)
    if not (np.isfinite(r.forces).all() and np.isfinite(p.traction).all() and np.isfinite(p.stored).all()):
        raise OracleInputError(f"{where}: the forces are not finite (positions too large for float64?)")
    rest_pts = np.einsum("jk,fkd->fjd", GAUSS, np.stack([f[0] for f in faces])).reshape(-1, 3)
    twins = np.where(np.arange(ifc.n_points) < 3, ifc.twin - 1, 0)
    out = [{"forces": r.forces[3 * f:3 * f + 3],
            "points": [_point(p, ifc, rest_pts, 3 * f + j, int(twins[3 * f + j])) for j in range(3)]}
           for f in range(len(faces))]
    return {"first": out[0], "second": out[1:], "stored_energy": r.elastic, "contact_energy": r.contact,
            "dissipation_increment": r.dissipation}


def cohesive_oracle(data: Any) -> dict[str, Any]:
    """The cohesive oracle: per face pair, the law at every Gauss point and the nodal forces.

    Parameters
    ----------
    data : dict
        ``law`` (``sigma_c``, ``fracture_energy``, ``shear_factor``, ``penalty``, ``young``, ``size``)
        and ``pairs``, each ``{"first": face, "second": [face, ...]}`` with ``face = {"rest": 3x3,
        "position": 3x3, "kappa": [3] (optional)}`` (see ``docs/oracle-cohesive.md``).

    Returns
    -------
    dict
        ``{"pairs": [{"first": {"forces", "points"}, "second": [...], "stored_energy",
        "contact_energy", "dissipation_increment"}, ...]}``.

    Raises
    ------
    OracleInputError
        Bad input, with what and where (a pair whose faces do not cover each other is bad input).
    """
    if not isinstance(data, Mapping):
        raise OracleInputError(f"input: expected a JSON object, got {type_name(data)}")
    schema = load_schema("cohesive_oracle_input")
    check_keys(data, schema["properties"], "input")
    law, size = _law(data)
    pairs = require(data, "pairs", "input")
    if not isinstance(pairs, list):
        raise OracleInputError(f"pairs: expected a list of face pairs, got {type_name(pairs)}")
    validate(data, schema)
    return {"pairs": [_pair(law, size, item, f"pairs[{i}]") for i, item in enumerate(pairs)]}
