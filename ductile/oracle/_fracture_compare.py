"""Canonical (numbering-free) comparison of two fracture-oracle outputs, in O(n log n).

1. Both documents are checked (:func:`ductile.oracle._fracture_check.check_fracture_output`);
   a malformed ACTUAL is a finding, not a crash.
2. Nodes are matched by rest and world position (within ``MATCH_RTOL`` of the largest
   coordinate; a k-d tree, so coincident and near nodes form clusters) and copy side (+1 the
   failing node, -1 its copy, 0 the others). Where a cluster holds more than one node of a
   document (coincident nodes: a pre-existing crack), the nodes are told apart through the
   connectivity: colour refinement over the elements (each round, a node's colour becomes its
   colour and the multiset of the colours of its elements), with the unambiguous nodes fixed.
   A created node whose parameter differs is still paired by its (matched) cut edge, so that the
   difference is reported as a parameter.
3. Then every field: ``points``, ``positions``, ``velocities`` to ``rtol``; elements as a multiset
   of (oriented simplex up to an even permutation, side, parent's input nodes) - this covers
   ``tets``, ``element_side`` and ``element_parent``; crack faces as a multiset of oriented
   triangles; ``node_origin`` through the matching; ``edge_nodes`` by cut edge, the parameter
   measured from the end with the lexicographically smaller rest point; the invariants.
   ``reason`` is free text and is not compared.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._fields import compare_fields
from ._fracture_check import check_fracture_output

__all__ = ["compare_fracture", "match_nodes", "MATCH_RTOL"]

#: Nodes whose rest and world positions are within this fraction of the largest expected coordinate
#: are candidates for one another (a loose key: the coordinates are compared under rtol next).
MATCH_RTOL = 1e-9
#: fixed hashing of colours (the matching must not depend on a run)
_HASH = np.random.default_rng(20021).integers(1, 2 ** 62, size=1 << 16, dtype=np.uint64)


def _hash(ids: np.ndarray) -> np.ndarray:
    """A 64-bit hash per colour id (two rounds of a table lookup: any id, no collisions of note)."""
    ids = ids.astype(np.uint64)
    with np.errstate(over="ignore"):
        return _HASH[(ids & np.uint64(0xFFFF)).astype(np.intp)] * np.uint64(0x9E3779B97F4A7C15) + \
            _HASH[((ids >> np.uint64(16)) & np.uint64(0xFFFF)).astype(np.intp)]


def row_ids(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct rows, id of each row's distinct row): ``np.unique(a, axis=0, return_inverse=True)`` by a
    lexicographic sort of the columns (an order of magnitude faster on long integer tables)."""
    a = np.asarray(a).reshape(len(a), -1)
    if not len(a):
        return a, np.zeros(0, dtype=np.int64)
    order = np.lexsort(a.T[::-1])
    srt = a[order]
    new = np.r_[True, (srt[1:] != srt[:-1]).any(axis=1)]
    ids = np.empty(len(a), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return srt[new], ids


def _clusters(xe: np.ndarray, xg: np.ndarray, tol: float) -> np.ndarray:
    """A cluster id per node of ``[xe; xg]`` (6-D rest + world): connected within ``tol`` (max norm)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    X = np.vstack([xe, xg])
    if not len(X):
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(X).query_pairs(tol, p=np.inf, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(X), len(X)))
    return connected_components(g, directed=False)[1].astype(np.int64)


def _refine(colour: np.ndarray, fixed: np.ndarray, tets: np.ndarray, rounds: int = 32) -> np.ndarray:
    """Colour refinement of the nodes of the joint element list ``tets`` (nodes of both documents)."""
    n = len(colour)
    for _ in range(rounds):
        _, eid = row_ids(np.sort(colour[tets], axis=1))
        h = np.zeros(n, dtype=np.uint64)
        with np.errstate(over="ignore"):
            np.add.at(h, tets.ravel(), np.repeat(_hash(eid.ravel()), 4))
        h[fixed] = 0
        _, new = row_ids(np.column_stack([colour, h.view(np.int64)]))
        if len(np.unique(new)) == len(np.unique(colour)):
            return colour
        colour = new
    return colour


def match_nodes(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], e_doc: Mapping[str, Any],
                g_doc: Mapping[str, Any], tol: float) -> np.ndarray:
    """For every actual node the matching expected node (-1 if none); see the module docstring."""
    ne, ng = len(E["points"]), len(G["points"])
    cl = _clusters(np.hstack([E["points"], E["positions"]]), np.hstack([G["points"], G["positions"]]), tol)
    side = np.concatenate([_copy_side(e_doc, ne), _copy_side(g_doc, ng)])
    _, colour = row_ids(np.column_stack([cl, side]))
    doc_of = np.r_[np.zeros(ne, dtype=np.int64), np.ones(ng, dtype=np.int64)]
    per = np.zeros((colour.max(initial=-1) + 1, 2), dtype=np.int64)
    np.add.at(per, (colour, doc_of), 1)
    fixed = (per[colour] == 1).all(axis=1)
    if not fixed.all():
        colour = _refine(colour, fixed, np.vstack([E["tets"], G["tets"] + ne]))
    # pair within each colour by rank (equal colours after refinement: interchangeable nodes)
    order = np.lexsort((np.arange(ne + ng), doc_of, colour))
    c_sorted, d_sorted = colour[order], doc_of[order]
    start = np.r_[0, np.flatnonzero(np.diff(c_sorted)) + 1]
    rank = np.arange(ne + ng) - np.repeat(start, np.diff(np.r_[start, ne + ng]))
    ne_in = np.zeros(colour.max(initial=-1) + 1, dtype=np.int64)
    np.add.at(ne_in, colour[:ne], 1)
    rank = np.where(d_sorted == 1, rank - ne_in[c_sorted], rank)
    key_e = {(int(c), int(r)): int(i) for c, r, i, d in zip(c_sorted, rank, order, d_sorted) if d == 0}
    match = np.full(ng, -1, dtype=np.int64)
    for c, r, i, d in zip(c_sorted, rank, order, d_sorted):
        if d == 1:
            match[i - ne] = key_e.get((int(c), int(r)), -1)
    _pair_edge_nodes(E, G, e_doc, g_doc, match)
    return match


def _pair_edge_nodes(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], e_doc: Mapping[str, Any],
                     g_doc: Mapping[str, Any], match: np.ndarray) -> None:
    """Pair created nodes left unmatched by their cut edge (their parameters may differ: reported later)."""
    used = np.zeros(len(E["points"]), dtype=bool)
    used[match[match >= 0]] = True
    by_edge = {k: q for k, (q, _) in _edge_items(E, e_doc, None).items()}
    for k, (q, _) in _edge_items(G, g_doc, match).items():
        i = by_edge.get(k, -1)
        if match[q] < 0 and i >= 0 and not used[i]:
            match[q] = i
            used[i] = True


def _copy_side(doc: Mapping[str, Any], n: int) -> np.ndarray:
    c = np.zeros(n, dtype=np.int64)
    c[int(doc["node"])] = 1
    if doc.get("copy") is not None:
        c[int(doc["copy"])] = -1
    return c


def _edge_items(A: Mapping[str, np.ndarray], doc: Mapping[str, Any],
                relabel: np.ndarray | None) -> dict[tuple[int, int], tuple[int, float]]:
    """(end, end) -> (created node, parameter), the parameter measured from the lexicographically
    smaller rest point, the ends in the expected numbering when ``relabel`` is given."""
    out = {}
    pts = A["points"]
    for it in doc["edge_nodes"]:
        a, b = (int(v) for v in it["edge"])
        s = float(it["parameter"])
        if tuple(pts[b]) < tuple(pts[a]):
            a, b, s = b, a, 1.0 - s
        if relabel is not None:
            a, b = int(relabel[a]), int(relabel[b])
        out[(a, b)] = (int(it["node"]), s)
    return out


def _oriented(s: np.ndarray) -> np.ndarray:
    """Rows of simplices up to even permutations: sorted nodes, then the parity of the sorting."""
    k = s.shape[1]
    parity = np.zeros(len(s), dtype=np.int64)
    for i in range(k):
        for j in range(i + 1, k):
            parity ^= (s[:, i] > s[:, j]).astype(np.int64)
    return np.column_stack([np.sort(s, axis=1), parity])


def _multiset_diff(name: str, e: np.ndarray, g: np.ndarray, fmt: Any) -> list[str]:
    if len(e) == 0 and len(g) == 0:
        return []
    rows, inv = row_ids(np.vstack([e, g]))
    ce = np.bincount(inv[:len(e)], minlength=len(rows))
    cg = np.bincount(inv[len(e):], minlength=len(rows))
    out = []
    missing, extra = np.flatnonzero(ce > cg), np.flatnonzero(cg > ce)
    if missing.size:
        out.append(f"{missing.size} expected {name} missing in actual, e.g. {fmt(rows[missing[0]])}")
    if extra.size:
        out.append(f"{extra.size} actual {name} not expected, e.g. {fmt(rows[extra[0]])}")
    return out


def _parent_nodes(A: Mapping[str, np.ndarray]) -> np.ndarray:
    """Per element, the 4 input nodes of its parent (the union of the input origins over the parent's
    children: a bisection keeps every vertex in one of its halves), sorted; -2 where not 4."""
    org = A["node_origin"]
    o = org[A["tets"]]
    par = np.repeat(A["element_parent"], 4)
    rows, _ = row_ids(np.column_stack([par, o.ravel()])[o.ravel() >= 0])
    out = np.full((len(A["tets"]), 4), -2, dtype=np.int64)
    groups, start, counts = np.unique(rows[:, 0], return_index=True, return_counts=True)
    ok = counts == 4
    table = np.full((A["element_parent"].max(initial=-1) + 1, 4), -2, dtype=np.int64)
    table[groups[ok]] = rows[start[ok][:, None] + np.arange(4), 1]
    if len(out):
        out = table[A["element_parent"]]
    return out


def _elements(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], match: np.ndarray) -> list[str]:
    """Elements with side and parent, crack faces: multisets in the expected numbering."""
    def rows(A: Mapping[str, np.ndarray], relabel: np.ndarray | None) -> np.ndarray:
        lab = (lambda a: relabel[a]) if relabel is not None else (lambda a: a)  # noqa: E731
        par = _parent_nodes(A)
        par = np.where(par >= 0, lab(np.maximum(par, 0)), -2)
        return np.column_stack([_oriented(lab(A["tets"])), A["element_side"], np.sort(par, axis=1)])

    fmt_t = lambda r: f"nodes {r[:4].tolist()} (expected numbering), side {r[5]}, parent nodes {r[6:].tolist()}"  # noqa: E731
    out = _multiset_diff("elements", rows(E, None), rows(G, match), fmt_t)
    out += _multiset_diff("crack faces", _oriented(E["crack_faces"]), _oriented(match[G["crack_faces"]]),
                          lambda r: f"triangle {r[:3].tolist()} (expected numbering)")
    return out


def _coords(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], match: np.ndarray,
            rtol: float) -> tuple[list[str], float]:

    problems, worst = [], 0.0
    ok = match >= 0
    for k in ("points", "positions", "velocities"):
        e = E[k][np.where(ok, match, 0)]
        g = np.where(ok[:, None], G[k], e)   # unmatched nodes are reported elsewhere
        p, r = compare_fields(e, g, k, rtol, 0.0, "node (actual numbering)")
        problems += p
        worst = max(worst, r)
    return problems, worst


def _origins(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], match: np.ndarray) -> list[str]:
    og = G["node_origin"]
    mapped = np.where(og >= 0, match[np.maximum(og, 0)], -1)
    want = E["node_origin"][match]
    bad = np.flatnonzero(mapped != want)
    if not bad.size:
        return []
    j = int(bad[0])
    return [f"field 'node_origin' actual node {j}: {int(og[j])} (expected numbering {int(mapped[j])}), expected "
            f"{int(want[j])}; {bad.size} differ"]


def _edge_params(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], e_doc: Mapping[str, Any],
                 g_doc: Mapping[str, Any], match: np.ndarray, rtol: float) -> tuple[list[str], float]:
    ee = {k: s for k, (_, s) in _edge_items(E, e_doc, None).items()}
    gg = {k: s for k, (_, s) in _edge_items(G, g_doc, match).items()}
    problems, worst = [], 0.0
    for k in sorted(set(ee) - set(gg)):
        problems.append(f"no new node on edge {list(k)} (expected numbering; expected parameter {ee[k]:.6g})")
    for k in sorted(set(gg) - set(ee)):
        problems.append(f"unexpected new node on edge {list(k)} (expected numbering, parameter {gg[k]:.6g})")
    for k in sorted(set(ee) & set(gg)):
        d = abs(ee[k] - gg[k])
        worst = max(worst, d / rtol if rtol > 0 else (0.0 if d == 0 else np.inf))
        if not d <= rtol:
            problems.append(f"new node on edge {list(k)} (expected numbering) at parameter {gg[k]:.9g}, "
                            f"expected {ee[k]:.9g}")
    return problems, worst


def _invariants(e: Mapping[str, Any], g: Mapping[str, Any], rtol: float) -> tuple[list[str], float]:
    """crack_area to rtol of (total volume)^(2/3); volumes to rtol of the total volume, masses of the
    total mass (the sides' sums have the totals' rounding)."""
    ie, ig = e["invariants"], g["invariants"]
    problems, worst = [], 0.0
    total_v, total_m = ie["volume"]["total"], ie["mass"]["total"]
    rows = [("crack_area", total_v ** (2 / 3), ie["crack_area"], ig["crack_area"])]
    rows += [(f"volume.{s}", total_v, ie["volume"][s], ig["volume"][s]) for s in ("positive", "negative", "total")]
    rows += [(f"mass.{s}", total_m, ie["mass"][s], ig["mass"][s]) for s in ("positive", "negative", "total")]
    for name, ref, a, b in rows:
        allowed = rtol * max(abs(ref), abs(a), 1e-300)
        d = abs(float(a) - float(b))
        worst = max(worst, d / allowed)
        if not d <= allowed:
            problems.append(f"invariant {name}: {b:.12g}, expected {a:.12g}")
    return problems, worst


def _unmatched(E: Mapping[str, np.ndarray], G: Mapping[str, np.ndarray], match: np.ndarray) -> list[str]:
    from scipy.spatial import cKDTree

    used = np.zeros(len(E["points"]), dtype=bool)
    used[match[match >= 0]] = True
    miss = np.flatnonzero(~used)
    problems = []
    if miss.size:
        i = int(miss[0])
        near = ""
        if len(G["points"]):
            d, k = cKDTree(G["points"]).query(E["points"][i], p=np.inf)
            near = f"; nearest actual node {int(k)} at rest {G['points'][k].tolist()} ({d:.3g} away)"
        problems.append(f"{miss.size} expected nodes have no match (first: {i} at rest "
                        f"{E['points'][i].tolist()}{near})")
    extra = np.flatnonzero(match < 0)
    if extra.size:
        problems.append(f"{extra.size} actual nodes match no expected node (first: {int(extra[0])} at rest "
                        f"{G['points'][extra[0]].tolist()})")
    return problems


def compare_fracture(expected: Mapping[str, Any], got: Mapping[str, Any], rtol: float) -> tuple[list[str], float]:
    """Canonical comparison of two fracture-oracle outputs (any node and element numbering).

    Returns (findings, largest difference as a fraction of the allowed). A malformed ``got`` is one
    finding naming its first violation; a malformed ``expected`` raises ``OracleInputError``.
    """
    try:
        E = check_fracture_output(expected)
    except OracleInputError as e:
        raise OracleInputError(f"EXPECTED is not a valid fracture output: {e}") from None
    try:
        G = check_fracture_output(got)
    except OracleInputError as e:
        return [f"ACTUAL is not a valid fracture output: {e}"], np.inf
    problems: list[str] = []
    if expected["status"] != got["status"]:
        problems.append(f"status '{got['status']}', expected '{expected['status']}'")
    scale = max(float(np.abs(E["points"]).max(initial=0)), float(np.abs(E["positions"]).max(initial=0)), 1e-300)
    match = match_nodes(E, G, expected, got, MATCH_RTOL * scale)
    p = _unmatched(E, G, match)
    problems += p
    worst = np.inf if p else 0.0
    p, r = _coords(E, G, match, rtol)
    problems += p
    worst = max(worst, r)
    if (match >= 0).all() and len(match) == len(E["points"]):
        problems += _elements(E, G, match)
        problems += _origins(E, G, match)
    p, r = _edge_params(E, G, expected, got, match, rtol)
    problems += p
    worst = max(worst, r)
    p, r = _invariants(expected, got, rtol)
    problems += p
    worst = max(worst, r)
    return problems, (np.inf if problems and worst <= 1 else worst)
