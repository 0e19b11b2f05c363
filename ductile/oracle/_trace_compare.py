"""The trace's tolerance (per-step, per-node floors) and its step-by-step, numbering-free comparison.

The rule is the one of the other oracles (``docs/oracle-tolerance.md``): per step, field ``k``, entry
``e``: ``|got - expected| <= rtol * S_k + atol_k[e]`` with ``S_k`` the largest ``|expected|`` of the
field in that step and ``atol_k[e]`` the floor of that node, from the scale of the terms summed to form
it in that step's own state (:func:`trace_tolerance`). Nodes existing before a step keep their index;
the nodes a step creates are matched to the expected ones by rest position and connectivity (colour
refinement, as the fracture comparison), so their numbering, the element order and each element's
rotation are free. :func:`compare_trace` reports the first failing step and field first.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import OracleInputError
from ._fields import compare_fields
from ._fracture_compare import MATCH_RTOL, _clusters, _multiset_diff, _oriented, _refine

__all__ = ["TRACE_RTOL", "trace_tolerance", "compare_trace", "detection_state", "replay_cases"]

#: the trace's relative tolerance: rounding differences grow through the steps (docs/oracle-tolerance.md)
TRACE_RTOL = 1e-9
#: the fields of a step compared entry by entry (per node), in the order they are reported
NODE_FIELDS = ("rest", "x", "v", "forces")


def detection_state(inp: Mapping[str, Any], steps: Sequence[Mapping[str, Any]], k: int) -> tuple[np.ndarray, ...]:
    """``(rest, x, v, tets)`` the detection of step ``steps[k]`` sees: the state after ``steps[k - 1]``, or
    the input's state before the first step (its ``start``, else rest with ``driven_velocities``)."""
    if k > 0:
        p = steps[k - 1]
        return tuple(np.asarray(p[key], dtype=float) for key in ("rest", "x", "v")) + (np.asarray(p["tets"]),)
    rest = np.asarray(inp["points"], dtype=float)
    start = inp.get("start")
    x = np.asarray(start["x"], dtype=float) if start else rest
    v = (np.asarray(start["v"], dtype=float) if start else
         np.array([inp["driven_velocities"][str(i)] for i in range(len(rest))], dtype=float))
    return rest, x, v, np.asarray(inp["initial_tets"])


def _node_floors(material: Any, mat_json: Mapping[str, Any], rest: np.ndarray, x: np.ndarray, v: np.ndarray,
                 tets: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per node: the floor of the nodal force (``sum_e a_f(e) + r sum_e |f_e|``), the floor of the separation
    eigenvalues (``4 sum_e a_f(e) + r sum_e (|f+_e| + |f-_e|)``, :func:`separation_floors`) and the gap
    ``l3 - l2`` of the separation tensor's two largest eigenvalues."""
    from .. import element as el
    from ._floors import _floor_arrays
    from .separation import _element_state

    es = _element_state(material, rest, x, v, tets, None)
    F, S = np.abs(es.F).max(axis=(1, 2)), np.abs(es.stress).max(axis=(1, 2))
    af = _floor_arrays(rest[tets], x[tets], v[tets], F, S, mat_json, r)["forces"]
    n = len(rest)
    a_node = np.bincount(tets.ravel(), weights=np.repeat(af, 4), minlength=n)

    def node_sum(f: np.ndarray) -> np.ndarray:
        return np.bincount(tets.ravel(), weights=np.abs(f).max(axis=2).ravel(), minlength=n)

    force = a_node + r * node_sum(es.forces)
    mag = np.linalg.norm(es.forces_tensile, axis=2) + np.linalg.norm(es.forces_compressive, axis=2)
    eig = 4 * a_node + r * np.bincount(tets.ravel(), weights=mag.ravel(), minlength=n)
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, tets, n)
    w = np.linalg.eigvalsh(0.5 * (zeta + np.swapaxes(zeta, 1, 2)))
    return force, eig, w[:, 2] - w[:, 1]


def trace_tolerance(inp: Mapping[str, Any], expected: Mapping[str, Any], rtol: float = TRACE_RTOL,
                    r: float | None = None) -> dict[str, Any]:
    """The tolerance of a trace: ``rtol`` and, per step, the floors of its nodes and events.

    Per step ``k`` (``docs/oracle-tolerance.md``, "The trace"), with ``r = FLOOR_RTOL`` and the element
    force floor ``a_f`` of the other oracles (:func:`ductile.oracle.compare.element_floors`, with the
    conditioning term of the separation floors):

    - ``forces`` of node ``n``: ``sum_e a_f(e) + r sum_e |f_e|`` over the elements at ``n`` in the state
      the kick's forces were evaluated at (the step's mesh, positions ``x - dt v``, velocities ``v``);
    - ``largest_eigenvalues`` of node ``n``: the separation floor ``4 sum_e a_f(e) + r sum_e (|f+| + |f-|)``
      in the state the detection saw (after the previous step);
    - ``normal`` of each fracture event: ``(rtol S + atol[node]) / (l3 - l2)``, ``S`` the step's largest
      expected eigenvalue (an eigenvector turns by about perturbation / gap); ``null`` for other events.
    """
    from ..material import Material
    from ._floors import FLOOR_RTOL

    r = FLOOR_RTOL if r is None else r
    mat_json = {k: v for k, v in inp["material"].items() if k not in ("name", "sources")}
    material = Material.from_json(mat_json)
    steps = expected["steps"]
    out = []
    for k, st in enumerate(steps):
        rest0, x0, v0, tets0 = detection_state(inp, steps, k)
        _, eig, gap = _node_floors(material, mat_json, rest0, x0, v0, tets0, r)
        rest, v, tets = (np.asarray(st[key], dtype=float) for key in ("rest", "v", "tets"))
        force, _, _ = _node_floors(material, mat_json, rest, np.asarray(st["x"]) - st["dt"] * v, v,
                                   tets.astype(np.int64), r)
        s = float(np.abs(st["largest_eigenvalues"]).max(initial=0.0))
        normal = [float((rtol * s + eig[e["node"]]) / gap[e["node"]]) if e["kind"] == "fracture" else None
                  for e in st["events"]]
        out.append({"forces": force.tolist(), "largest_eigenvalues": eig.tolist(), "normal": normal})
    return {"rtol": rtol, "atol_steps": out}


def _check_tolerance(tol: Any, n_steps: int) -> tuple[float, list[Mapping[str, Any]]]:
    if not isinstance(tol, Mapping) or "rtol" not in tol or "atol_steps" not in tol:
        raise OracleInputError("tolerance: a trace tolerance needs 'rtol' and 'atol_steps'")
    rtol = tol["rtol"]
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not (np.isfinite(rtol) and rtol >= 0):
        raise OracleInputError(f"tolerance.rtol: must be a finite number >= 0, got {rtol!r}")
    steps = tol["atol_steps"]
    if not isinstance(steps, list) or len(steps) != n_steps:
        raise OracleInputError(f"tolerance.atol_steps: expected one entry per expected step ({n_steps})")
    for i, s in enumerate(steps):
        for key in ("forces", "largest_eigenvalues", "normal"):
            a = np.asarray([np.nan if x is None else x for x in s.get(key, [])], dtype=float)
            if not (np.isfinite(a[~np.isnan(a)]).all() and (a[~np.isnan(a)] >= 0).all()):
                raise OracleInputError(f"tolerance.atol_steps[{i}].{key}: floors must be finite numbers >= 0")
    return float(rtol), steps


def _match_new(e: Mapping[str, Any], g: Mapping[str, Any], g2e: np.ndarray, n_prev: int,
               by_rest: bool = True) -> np.ndarray | None:
    """Extend ``g2e`` (actual -> expected node, known for the ``n_prev`` nodes existing before the step) to the
    step's created nodes: clusters of rest positions (``by_rest``; else one cluster, so that a created node
    placed wrongly is still paired through the connectivity and its rest position reported), then colour
    refinement over both meshes with the known nodes fixed; within a colour, nodes pair in lexicographic
    order of their world position. None when the created nodes cannot be paired."""
    n = int(e["n_nodes"])
    Re, Rg = np.asarray(e["rest"], dtype=float), np.asarray(g["rest"], dtype=float)
    tol = MATCH_RTOL * max(float(np.abs(Re).max(initial=0.0)), 1e-300)
    cl = _clusters(Re[n_prev:], Rg[n_prev:], tol) if by_rest else np.zeros(2 * (n - n_prev), dtype=np.int64)
    colour = np.concatenate([np.arange(n_prev), n_prev + cl[:n - n_prev], g2e[:n_prev], n_prev + cl[n - n_prev:]])
    fixed = np.r_[np.ones(n_prev, bool), np.zeros(n - n_prev, bool), np.ones(n_prev, bool), np.zeros(n - n_prev, bool)]
    colour = _refine(colour, fixed, np.vstack([np.asarray(e["tets"]), np.asarray(g["tets"]) + n]))
    X = np.vstack([np.asarray(e["x"], dtype=float), np.asarray(g["x"], dtype=float)])
    doc = np.r_[np.zeros(n, np.int64), np.ones(n, np.int64)]
    new = ~fixed
    idx = np.flatnonzero(new)
    order = idx[np.lexsort((X[idx, 2], X[idx, 1], X[idx, 0], doc[idx], colour[idx]))]
    out = g2e.copy() if len(g2e) >= n else np.r_[g2e, np.full(n - len(g2e), -1)]
    e_of: dict[int, int] = {}
    for c in np.unique(colour[idx]):
        mine = order[colour[order] == c]
        ei, gi = mine[doc[mine] == 0], mine[doc[mine] == 1] - n
        if len(ei) != len(gi):
            return None
        e_of.update(zip(gi.tolist(), ei.tolist()))
    for gi, ei in e_of.items():
        out[gi] = ei
    return out


def _events(e: Mapping[str, Any], g: Mapping[str, Any], g2e: np.ndarray, rtol: float, eig_floor: np.ndarray,
            normal_floor: Sequence[Any], where: str) -> tuple[list[str], float]:
    """The step's events in order: kind, node, status, copy (through the matching), elements_created
    exactly; eigenvalue and normal under the rule."""
    ee, ge = e["events"], g["events"]
    if [x["kind"] for x in ee] != [x["kind"] for x in ge]:
        return [f"{where}: field 'events': kinds {[x['kind'] for x in ge]}, expected {[x['kind'] for x in ee]}"], np.inf
    s = float(np.abs(e["largest_eigenvalues"]).max(initial=0.0))
    problems, worst = [], 0.0
    for i, (a, b) in enumerate(zip(ee, ge)):
        if a["kind"] != "fracture":
            continue
        mapped = {"node": int(g2e[b["node"]]),
                  "copy": None if b.get("copy") is None else int(g2e[b["copy"]]),
                  "status": b.get("status"), "elements_created": b.get("elements_created")}
        for key, val in mapped.items():
            if a.get(key) != val:
                problems.append(f"{where}: field 'events' event {i} '{key}': {val!r}, expected {a.get(key)!r}")
        if problems:
            return problems, np.inf
        n = a["node"]
        for key, allowed in (("eigenvalue", rtol * s + eig_floor[n]), ("normal", normal_floor[i])):
            d = float(np.abs(np.asarray(b[key], dtype=float) - np.asarray(a[key], dtype=float)).max())
            ratio = d / allowed if allowed > 0 else (0.0 if d == 0 else np.inf)
            worst = max(worst, ratio)
            if not d <= allowed:
                problems.append(f"{where}: field 'events' event {i} '{key}': |diff| {d:.3g} > allowed {allowed:.3g}")
    return problems, worst


def _shape_problem(g: Mapping[str, Any], n_prev: int) -> str:
    """What makes an actual step unpairable: table lengths, indices out of range (the schema checked types)."""
    n = g["n_nodes"]
    for key in NODE_FIELDS:
        if len(g[key]) != n:
            return f"field '{key}': {len(g[key])} rows for n_nodes = {n}"
    if len(g["tets"]) != g["n_elements"] or np.max(np.asarray(g["tets"]), initial=-1) >= n:
        return f"field 'tets': {len(g['tets'])} rows for n_elements = {g['n_elements']}, or a node index >= {n}"
    if len(g["largest_eigenvalues"]) != n_prev:
        return f"field 'largest_eigenvalues': {len(g['largest_eigenvalues'])} entries, expected {n_prev} (the nodes before the step)"
    for i, ev in enumerate(g["events"]):
        if ev["kind"] == "fracture" and not ({"node", "eigenvalue", "normal", "status"} <= set(ev)):
            return f"field 'events' event {i}: a fracture event needs node, eigenvalue, normal and status"
        if ev.get("node", 0) >= n_prev or (ev.get("copy") or 0) >= n:
            return f"field 'events' event {i}: node {ev.get('node')} or copy {ev.get('copy')} out of range"
    return ""


def _step(e: Mapping[str, Any], g: Mapping[str, Any], g2e: np.ndarray, n_prev: int, rtol: float,
          floors: Mapping[str, Any]) -> tuple[list[str], float, np.ndarray | None]:
    """One step: ``(findings, worst, extended node map)``; the map is None when the step cannot be paired."""
    where = f"step {e['step']}"
    for key in ("step", "n_nodes", "n_elements"):
        if g[key] != e[key]:
            return [f"{where}: field '{key}': {g[key]}, expected {e[key]}"], np.inf, None
    problems, worst = [], 0.0
    for key in ("t", "dt"):
        d, allowed = abs(g[key] - e[key]), rtol * abs(e[key])
        worst = max(worst, d / allowed if allowed > 0 else (0.0 if d == 0 else np.inf))
        if not d <= allowed:
            problems.append(f"{where}: field '{key}': |diff| {d:.3g} > allowed {allowed:.3g} (rtol {rtol:g})")
    bad = _shape_problem(g, n_prev)
    if bad:
        return problems + [f"{where}: {bad}"], np.inf, None
    m = _match_new(e, g, g2e, n_prev)
    m = _match_new(e, g, g2e, n_prev, by_rest=False) if m is None else m
    if m is None:
        return problems + [f"{where}: the created nodes cannot be paired with the expected ones (rest positions "
                           "and connectivity differ)"], np.inf, None
    inv = np.empty(len(m), np.int64)
    inv[m] = np.arange(len(m))                                   # expected node -> actual node
    tets = _multiset_diff("elements", _oriented(np.asarray(e["tets"])), _oriented(m[np.asarray(g["tets"])]),
                          lambda row: f"nodes {row[:4].tolist()}")
    if tets:
        return problems + [f"{where}: field 'tets': {t}" for t in tets], np.inf, None
    for key in NODE_FIELDS:
        a = floors.get(key, 0.0) if key == "forces" else 0.0
        p, w = compare_fields(np.asarray(e[key]), np.asarray(g[key], dtype=float)[inv], key, rtol, a, what="node")
        problems, worst = problems + [f"{where}: {x}" for x in p], max(worst, w)
    p, w = compare_fields(np.asarray(e["largest_eigenvalues"]), np.asarray(g["largest_eigenvalues"])[inv[:n_prev]],
                          "largest_eigenvalues", rtol, floors["largest_eigenvalues"], what="node")
    p = [f"{where}: {x}" for x in p]
    p2, w2 = _events(e, g, m, rtol, np.asarray(floors["largest_eigenvalues"]), floors["normal"], where)
    return problems + p + p2, max(worst, w, w2), m


def compare_trace(expected: Mapping[str, Any], got: Mapping[str, Any],
                  tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Compare two trace outputs step by step: ``(findings, worst)``; the findings are in step order, so
    the first names the first failing step and field.

    ACTUAL is validated against ``trace_oracle_output.json`` first. A step that cannot be paired (counts,
    created nodes, connectivity) ends the comparison: later steps have no pairing.
    """
    from ._schema import load_schema, validate

    try:
        validate(got, load_schema("trace_oracle_output"), "ACTUAL")
    except OracleInputError as err:
        return [f"ACTUAL is not a valid trace output: {err}"], np.inf
    es, gs = expected["steps"], got["steps"]
    rtol, floors = _check_tolerance(tolerance, len(es))
    if len(gs) != len(es):
        return [f"{len(gs)} steps, expected {len(es)}"], np.inf
    if not es:
        return [], 0.0
    n_prev = len(es[0]["largest_eigenvalues"])
    g2e: np.ndarray | None = np.arange(n_prev)
    problems: list[str] = []
    worst = 0.0
    for e, g, fl in zip(es, gs, floors):
        assert g2e is not None
        p, w, g2e = _step(e, g, g2e, n_prev, rtol, fl)
        problems, worst = problems + p, max(worst, w)
        if g2e is None:
            break
        n_prev = int(e["n_nodes"])
    return problems, worst


def replay_cases(inp: Mapping[str, Any], expected: Mapping[str, Any],
                 tolerance: Mapping[str, Any]) -> list[tuple[int, dict[str, Any], dict[str, Any], dict[str, Any]]]:
    """The replay of a trace: ``(k, input, expected, tolerance)`` for every step ``k`` (1-based) that starts on
    the input mesh: the input with ``steps = 1`` and, for ``k > 1``, ``start`` = the expected state after
    step ``k - 1`` (its step, time, step size, positions and velocities), so that one bad step does not fail
    the later ones. A step after an event starts on a split mesh, whose replay would need the fracture
    model's per-element initial sizes and node origins: contract 1.2 offers none (docs/oracle-conform.md)."""
    steps = expected["steps"]
    n0, tets0 = len(inp["points"]), [list(t) for t in inp["initial_tets"]]
    out = []
    for k in range(1, len(steps) + 1):
        one = {key: val for key, val in inp.items() if key != "start"}
        one["steps"] = 1
        if k > 1:
            p = steps[k - 2]
            if p["n_nodes"] != n0 or p["tets"] != tets0:
                continue
            one["start"] = {"step": p["step"], "t": p["t"], "dt": p["dt"], "x": p["x"], "v": p["v"]}
        elif "start" in inp:
            one["start"] = inp["start"]
        out.append((k, one, {"steps": [steps[k - 1]]},
                    {**tolerance, "atol_steps": [tolerance["atol_steps"][k - 1]]}))
    return out
