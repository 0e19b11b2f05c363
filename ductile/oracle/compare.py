"""Compare two oracle outputs under the documented tolerance rule (``ductile oracle compare``).

The rule (``docs/oracle-tolerance.md``): field ``k`` agrees when, entry by entry::

    |got - expected| <= rtol * S_k + atol_k

with ``S_k = max |expected[k]|`` over the document and ``atol_k`` an absolute
floor derived from the scale of the terms that are summed to form ``k``
(:func:`element_floors`, :func:`separation_floors`), so that a field which
vanishes to rounding (strain under rigid motion) is compared against the
rounding of its terms rather than against zero.

Fracture outputs are compared **canonically** (:func:`compare_fracture`):
nodes are matched by rest position, world position and copy side, elements and
crack faces are compared as sets of oriented simplices up to an even
permutation (rotation), so another implementation may number its nodes and
elements as it likes.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

import numpy as np

__all__ = ["ELEMENT_FIELDS", "element_floors", "separation_floors", "compare_fields", "compare_element",
           "compare_separation", "compare_fracture", "compare_documents", "default_tolerance"]

ELEMENT_FIELDS = ["volume", "beta", "F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress",
                  "stress_tensile", "stress_compressive", "forces", "forces_tensile", "forces_compressive"]
#: the tolerance of a well-conditioned float64 computation (other summation orders need room)
DEFAULT_RTOL = 1e-12


def _edge_max(a: np.ndarray) -> np.ndarray:
    """Largest |entry| of the edge vectors ``a_i - a_1`` of each element ((m, 4, 3) -> (m,))."""
    return np.abs(a[:, 1:] - a[:, :1]).max(axis=(1, 2))


#: The relative accuracy the floors assume for each term (the tolerance of a well-conditioned
#: float64 computation, as DEFAULT_RTOL); a file's own rtol may be larger (slivers), the floors are not.
FLOOR_RTOL = 1e-12
#: float64 unit roundoff
EPS = 2.0 ** -52


def element_floors(inp: Mapping[str, Any], expected: Mapping[str, Any], r: float = FLOOR_RTOL) -> dict[str, float]:
    """Absolute floors ``atol_k`` of the element oracle's fields (maxima over the file's elements).

    With ``|.|`` the largest ``|entry|``, ``Ds``, ``Dv`` the world edge vectors of
    positions and velocities, ``B`` the shape gradients, ``kappa = 3 |Dm| |B|``,
    ``r_B = r + 100 eps kappa`` (``eps = 2^-52``: ``inv(Dm)`` is accurate to
    about ``eps kappa`` relative, so every term that contains ``B`` carries
    that error), and the magnitudes ``F = |F|``, ``S = |stress|`` of the
    expected output:

    ==================  ===========================================================
    ``F``               ``a_F = r_B T_F``, ``T_F = 3 |Ds| |B|`` (terms of ``Ds inv(Dm)``)
    strains             ``a_e = r (3 F^2 + 1) + 6 F a_F`` (terms of ``F^T F - I``, plus F's error)
    ``strain_rate``     ``a_n = 6 (F a_Fd + T_Fd a_F) + 6 r F T_Fd``, ``T_Fd = 3 |Dv| |B|``, ``a_Fd = r_B T_Fd``
    stresses            ``a_s = (3 lambda + 2 mu) a_e + (3 phi + 2 psi) a_n + r S``
    forces              ``a_f = 9/2 vol |B| (a_F S + F a_s + F S r_B)``
    volume, beta        0 (they never vanish: the relative part suffices)
    ==================  ===========================================================

    Each line is the first-order error of a sum of products whose factors carry
    the errors of the lines above; ``r`` is the relative accuracy of one
    term (``FLOOR_RTOL``). A field that vanishes (strain under rigid motion) is
    so compared with the rounding of its terms instead of with zero.
    """
    els = inp["elements"]
    if not els:
        return {k: 0.0 for k in ELEMENT_FIELDS}
    rest = np.array([e["rest"] for e in els], dtype=float)
    pos = np.array([e["position"] for e in els], dtype=float)
    vel = np.array([e["velocity"] for e in els], dtype=float)
    out = expected["elements"]
    F = np.array([np.abs(np.asarray(o["F"], dtype=float)).max() for o in out])
    S = np.array([np.abs(np.asarray(o["stress"], dtype=float)).max() for o in out])
    A = _floor_arrays(rest, pos, vel, F, S, inp["material"], r)
    return {k: float(A[k].max()) if np.ndim(A[k]) else float(A[k]) for k in ELEMENT_FIELDS}


def _floor_arrays(rest: np.ndarray, pos: np.ndarray, vel: np.ndarray, F: np.ndarray, S: np.ndarray,
                  m: Mapping[str, Any], r: float) -> dict[str, Any]:
    """Per-element floors of :func:`element_floors` ((m,) arrays)."""
    Dm = rest[:, 1:] - rest[:, :1]
    b = np.abs(np.linalg.inv(Dm)).max(axis=(1, 2))     # the rows 2-4 of B are the columns of inv(Dm)
    vol = np.abs(np.linalg.det(Dm)) / 6.0
    kappa = 3 * np.abs(Dm).max(axis=(1, 2)) * b
    lam, mu, phi, psi = (float(m.get(k, 0.0)) for k in ("lambda", "mu", "phi", "psi"))
    tF, tFd = 3 * _edge_max(pos) * b, 3 * _edge_max(vel) * b
    rB = r + 100 * EPS * kappa
    aF, aFd = rB * tF, rB * tFd
    ae = r * (3 * F ** 2 + 1) + 6 * F * aF
    an = 6 * (F * aFd + tFd * aF) + 6 * r * F * tFd
    a_s = (3 * lam + 2 * mu) * ae + (3 * phi + 2 * psi) * an + r * S
    af = 4.5 * vol * b * (aF * S + F * a_s + F * S * rB)
    A: dict[str, Any] = {"volume": 0.0, "beta": 0.0, "F": aF, "strain": ae, "strain_rate": an,
                         "plastic_strain": ae, "elastic_strain": ae}
    A.update({k: a_s for k in ("stress", "stress_tensile", "stress_compressive")})
    A.update({k: af for k in ("forces", "forces_tensile", "forces_compressive")})
    return A


def separation_floors(inp: Mapping[str, Any], r: float = FLOOR_RTOL) -> dict[str, float]:
    """Absolute floors of the separation oracle's fields.

    ``zeta`` is half a sum of four terms ``m(.)`` per node, each of norm at most
    the sum over the node's elements of ``|f|``, and ``m`` changes by at most
    twice the change of its argument; so with ``a_f(e)`` the force floor of
    element ``e`` (:func:`element_floors`) and ``T = sum_e (|f+_e| + |f-_e|)``
    at the node, ``atol = max over nodes (4 sum_e a_f(e) + r T)``. The
    eigenvalues share it; the eigenvector's floor is per node (see
    :func:`compare_separation`): ``atol / gap``.
    """
    from .separation import _element_state, _parse

    material, pts, x, v, tets, eps_p = _parse(inp)
    es = _element_state(material, pts, x, v, tets, eps_p)
    fp, fm = es.forces_tensile, es.forces_compressive
    mag = np.linalg.norm(fp, axis=2) + np.linalg.norm(fm, axis=2)
    t_node = np.bincount(tets.ravel(), weights=mag.ravel(), minlength=len(pts))
    F = np.abs(es.F).max(axis=(1, 2))
    S = np.abs(es.stress).max(axis=(1, 2))
    af = _floor_arrays(pts[tets], x[tets], v[tets], F, S, inp["material"], r)["forces"]
    a_node = np.bincount(tets.ravel(), weights=np.repeat(af, 4), minlength=len(pts))
    a = float((4 * a_node + r * t_node).max(initial=0.0))
    return {"separation": a, "eigenvalues": a, "eigenvector": a}


def default_tolerance(oracle: str, inp: Mapping[str, Any] | None, expected: Mapping[str, Any] | None,
                      rtol: float = DEFAULT_RTOL) -> dict[str, Any]:
    """``{"rtol": rtol, "atol": {field: floor}}`` for an input of ``oracle`` (no floors without input)."""
    atol: dict[str, float] = {}
    if inp is not None and expected is not None and oracle == "element":
        atol = element_floors(inp, expected)
    elif inp is not None and oracle == "separation":
        atol = separation_floors(inp)
    return {"rtol": rtol, "atol": atol}


def compare_fields(expected: np.ndarray, got: np.ndarray, name: str, rtol: float, atol: float,
                   what: str = "element") -> tuple[list[str], float]:
    """Differences of one field stacked over entities; returns (problems, largest ``|diff|`` / allowed)."""
    E, G = np.asarray(expected, dtype=float), np.asarray(got, dtype=float)
    if E.shape != G.shape:
        return [f"field '{name}' has shape {G.shape}, expected {E.shape}"], np.inf
    if E.size == 0:
        return [], 0.0
    allowed = rtol * float(np.abs(E).max()) + atol
    d = np.abs(G - E).reshape(len(E), -1).max(axis=1) if E.ndim > 1 else np.abs(G - E)
    ratio = float(d.max() / allowed) if allowed > 0 else (0.0 if d.max() == 0 else np.inf)
    bad = np.flatnonzero(~(d <= allowed))
    if bad.size:
        i = int(bad[0])
        return [f"field '{name}' {what} {i}: |diff| {d[i]:.3g} > allowed {allowed:.3g} "
                f"(rtol {rtol:g} * {np.abs(E).max():.3g} + atol {atol:.3g}); {bad.size} differ"], ratio
    return [], ratio


def _stack(items: list[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([it[key] for it in items], dtype=float)


def compare_element(expected: Mapping[str, Any], got: Mapping[str, Any],
                    tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Element-oracle outputs: every field under the rule; beta's columns 1-3 and 4 separately."""
    e_els, g_els = expected["elements"], got.get("elements")
    if not isinstance(g_els, list) or len(g_els) != len(e_els):
        return [f"{len(g_els) if isinstance(g_els, list) else 'no'} elements, expected {len(e_els)}"], np.inf
    if not e_els:
        return [], 0.0
    rtol, atol = float(tolerance["rtol"]), tolerance.get("atol", {})
    problems, worst = [], 0.0
    for k in e_els[0]:
        if any(k not in g for g in g_els):
            problems.append(f"field '{k}' missing")
            continue
        E, G = _stack(e_els, k), _stack(g_els, k)
        parts = [(k, E, G)]
        if k == "beta" and E.shape == G.shape:
            parts = [("beta[:, 0:3]", E[..., :3], G[..., :3]), ("beta[:, 3]", E[..., 3], G[..., 3])]
        for name, e, g in parts:
            p, r = compare_fields(e, g, name, rtol, float(atol.get(k, 0.0)))
            problems += p
            worst = max(worst, r)
    return problems, worst


def compare_separation(expected: Mapping[str, Any], got: Mapping[str, Any],
                       tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Separation-oracle outputs: tensors and eigenvalues under the rule; the flag exactly; the
    eigenvector only where determined, with the floor divided by the eigenvalue gap (a perturbation
    of size delta turns the eigenvector by at most about delta / gap) and up to sign where its two
    largest components are within that tolerance of each other (the sign rule is then a tie)."""
    e_n, g_n = expected["nodes"], got.get("nodes")
    if not isinstance(g_n, list) or len(g_n) != len(e_n):
        return [f"{len(g_n) if isinstance(g_n, list) else 'no'} nodes, expected {len(e_n)}"], np.inf
    if not e_n:
        return [], 0.0
    rtol, atol = float(tolerance["rtol"]), tolerance.get("atol", {})
    problems, worst = [], 0.0
    for k in ("separation", "eigenvalues"):
        p, r = compare_fields(_stack(e_n, k), _stack(g_n, k), k, rtol, float(atol.get(k, 0.0)), "node")
        problems += p
        worst = max(worst, r)
    flags_e = [bool(n["direction_determined"]) for n in e_n]
    flags_g = [bool(n.get("direction_determined")) for n in g_n]
    diff = [i for i, (a, b) in enumerate(zip(flags_e, flags_g)) if a != b]
    if diff:
        problems.append(f"field 'direction_determined' node {diff[0]}: {flags_g[diff[0]]}, expected "
                        f"{flags_e[diff[0]]}; {len(diff)} nodes differ")
    lam = _stack(e_n, "eigenvalues")
    scale = float(np.abs(_stack(e_n, "separation")).max())
    vec_e, vec_g = _stack(e_n, "eigenvector"), _stack(g_n, "eigenvector")
    for i in np.flatnonzero(flags_e):
        gap = lam[i, 2] - lam[i, 1]
        tol = min(1.0, (rtol * scale + float(atol.get("eigenvector", 0.0))) / gap + rtol)
        d = float(np.abs(vec_g[i] - vec_e[i]).max())
        top = np.sort(np.abs(vec_e[i]))
        if top[2] - top[1] <= tol:
            d = min(d, float(np.abs(vec_g[i] + vec_e[i]).max()))
        worst = max(worst, d / tol)
        if not d <= tol:
            problems.append(f"field 'eigenvector' node {int(i)}: |diff| {d:.3g} > allowed {tol:.3g} "
                            f"(gap {gap:.3g})")
            break
    return problems, worst


def compare_documents(oracle: str, expected: Mapping[str, Any], got: Mapping[str, Any],
                      tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Dispatch on the oracle kind; returns (problems, largest drift as a fraction of the allowed)."""
    if oracle == "element":
        return compare_element(expected, got, tolerance)
    if oracle == "separation":
        return compare_separation(expected, got, tolerance)
    if oracle == "fracture":
        return compare_fracture(expected, got, float(tolerance["rtol"]))
    raise ValueError(f"unknown oracle kind {oracle!r}")


def guess_oracle(doc: Mapping[str, Any]) -> str:
    """The oracle kind of an output document from its keys."""
    if "elements" in doc:
        return "element"
    if "nodes" in doc:
        return "separation"
    if "tets" in doc and "points" in doc:
        return "fracture"
    raise ValueError("not an oracle output (expected 'elements', 'nodes' or a fracture output)")


# ---- fracture: canonical comparison ---------------------------------------------------------------

def _copy_side(doc: Mapping[str, Any]) -> np.ndarray:
    """Per node: +1 the failing node, -1 its copy, 0 any other node."""
    c = np.zeros(len(doc["points"]), dtype=np.int64)
    c[int(doc["node"])] = 1
    if doc.get("copy") is not None:
        c[int(doc["copy"])] = -1
    return c


def _match_nodes(e: Mapping[str, Any], g: Mapping[str, Any], tol: float) -> np.ndarray:
    """For every actual node the matching expected node (-1 if none), keyed by rest and world position
    and copy side; nodes created on the same (matched) cut edge are paired even when their parameters
    differ, so that the difference is reported as such."""
    er, gr = np.asarray(e["points"], float), np.asarray(g["points"], float)
    ex, gx = np.asarray(e["positions"], float), np.asarray(g["positions"], float)
    ce, cg = _copy_side(e), _copy_side(g)
    match = np.full(len(gr), -1, dtype=np.int64)
    used = np.zeros(len(er), dtype=bool)
    for j in range(len(gr)):
        d = np.maximum(np.abs(er - gr[j]).max(axis=1), np.abs(ex - gx[j]).max(axis=1))
        cand = np.flatnonzero((d <= tol) & (ce == cg[j]) & ~used)
        if cand.size:
            i = int(cand[np.argmin(d[cand])])
            match[j] = i
            used[i] = True
    by_edge = {_edge_key(e, it, None)[0]: int(it["node"]) for it in e.get("edge_nodes", [])}
    for it in g.get("edge_nodes", []):
        q = int(it["node"])
        i = by_edge.get(_edge_key(g, it, match)[0], -1)
        if match[q] < 0 and i >= 0 and not used[i]:
            match[q] = i
            used[i] = True
    return match


def _unmatched(e: Mapping[str, Any], g: Mapping[str, Any], match: np.ndarray) -> list[str]:
    er, gr = np.asarray(e["points"], float), np.asarray(g["points"], float)
    used = np.zeros(len(er), dtype=bool)
    used[match[match >= 0]] = True
    ce = _copy_side(e)
    problems = []
    for i in np.flatnonzero(~used):
        d = np.abs(gr - er[i]).max(axis=1)
        k = int(np.argmin(d)) if len(d) else -1
        near = f"; nearest actual node {k} at rest {gr[k].tolist()} ({d[k]:.3g} away)" if k >= 0 else ""
        problems.append(f"expected node {int(i)} at rest {er[i].tolist()} (copy side {int(ce[i])}) has no "
                        f"match{near}")
    extra = np.flatnonzero(match < 0)
    if extra.size:
        problems.append(f"{extra.size} actual nodes match no expected node (first: {int(extra[0])} at rest "
                        f"{gr[extra[0]].tolist()})")
    return problems


def _oriented(simplex: Iterable[int]) -> tuple[tuple[int, ...], int]:
    """A simplex up to even permutations: (sorted nodes, parity of the permutation that sorts it)."""
    s = list(simplex)
    parity = 0
    for i in range(len(s)):
        for j in range(i + 1, len(s)):
            parity ^= s[i] > s[j]
    return tuple(sorted(s)), parity


def _simplex_sets(doc: Mapping[str, Any], key: str, relabel: np.ndarray | None, side: bool) -> dict:
    out: dict[tuple, int] = {}
    sides = doc.get("element_side") if side else None
    for i, s in enumerate(doc[key]):
        nodes = [int(relabel[v]) if relabel is not None else int(v) for v in s]
        k = _oriented(nodes) + ((int(sides[i]),) if sides is not None else ())
        out[k] = out.get(k, 0) + 1
    return out


def _coords(e: Mapping[str, Any], g: Mapping[str, Any], match: np.ndarray, rtol: float) -> tuple[list[str], float]:
    problems, worst = [], 0.0
    ok = match >= 0
    for k in ("points", "positions", "velocities"):
        E = np.asarray(e[k], float)[np.where(ok, match, 0)]
        G = np.where(ok[:, None], np.asarray(g[k], float), E)   # unmatched nodes are reported elsewhere
        p, r = compare_fields(E, G, k, rtol, 0.0, "node (actual numbering)")
        problems += p
        worst = max(worst, r)
    return problems, worst


def _set_diff(name: str, e: dict, g: dict, fmt: Any) -> list[str]:
    out = []
    missing = [k for k in e if g.get(k, 0) < e[k]]
    extra = [k for k in g if e.get(k, 0) < g[k]]
    if missing:
        out.append(f"{len(missing)} expected {name} missing in actual, e.g. {fmt(missing[0])}")
    if extra:
        out.append(f"{len(extra)} actual {name} not expected, e.g. {fmt(extra[0])}")
    return out


def compare_fracture(expected: Mapping[str, Any], got: Mapping[str, Any], rtol: float) -> tuple[list[str], float]:
    """Canonical comparison of two fracture-oracle outputs (any node and element numbering).

    1. ``status`` equal.
    2. Nodes matched by rest position, world position (both within ``1e-9`` of
       the largest rest coordinate: a loose key, the values are compared next)
       and copy side (+1 failing node, -1 its copy, 0 other); every node must
       match exactly one; then ``points``, ``positions``, ``velocities`` of
       matched nodes under the tolerance rule.
    3. Elements as a multiset of (oriented simplex up to even permutation,
       side); crack faces as a multiset of oriented triangles up to rotation.
    4. ``edge_nodes``: the same cut edges (by matched end nodes) with the same
       parameter (measured from the end with the smaller rest position in
       lexicographic order, so that the numbering does not matter) to ``rtol``.
    5. ``invariants`` (crack area, volumes and masses per side) to ``rtol``.
    """
    problems: list[str] = []
    if expected.get("status") != got.get("status"):
        problems.append(f"status '{got.get('status')}', expected '{expected.get('status')}'")
    for k in ("points", "positions", "velocities", "tets", "crack_faces", "node", "element_side"):
        if k not in got:
            return problems + [f"field '{k}' missing"], np.inf
    scale = max(float(np.abs(np.asarray(expected["points"], float)).max()), 1e-300)
    match = _match_nodes(expected, got, 1e-9 * scale)
    p = _unmatched(expected, got, match)
    problems += p
    worst = 0.0 if not p else np.inf
    p, r = _coords(expected, got, match, rtol)
    problems += p
    worst = max(worst, r)
    if (match >= 0).all():
        fmt_t = lambda k: f"nodes {list(k[0])} (expected numbering), side {k[2]}"  # noqa: E731
        problems += _set_diff("elements", _simplex_sets(expected, "tets", None, True),
                              _simplex_sets(got, "tets", match, True), fmt_t)
        problems += _set_diff("crack faces", _simplex_sets(expected, "crack_faces", None, False),
                              _simplex_sets(got, "crack_faces", match, False),
                              lambda k: f"triangle {list(k[0])} (expected numbering)")
    p, r = _edge_nodes(expected, got, match, rtol)
    problems += p
    worst = max(worst, r)
    p, r = _invariants(expected, got, rtol)
    problems += p
    worst = max(worst, r)
    return problems, worst


def _edge_key(doc: Mapping[str, Any], item: Mapping[str, Any], relabel: np.ndarray | None) -> tuple:
    a, b = (int(v) for v in item["edge"])
    s = float(item["parameter"])
    pts = np.asarray(doc["points"], float)
    if tuple(pts[b]) < tuple(pts[a]):               # measure from the lexicographically smaller rest point
        a, b, s = b, a, 1.0 - s
    if relabel is not None:
        a, b = int(relabel[a]), int(relabel[b])          # -1: an end node that matched nothing (reported)
    return (a, b), s


def _edge_nodes(e: Mapping[str, Any], g: Mapping[str, Any], match: np.ndarray, rtol: float) -> tuple[list[str], float]:
    if "edge_nodes" not in g:
        return ["field 'edge_nodes' missing"], np.inf
    ee = dict(_edge_key(e, it, None) for it in e.get("edge_nodes", []))
    gg = dict(_edge_key(g, it, match) for it in g["edge_nodes"])
    problems, worst = [], 0.0
    for k in sorted(set(ee) - set(gg)):
        problems.append(f"no new node on edge {list(k)} (expected numbering; expected parameter {ee[k]:.6g})")
    for k in sorted(set(gg) - set(ee)):
        problems.append(f"unexpected new node on edge {list(k)} (expected numbering, parameter {gg[k]:.6g})")
    for k in sorted(set(ee) & set(gg)):
        d = abs(ee[k] - gg[k])
        worst = max(worst, d / rtol)
        if d > rtol:
            problems.append(f"new node on edge {list(k)} (expected numbering) at parameter {gg[k]:.9g}, "
                            f"expected {ee[k]:.9g}")
    return problems, worst


def _invariants(e: Mapping[str, Any], g: Mapping[str, Any], rtol: float) -> tuple[list[str], float]:
    ie, ig = e.get("invariants"), g.get("invariants")
    if ie is None:
        return [], 0.0
    if ig is None:
        return ["field 'invariants' missing"], np.inf
    problems, worst = [], 0.0
    total_v, total_m = ie["volume"]["total"], ie["mass"]["total"]
    for name, ref, a, b in [("crack_area", total_v ** (2 / 3), ie["crack_area"], ig.get("crack_area", np.nan))] + \
            [(f"volume.{s}", total_v, ie["volume"][s], ig.get("volume", {}).get(s, np.nan))
             for s in ("positive", "negative", "total")] + \
            [(f"mass.{s}", total_m, ie["mass"][s], ig.get("mass", {}).get(s, np.nan))
             for s in ("positive", "negative", "total")]:
        allowed = rtol * max(abs(ref), abs(a), 1e-300)
        d = abs(float(a) - float(b))
        worst = max(worst, d / allowed)
        if not d <= allowed:
            problems.append(f"invariant {name}: {b:.12g}, expected {a:.12g}")
    return problems, worst
