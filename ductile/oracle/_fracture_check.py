"""Strict checks of a fracture-oracle output before it is compared (``ductile oracle compare``).

A document is first validated against ``ductile/schemas/fracture_oracle_output.json``
(integers are integers, booleans are booleans, no ``-1`` where an index goes), then
against the statements of ``docs/oracle-fracture.md`` that tie its fields together:
every index in range, ``copy`` null or an index, ``element_side`` as its definition
says, edge nodes distinct, created nodes (``node_origin`` -1), on their edge in
``points``/``positions``/``velocities``, their edge ends input nodes, and
``invariants.crack_triangles`` the rest coordinates of ``crack_faces``. The first
violation raises :class:`ductile.errors.OracleInputError` with its JSON path.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._schema import load_schema, validate

__all__ = ["check_fracture_output", "CONSISTENCY_RTOL"]

#: Relative tolerance (of the largest coordinate of the document) of the consistency checks between
#: fields of one document (an edge node on its edge, the copy at its node, crack triangles at their
#: nodes): loose, since the values themselves are compared with EXPECTED's under the file's rtol next.
CONSISTENCY_RTOL = 1e-9


def _indices(a: np.ndarray, n: int, where: str) -> None:
    bad: np.ndarray = np.flatnonzero(~((a >= 0) & (a < n)).reshape(len(a), -1).all(axis=1)) if a.size else \
        np.zeros(0, dtype=np.int64)
    if len(bad):
        raise OracleInputError(f"{where}[{int(bad[0])}]: node index outside [0, {n})")


def _close(a: np.ndarray, b: np.ndarray, scale: float, where: str, what: str) -> None:
    d = np.abs(a - b).reshape(len(a), -1).max(axis=1) if len(a) else np.zeros(0)
    bad = np.flatnonzero(~(d <= CONSISTENCY_RTOL * scale))
    if bad.size:
        raise OracleInputError(f"{where}[{int(bad[0])}]: {what} (off by {d[bad[0]]:.3g})")


def check_fracture_output(doc: Any) -> dict[str, np.ndarray]:
    """Validate a fracture-oracle output; return its arrays (``points``, ``tets``, ...).

    Raises
    ------
    OracleInputError
        The first violation, with its JSON path (``tets[3]: node index outside [0, 42)``).
    """
    validate(doc, load_schema("fracture_oracle_output"), "input")
    A: dict[str, np.ndarray] = {k: np.asarray(doc[k], dtype=float).reshape(-1, 3)
                                for k in ("points", "positions", "velocities")}
    n = len(A["points"])
    for k in ("positions", "velocities", "node_origin"):
        if len(doc[k]) != n:
            raise OracleInputError(f"{k}: {len(doc[k])} entries, expected one per point ({n})")
    tets = np.asarray(doc["tets"], dtype=np.int64).reshape(-1, 4)
    crack = np.asarray(doc["crack_faces"], dtype=np.int64).reshape(-1, 3)
    origin = np.asarray(doc["node_origin"], dtype=np.int64)
    _indices(tets, n, "tets")
    _indices(crack, n, "crack_faces")
    _indices(origin[origin >= 0], n, "node_origin (without the -1 entries)")
    if len(np.unique(np.sort(tets, axis=1), axis=0)) != len(tets) or \
            (np.diff(np.sort(tets, axis=1), axis=1) == 0).any():
        raise OracleInputError("tets: an element repeats a node or repeats another element")
    node, copy = int(doc["node"]), doc["copy"]
    if node >= n:
        raise OracleInputError(f"node: index {node} outside [0, {n})")
    inputs = origin == np.arange(n)                  # input nodes keep their index and are their own origin
    if not inputs[node]:
        raise OracleInputError(f"node_origin[{node}]: the failing node must be its own origin")
    if (doc["status"] == "split") != (copy is not None):
        raise OracleInputError(f"copy: {copy} with status '{doc['status']}' (null exactly when not split)")
    side = _sides(A, tets, origin, node, copy, n)
    for k in ("element_side", "element_parent"):
        if len(doc[k]) != len(tets):
            raise OracleInputError(f"{k}: {len(doc[k])} entries, expected one per element ({len(tets)})")
    bad = np.flatnonzero(np.asarray(doc["element_side"]) != side)
    if bad.size:
        raise OracleInputError(f"element_side[{int(bad[0])}]: {doc['element_side'][bad[0]]}, but the element "
                               f"{'uses the node' if side[bad[0]] > 0 else 'uses the copy' if side[bad[0]] < 0 else 'uses neither'}")
    parent = np.asarray(doc["element_parent"], dtype=np.int64)
    if parent.size and (parent.max() >= len(tets) or (parent[parent] != parent).any()):
        raise OracleInputError("element_parent: every parent must be an output element that is its own parent "
                               "(input elements keep their index)")
    _check_edge_nodes(doc, A, origin, inputs)
    tri = np.asarray(doc["invariants"]["crack_triangles"], dtype=float).reshape(-1, 3, 3)
    if len(tri) != len(crack):
        raise OracleInputError(f"invariants.crack_triangles: {len(tri)} triangles, expected one per crack face "
                               f"({len(crack)})")
    _close(tri, A["points"][crack], max(float(np.abs(A["points"]).max()), 1e-300), "invariants.crack_triangles",
           "not the rest coordinates of its crack face")
    return {**A, "tets": tets, "crack_faces": crack, "node_origin": origin, "element_parent": parent,
            "element_side": side}


def _sides(A: Mapping[str, np.ndarray], tets: np.ndarray, origin: np.ndarray, node: int, copy: Any,
           n: int) -> np.ndarray:
    """The copy is a copy of the node, where it is; the element sides as element_side defines them."""
    side = np.where((tets == node).any(axis=1), 1, 0)
    if copy is not None:
        copy = int(copy)
        if copy >= n or copy == node or origin[copy] != node:
            raise OracleInputError(f"copy: {copy} is not a copy of node {node} (node_origin, range [0, {n}))")
        for k, a in A.items():
            _close(a[[copy]], a[[node]], max(float(np.abs(a).max()), 1e-300), f"{k}", f"copy {copy} not at node")
        if ((tets == node).any(axis=1) & (tets == copy).any(axis=1)).any():
            raise OracleInputError("tets: an element uses both the failing node and its copy")
        side = np.where((tets == copy).any(axis=1), -1, side)
    return side


def _check_edge_nodes(doc: Mapping[str, Any], A: Mapping[str, np.ndarray], origin: np.ndarray,
                      inputs: np.ndarray) -> None:
    items = doc["edge_nodes"]
    n = len(origin)
    q = np.array([it["node"] for it in items], dtype=np.int64)
    ab = np.array([it["edge"] for it in items], dtype=np.int64).reshape(-1, 2)
    s = np.array([it["parameter"] for it in items], dtype=float)
    _indices(q[:, None], n, "edge_nodes (node)")
    _indices(ab, n, "edge_nodes (edge)")
    if len(np.unique(q)) != len(q):
        raise OracleInputError("edge_nodes: a node is listed twice")
    created = np.flatnonzero(origin == -1)
    if not np.array_equal(np.sort(q), created):
        raise OracleInputError(f"edge_nodes: the listed nodes must be exactly those with node_origin -1 "
                               f"({len(created)} such, {len(q)} listed)")
    bad: np.ndarray = np.flatnonzero(~(inputs[ab].all(axis=1) & (ab[:, 0] != ab[:, 1]))) if len(ab) else \
        np.zeros(0, dtype=np.int64)
    if len(bad):
        raise OracleInputError(f"edge_nodes[{int(bad[0])}].edge: the ends must be two distinct input nodes")
    if len(np.unique(np.sort(ab, axis=1), axis=0)) != len(ab):
        raise OracleInputError("edge_nodes: an edge is cut twice")
    for k, a in A.items():
        want = (1 - s)[:, None] * a[ab[:, 0]] + s[:, None] * a[ab[:, 1]]
        _close(a[q], want, max(float(np.abs(a).max()), 1e-300), "edge_nodes",
               f"{k} of the node not (1 - parameter) * end 0 + parameter * end 1")
