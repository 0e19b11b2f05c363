"""Fragments: connected pieces of a fractured mesh and the crack between them.

Pure functions of a :class:`~ductile.state.State` (and the incremental
:class:`~ductile.fracture.topology.Topology` where nodes are replicated):
the fragment pass that separates pieces touching only at a node or along an
edge, the fragment id of each element with per-fragment mass, volume,
centre of mass and momentum, and the crack surface between two fragments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..mesh import LOCAL_FACES, face_adjacency
from ..state import State
from .topology import Topology

__all__ = ["separate_fragments", "fragments", "separating_crack", "crack_orientation"]


def separate_fragments(state: State, topo: Topology, nodes: list[int] | np.ndarray,
                       origin: list[int] | None = None) -> list[tuple[int, list[int]]]:
    """Fragment pass: replicate nodes whose elements form several face-connected groups.

    Parameters
    ----------
    state, topo : State, Topology
        Changed in place.
    nodes : sequence of int
        Candidate nodes (those touched this step), processed in increasing order.
    origin : list of int, optional
        Node-origin table to extend for the copies.

    Returns
    -------
    list of (node, copies)
        For every replicated node, the copies made (group ``k + 1`` gets
        ``copies[k]``; the group with the lowest element id keeps the node).
    """
    out: list[tuple[int, list[int]]] = []
    tets = state.tets
    for v in sorted(set(int(u) for u in nodes)):
        if len(topo.incident[v]) < 2:
            continue
        ordered = topo.star_groups(v, tets)
        if len(ordered) < 2:
            continue
        copies = state.add_nodes(np.full(len(ordered) - 1, v)).tolist()
        topo.add_nodes(len(copies))
        if origin is not None:
            origin.extend([origin[v]] * len(copies))
        changes = []
        elems, new_tets = [], []
        for c, g in zip(copies, ordered[1:]):
            for e in g:
                old = state.tets[e].tolist()
                new = [c if u == v else u for u in old]
                changes.append((e, old, new))
                elems.append(e)
                new_tets.append(new)
        state.set_element_nodes(np.array(elems), np.array(new_tets))
        topo.update(changes)
        state.recompute_mass([v] + copies, topo.incident)
        tets = state.tets
        out.append((v, copies))
    return out


def fragments(state: State, bonds: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Connected components over shared faces (and ``bonds``) and their integral properties.

    Parameters
    ----------
    state : State
    bonds : (k, 2) int array, optional
        Further pairs of elements that hold together: with cohesive crack faces, the elements on
        the two sides of a face pair that still carries traction
        (:meth:`~ductile.fracture.model.FractureModel.cohesive_bonds`, docs/method.md §18.8).

    Returns
    -------
    dict
        ``id`` (m,) fragment id per element (numbered by lowest element),
        ``count``, and per fragment ``mass``, ``volume`` (rest),
        ``center_of_mass`` (world) and ``momentum``, integrated over the
        elements with the linear fields (equal to the lumped-mass sums once
        fragments share no node).
    """
    tets = state.tets
    m = len(tets)
    adj = face_adjacency(tets)
    e, k = np.nonzero(adj >= 0)
    a, b = e, adj[e, k]
    if bonds is not None and len(bonds):
        bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
        a, b = np.concatenate([a, bonds[:, 0]]), np.concatenate([b, bonds[:, 1]])
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    count, labels = connected_components(g, directed=False)
    vol = np.asarray(state.vol, dtype=np.float64)
    mass_e = state.density * vol
    xc = np.asarray(state.x, dtype=np.float64)[tets].mean(axis=1)
    vc = np.asarray(state.v, dtype=np.float64)[tets].mean(axis=1)
    mass = np.bincount(labels, weights=mass_e, minlength=count)
    volume = np.bincount(labels, weights=vol, minlength=count)
    com = np.stack([np.bincount(labels, weights=mass_e * xc[:, i], minlength=count) for i in range(3)], 1)
    mom = np.stack([np.bincount(labels, weights=mass_e * vc[:, i], minlength=count) for i in range(3)], 1)
    return {"id": labels.astype(np.int64), "count": int(count), "mass": mass, "volume": volume,
            "center_of_mass": com / mass[:, None], "momentum": mom}


def _boundary_by_origin(state: State, origin: np.ndarray):
    """Boundary triangles grouped by their origin-node triples.

    Returns the triangles ``(k, 3)``, their elements ``(k,)``, the group of
    each triangle ``(k,)`` and the size of each group: a crack side and its
    twin over the same origin nodes form a group of two.
    """
    tets = state.tets
    e, k = np.nonzero(face_adjacency(tets) < 0)
    tri = tets[e[:, None], LOCAL_FACES[k]]
    keys = np.sort(np.asarray(origin)[tri], axis=1)
    _, inv, cnt = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    return tri, e, inv.ravel(), cnt


def separating_crack(state: State, origin: np.ndarray, fragment_id: np.ndarray) -> np.ndarray:
    """Crack triangles whose twin belongs to another fragment (the surfaces that separate fragments)."""
    tri, e, inv, cnt = _boundary_by_origin(state, origin)
    frag = np.asarray(fragment_id)[e]
    lo = np.full(len(cnt), np.iinfo(np.int64).max)
    hi = np.full(len(cnt), -1)
    np.minimum.at(lo, inv, frag)
    np.maximum.at(hi, inv, frag)
    return tri[(cnt[inv] >= 2) & (lo[inv] != hi[inv])]


def crack_orientation(points: np.ndarray, tri: np.ndarray, axis: np.ndarray) -> dict[str, Any]:
    """Area-weighted angle [deg] between crack-face normals and ``axis``, total area (one side), centroid.

    ``tri`` lists each crack face once per side, so the area is halved.
    """
    if len(tri) == 0:
        return {"faces": 0, "area": 0.0, "angle_deg": float("nan"), "centroid": [float("nan")] * 3}
    P = np.asarray(points, dtype=float)[tri]
    cr = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    A = 0.5 * np.linalg.norm(cr, axis=1)
    n = cr / np.maximum(2 * A, 1e-300)[:, None]
    ax = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    ang = np.degrees(np.arccos(np.clip(np.abs(n @ ax), 0.0, 1.0)))
    c = (P.mean(axis=1) * A[:, None]).sum(axis=0) / A.sum()
    return {"faces": int(len(tri) // 2), "area": float(A.sum() / 2), "angle_deg": float((ang * A).sum() / A.sum()),
            "centroid": [float(v) for v in c]}
