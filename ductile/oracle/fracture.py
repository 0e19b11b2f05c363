from __future__ import annotations

import warnings
from typing import Any, Mapping

import numpy as np

from .. import element as el
from ..errors import OracleInputError
from ..mesh import MeshError, TetMesh
from ..fracture.remesh import DEFAULT_SNAP, split_node
from ..state import State
from ..fracture.topology import Topology
from ._json import _shape_of, check_keys, index_matrix, number, point_rows, require, type_name
from ._schema import load_schema, validate

__all__ = ["fracture_oracle", "OracleInputError"]


def _index(v: Any, n: int, key: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise OracleInputError(f"{key}: expected an integer index, got {type_name(v)}")
    f = number(v, key)
    if not f.is_integer():
        raise OracleInputError(f"{key}: expected an integer index, got {v!r}")
    if not 0 <= f < n:
        raise OracleInputError(f"{key}: index {v!r} is outside [0, {n})")
    return int(f)


def _parse(data: Any) -> dict[str, Any]:
    """Parse ``data`` with the shared checks (shape messages, index ranges), then check it against
    the input schema, so that nothing accepted violates the schema."""
    if not isinstance(data, Mapping):
        raise OracleInputError(f"input: expected a JSON object, got {type_name(data)}")
    check_keys(data, load_schema("fracture_oracle_input")["properties"], "input")
    for key in ("points", "tets", "node", "normal"):
        require(data, key, "input")
    pts = point_rows(data, "points")
    n = len(pts)
    x = point_rows(data, "positions", n) if "positions" in data else pts.copy()
    v = point_rows(data, "velocities", n) if "velocities" in data else np.zeros_like(pts)
    tets = index_matrix(data["tets"], 4, n, "tets")
    node = _index(data["node"], n, "node")
    nrm = data["normal"]
    if not (isinstance(nrm, list) and len(nrm) == 3):
        raise OracleInputError(f"normal: expected 3 numbers, got {_shape_of(nrm)}")
    nrm = np.array([number(c, f"normal[{i}]") for i, c in enumerate(nrm)])
    if not np.any(nrm != 0):
        raise OracleInputError("normal: must not be the zero vector")
    opt = {key: number(data[key], key) if key in data else default
           for key, default in (("snap", DEFAULT_SNAP), ("min_quality", 0.0), ("density", 1.0))}
    validate(data, load_schema("fracture_oracle_input"))
    return {"points": pts, "positions": x, "velocities": v, "tets": tets, "node": node, "normal": nrm, **opt}


def fracture_oracle(  # noqa: C901  (one flat check per input key, in the schema's order)
        data: dict) -> dict:
    """Perform one fracture event described by a JSON-like dict.

    Parameters
    ----------
    data : dict
        ``points`` (n x 3 rest coordinates), ``positions`` (n x 3, optional,
        default = points), ``velocities`` (n x 3, optional, default 0),
        ``tets`` (m x 4 node indices), ``node`` (failing node index),
        ``normal`` (3-vector, world space), ``snap`` (optional, in
        ``[0, 0.5)``, default 0.1), ``min_quality`` (optional extension,
        default 0: only positive volume is enforced).

    Returns
    -------
    dict
        ``points``, ``positions``, ``velocities``, ``tets``, ``node_origin``
        (input node each output node copies, -1 for nodes created on edges),
        ``crack_faces`` (triangles on the crack, once for each side, outward
        for their element), ``status`` (``"split"`` or ``"unchanged"``) and
        ``reason``.

    Raises
    ------
    OracleInputError
        Invalid input (message: what and where).
    """
    p = _parse(data)
    pts, node = p["points"], p["node"]
    n = len(pts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            mesh = TetMesh(pts, p["tets"])
        except MeshError as e:
            raise OracleInputError(f"tets: {e}") from None
    if not np.any(mesh.tets == node):
        raise OracleInputError(f"node: {node} belongs to no element")
    state = State(mesh, p["density"], x=p["positions"], v=p["velocities"])
    m0 = state.n_elements
    # every element remembers the input element it comes from (children inherit element fields)
    state.set_element_field("parent", np.arange(m0, dtype=np.float64))
    topo = Topology(state.tets, state.n_nodes)
    try:
        ev = split_node(state, topo, node, p["normal"], p["snap"], p["min_quality"])
    except ValueError as e:
        raise OracleInputError(f"positions: {e}") from None
    split = ev.status == "split"
    copy = int(ev.copy) if ev.copy is not None else None
    origin = list(range(n)) + ([-1] * len(ev.new_nodes) + [node] if split else [])
    tets = state.tets
    return {
        "points": state.rest.tolist(),
        "positions": np.asarray(state.x, dtype=np.float64).tolist(),
        "velocities": np.asarray(state.v, dtype=np.float64).tolist(),
        "tets": tets.tolist(),
        "node_origin": origin,
        "crack_faces": ev.crack_faces.tolist(),
        "status": "split" if split else "unchanged",
        "reason": ev.reason,
        "node": node,
        "copy": copy,
        "edge_nodes": _edge_nodes(ev),
        "element_parent": state.element_field("parent").astype(np.int64).tolist(),
        "element_side": _element_side(tets, node, copy).tolist(),
        "invariants": _invariants(state, ev.crack_faces, node, copy),
    }


def _edge_nodes(ev: Any) -> list[dict[str, Any]]:
    """Each node created on a cut edge: its index, the edge's input nodes (lower first) and parameter."""
    return [{"node": int(q), "edge": [int(a), int(b)], "parameter": float(s)}
            for q, a, b, s in zip(ev.new_nodes, ev.edge_a, ev.edge_b, ev.edge_s)]


def _element_side(tets: np.ndarray, node: int, copy: int | None) -> np.ndarray:
    """+1 for elements that use the failing node, -1 for those that use its copy, 0 for the others."""
    side = np.where((tets == node).any(axis=1), 1, 0)
    if copy is not None:
        side = np.where((tets == copy).any(axis=1), -1, side)
    return side


def _invariants(state: State, crack: np.ndarray, node: int, copy: int | None) -> dict[str, Any]:
    """Numbering-free summary: crack triangles as rest coordinates, crack area, volume and mass per side."""
    rest = np.asarray(state.rest, dtype=np.float64)
    tri = rest[crack] if len(crack) else np.zeros((0, 3, 3))
    area = np.linalg.norm(el.triangle_area_vectors(tri), axis=1)
    side = _element_side(state.tets, node, copy)
    vol = np.asarray(state.vol, dtype=np.float64)
    mass = np.asarray(state.mass, dtype=np.float64)
    return {
        "crack_triangles": tri.tolist(),
        "crack_area": float(area.sum() / 2.0),
        "volume": {"positive": float(vol[side > 0].sum()), "negative": float(vol[side < 0].sum()),
                   "total": float(vol.sum())},
        "mass": {"positive": float(mass[node]), "negative": float(mass[copy]) if copy is not None else 0.0,
                 "total": float(mass.sum())},
    }
