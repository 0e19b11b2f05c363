"""Compare two oracle outputs under the documented tolerance rule (``ductile oracle compare``).

The rule (``docs/oracle-tolerance.md``): field ``k`` agrees when, entry by entry::

    |got - expected| <= rtol * S_k + atol_k

with ``S_k = max |expected[k]|`` over the document and ``atol_k`` an absolute
floor **per element or node**, derived from the scale of the terms that are summed
to form ``k`` in that element or node (:func:`element_floors`,
:func:`separation_floors`), so that a field which vanishes to rounding (strain
under rigid motion) is compared against the rounding of its terms rather than
against zero; the loss of accuracy of an ill-conditioned element is in the stated
rtol (:func:`element_rtol`, :func:`shape_rtol`). ACTUAL is validated against the
output schema first: a malformed document is a finding.

Fracture outputs are compared **canonically** (:func:`compare_fracture`):
nodes are matched by rest position, world position and copy side, elements and
crack faces are compared as sets of oriented simplices up to an even
permutation (rotation), so another implementation may number its nodes and
elements as it likes.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._fields import compare_fields
from ._floors import CONDITION_FACTOR, EPS, FLOOR_RTOL, _edge_max, _floor_arrays, _shape_terms  # noqa: F401

__all__ = ["ELEMENT_FIELDS", "element_floors", "separation_floors", "compare_fields", "compare_element",
           "compare_separation", "compare_fracture", "compare_documents", "default_tolerance", "check_tolerance",
           "element_rtol", "shape_rtol", "star_face_areas"]

ELEMENT_FIELDS = ["volume", "beta", "F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress",
                  "stress_tensile", "stress_compressive", "forces", "forces_tensile", "forces_compressive"]
#: the tolerance of a well-conditioned float64 computation (other summation orders need room)
DEFAULT_RTOL = 1e-12


def element_rtol(inp: Mapping[str, Any], expected: Mapping[str, Any], floor: float = DEFAULT_RTOL) -> float:
    """The relative tolerance the element fields need: ``max(floor, max_e CONDITION_FACTOR eps kappa_e
    T_F(e) / |F_e|)``, two significant digits, rounded up.

    ``F = Ds inv(Dm)`` sums terms of size ``T_F = 3 |Ds| |B|``; ``inv(Dm)`` is accurate to about
    ``eps kappa`` relative, so ``F`` (and every field computed from it: strains, stresses, forces) to
    about ``eps kappa T_F / |F|`` relative. That is ~1e-14 for a well-shaped element and 1e-6 for the
    1e4 sliver (whose ``F`` sums terms 3e4 times its size): a file's stated rtol is what decides, its
    floors carry only the rounding of the terms. Elements with ``F = 0`` (collapsed) are skipped: their
    ``F`` is exact.
    """
    els = inp["elements"]
    if not els:
        return floor
    rest = np.array([e["rest"] for e in els], dtype=float)
    pos = np.array([e["position"] for e in els], dtype=float)
    F = np.array([np.abs(np.asarray(o["F"], dtype=float)).max() for o in expected["elements"]])
    b, kappa, _ = _shape_terms(rest)
    tF = 3 * _edge_max(pos) * b
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(F > 0, CONDITION_FACTOR * EPS * kappa * tF / np.where(F > 0, F, 1.0), 0.0)
    return _round_up(max(floor, float(r.max(initial=0.0))))


def shape_rtol(inp: Mapping[str, Any], floor: float = DEFAULT_RTOL) -> float:
    """The relative tolerance of ``volume`` and ``beta``, which come from ``Dm`` and ``inv(Dm)`` directly
    (no cancellation against the positions): ``max(floor, CONDITION_FACTOR eps max_e kappa_e)``. A beta
    from a direct inverse of the 4x4 matrix ``[[m1..m4], [1 1 1 1]]`` loses the distance from the origin
    in edge lengths on top (``element_sliver_far.json``: 7e4), which this keeps visible."""
    els = inp["elements"]
    if not els:
        return floor
    _, kappa, _ = _shape_terms(np.array([e["rest"] for e in els], dtype=float))
    return _round_up(max(floor, CONDITION_FACTOR * EPS * float(kappa.max())))


def _round_up(x: float) -> float:
    """``x`` to two significant digits, rounded up (a stated tolerance is never below what it covers)."""
    if x <= 0 or not np.isfinite(x):
        return x
    e = int(np.floor(np.log10(x)))
    return float(np.ceil(round(x / 10.0 ** (e - 1), 9)) * 10.0 ** (e - 1))


def element_floors(inp: Mapping[str, Any], expected: Mapping[str, Any], r: float = FLOOR_RTOL) -> dict[str, Any]:
    """Absolute floors ``atol_k`` of the element oracle's fields, one per element (lists).

    With ``|.|`` the largest ``|entry|``, ``Ds``, ``Dv`` the world edge vectors of
    positions and velocities (all six edges), ``B`` the shape gradients (all four rows) and the
    magnitudes ``F = |F|``, ``S = |stress|`` of the expected output, per element:

    ==================  ===========================================================
    ``F``               ``a_F = r T_F``, ``T_F = 3 |Ds| |B|`` (terms of ``Ds inv(Dm)``)
    strains             ``a_e = r (3 F^2 + 1) + 6 F a_F`` (terms of ``F^T F - I``, plus F's error)
    ``strain_rate``     ``a_n = 6 (F a_Fd + T_Fd a_F) + 6 r F T_Fd``, ``T_Fd = 3 |Dv| |B|``, ``a_Fd = r T_Fd``
    stresses            ``a_s = (3 lambda + 2 mu) a_e + (3 phi + 2 psi) a_n + r S``
    forces              ``a_f = 9/2 vol |B| (a_F S + F a_s + F S r)``
    volume, beta        0 (they never vanish: the relative part suffices)
    ==================  ===========================================================

    Each line is the first-order error of a sum of products whose factors carry
    the errors of the lines above; ``r`` is the relative accuracy of one
    term (``FLOOR_RTOL``). A field that vanishes (strain under rigid motion) is
    so compared with the rounding of its terms instead of with zero. The loss
    of accuracy of an ill-conditioned ``Dm`` is not in the floors but in the
    file's rtol (:func:`element_rtol`), so that the stated rtol is what decides.
    """
    els = inp["elements"]
    if not els:
        return {k: [] for k in ELEMENT_FIELDS}
    rest = np.array([e["rest"] for e in els], dtype=float)
    pos = np.array([e["position"] for e in els], dtype=float)
    vel = np.array([e["velocity"] for e in els], dtype=float)
    out = expected["elements"]
    F = np.array([np.abs(np.asarray(o["F"], dtype=float)).max() for o in out])
    S = np.array([np.abs(np.asarray(o["stress"], dtype=float)).max() for o in out])
    A = _floor_arrays(rest, pos, vel, F, S, inp["material"], r, conditioning=False)
    return {k: (np.broadcast_to(A[k], (len(els),)).astype(float).tolist()) for k in ELEMENT_FIELDS}


def separation_floors(inp: Mapping[str, Any], r: float = FLOOR_RTOL) -> dict[str, Any]:
    """Absolute floors of the separation oracle's fields, one per node (lists).

    ``zeta`` is half a sum of four terms ``m(.)`` per node, each of norm at most
    the sum over the node's elements of ``|f|``, and ``m`` changes by at most
    twice the change of its argument; so with ``a_f(e)`` the force floor of
    element ``e`` (:func:`element_floors`, with the conditioning term) and
    ``T = sum_e (|f+_e| + |f-_e|)`` at the node, ``atol = 4 sum_e a_f(e) + r T``
    at that node. The eigenvalues share it; the eigenvector's is divided by the
    node's gap in :func:`compare_separation`; ``a_proj`` (criterion "stress")
    has ``1/2 sum_e |a_e|`` (:func:`star_face_areas`).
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
    a = (4 * a_node + r * t_node).tolist()
    out: dict[str, Any] = {"separation": a, "eigenvalues": a, "eigenvector": a}
    if inp.get("criterion") == "stress":
        out["a_proj"] = star_face_areas(x, tets, len(pts)).tolist()
    if float(inp.get("averaging_radius", 0.0)) > 0:
        out.update(averaged_floors(pts, tets, es, float(inp["averaging_radius"]), r))
    return out


def averaged_floors(pts: np.ndarray, tets: np.ndarray, es: Any, radius: float, r: float = FLOOR_RTOL) -> dict[str, Any]:
    """Floors of ``averaged_stress`` and ``averaged_stress_measure`` per node (``averaging_radius > 0``).

    An element's Cauchy stress ``F S F^T / J`` sums 9 products per entry, each at most
    ``c_e = |F|^2 |S| / |J|`` (largest absolute entries); the average sums them with weights ``W`` (rows summing
    to 1): ``atol = 2 r W (9 c_e)`` at the node (twice: the stress's own rounding and the weights'). The
    largest eigenvalue of a symmetric tensor moves by at most the spectral norm of its change, at most
    3 times its largest entry: its floor is 3 times the tensor's.
    """
    from .. import element as el
    from ..fracture.averaging import averaging_operator

    _, vol = el.shape_gradients(pts[tets])
    F = np.abs(es.F).max(axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        c = F ** 2 * np.abs(es.stress).max(axis=(1, 2)) / np.abs(np.linalg.det(es.F))
    a = 2 * r * np.asarray(averaging_operator(pts, tets, vol, radius) @ (9 * c))
    return {"averaged_stress": a.tolist(), "averaged_stress_measure": (3 * a).tolist()}


def star_face_areas(x: np.ndarray, tets: np.ndarray, n: int) -> np.ndarray:
    """Per node ``1/2 sum_e |a_e|`` over its elements, ``a_e`` the world area vector of the face opposite
    the node: ``a_proj = 1/2 sum_e |a_e . n|`` moves by at most this times ``|dn|`` (the floor of ``a_proj``
    per unit of eigenvector error)."""
    opp = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    f = x[tets[:, opp]]                                        # (m, 4, 3 nodes, 3)
    area = 0.5 * np.linalg.norm(np.cross(f[:, :, 1] - f[:, :, 0], f[:, :, 2] - f[:, :, 0]), axis=-1)
    return 0.5 * np.bincount(tets.ravel(), weights=area.ravel(), minlength=n)


def default_tolerance(oracle: str, inp: Mapping[str, Any] | None, expected: Mapping[str, Any] | None,
                      rtol: float = DEFAULT_RTOL) -> dict[str, Any]:
    """``{"rtol": rtol, "atol": {field: [floor per element or node]}}`` for an input of ``oracle`` (no floors
    without input). For the element oracle ``rtol`` is raised to :func:`element_rtol` where the
    conditioning of an element needs it."""
    atol: dict[str, float] = {}
    if inp is not None and expected is not None and oracle == "element":
        atol = element_floors(inp, expected)
        raised = max(rtol, element_rtol(inp, expected))
        if raised > rtol:
            # volume and beta keep the accuracy of inv(Dm) itself (shape_rtol), the rest takes the raised one
            sr = max(rtol, shape_rtol(inp))
            rtol, by_field = raised, {"volume": sr, "beta": sr}
            return {"rtol": rtol, "rtol_fields": by_field, "atol": atol}
    elif inp is not None and oracle == "separation":
        atol = separation_floors(inp)
    elif oracle == "trace":
        from ._trace_compare import trace_tolerance

        if inp is None or expected is None:
            raise OracleInputError("a trace's floors need its input (--input FILE, or a golden trace file)")
        return trace_tolerance(inp, expected, rtol)
    elif inp is not None and oracle == "cohesive":
        from ._cohesive_compare import cohesive_floors

        atol = cohesive_floors(inp)  # type: ignore[assignment]
    return {"rtol": rtol, "atol": atol}


def _stack(items: list[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([it[key] for it in items], dtype=float)


def _invalid(oracle: str, doc: Any) -> list[str]:
    """ACTUAL against the oracle's output schema: one finding naming the first violation, or none."""
    from ._schema import load_schema, validate

    try:
        validate(doc, load_schema(f"{oracle}_oracle_output"), "input")
    except OracleInputError as e:
        return [f"ACTUAL is not a valid {oracle} output: {e}"]
    return []


def _opening(oracle: str, rows: str, expected: Mapping[str, Any], got: Mapping[str, Any],
             tolerance: Mapping[str, Any]) -> tuple[tuple[list[str], float] | None, tuple]:
    """What the element and separation comparisons check first: the tolerance, ACTUAL against its
    schema, and the number of ``rows`` (``elements``, ``nodes``) of the two documents.

    Returns ``(result, ())`` when that already decides (a finding, or nothing to compare), else
    ``(None, (rtol, atol, expected rows, actual rows))``.
    """
    rtol, atol = check_tolerance(tolerance)
    bad = _invalid(oracle, got)
    if bad:
        return (bad, np.inf), ()
    e, g = expected[rows], got[rows]
    if len(g) != len(e):
        return ([f"{len(g)} {rows}, expected {len(e)}"], np.inf), ()
    if not e:
        return ([], 0.0), ()
    return None, (rtol, atol, e, g)


def check_tolerance(tolerance: Any, where: str = "tolerance") -> tuple[float, dict[str, Any]]:
    """``(rtol, atol)`` of a tolerance object; each number finite and >= 0 (else OracleInputError)."""
    if not isinstance(tolerance, Mapping) or "rtol" not in tolerance:
        raise OracleInputError(f"{where}: expected an object with 'rtol'")
    rtol = tolerance["rtol"]
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not (np.isfinite(rtol) and rtol >= 0):
        raise OracleInputError(f"{where}.rtol: must be a finite number >= 0, got {rtol!r}")
    atol = tolerance.get("atol", {}) or {}
    if not isinstance(atol, Mapping):
        raise OracleInputError(f"{where}.atol: expected an object of floors per field")
    for k, v in atol.items():
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise OracleInputError(f"{where}.atol.{k}: expected a number or a list of numbers") from None
        if isinstance(v, bool) or arr.ndim > 1 or not (np.isfinite(arr).all() and (arr >= 0).all()):
            raise OracleInputError(f"{where}.atol.{k}: floors must be finite numbers >= 0")
    for k, v in (tolerance.get("rtol_fields") or {}).items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v >= 0):
            raise OracleInputError(f"{where}.rtol_fields.{k}: must be a finite number >= 0, got {v!r}")
    return float(rtol), dict(atol)


def compare_element(expected: Mapping[str, Any], got: Mapping[str, Any],
                    tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Element-oracle outputs: every field under the rule; beta's columns 1-3 and 4 separately."""
    done, opened = _opening("element", "elements", expected, got, tolerance)
    if done is not None:
        return done
    rtol, atol, e_els, g_els = opened
    problems, worst = [], 0.0
    by_field = tolerance.get("rtol_fields") or {}
    for k in ELEMENT_FIELDS:
        E, G = _stack(e_els, k), _stack(g_els, k)
        parts = [(k, E, G)]
        if k == "beta":
            parts = [("beta[:, 0:3]", E[..., :3], G[..., :3]), ("beta[:, 3]", E[..., 3], G[..., 3])]
        for name, e, g in parts:
            p, r = compare_fields(e, g, name, float(by_field.get(k, rtol)), atol.get(k, 0.0))
            problems += p
            worst = max(worst, r)
    return problems, worst


def _entry(atol: Mapping[str, Any], k: str, n: int) -> np.ndarray:
    """The floor of field ``k`` per entry (a scalar floor repeated)."""
    return np.broadcast_to(np.asarray(atol.get(k, 0.0), dtype=float), (n,))


def compare_separation(expected: Mapping[str, Any], got: Mapping[str, Any],
                       tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Separation-oracle outputs: tensors and eigenvalues under the rule; the flags exactly; the
    eigenvector only where determined, with the floor divided by the eigenvalue gap (a perturbation
    of size delta turns the eigenvector by at most about delta / gap) and up to sign where its two
    largest components are within that tolerance of each other (the sign rule is then a tie);
    criterion "stress": ``a_proj`` and ``stress_measure`` where the direction is determined
    (:func:`_stress_fields`)."""
    done, opened = _opening("separation", "nodes", expected, got, tolerance)
    if done is not None:
        return done
    rtol, atol, e_n, g_n = opened
    problems, worst = [], 0.0
    for k in ("separation", "eigenvalues"):
        p, r = compare_fields(_stack(e_n, k), _stack(g_n, k), k, rtol, atol.get(k, 0.0), "node")
        problems += p
        worst = max(worst, r)
    for k in ("direction_determined", "stress_defined"):
        if k not in e_n[0] and all(k not in g for g in g_n):
            continue
        diff = [i for i, (a, b) in enumerate(zip(e_n, g_n)) if a.get(k) is not b.get(k)]
        if diff:
            i = diff[0]
            problems.append(f"field '{k}' node {i}: {g_n[i].get(k)}, expected {e_n[i].get(k)}; "
                            f"{len(diff)} nodes differ")
    lam = _stack(e_n, "eigenvalues")
    scale = float(np.abs(_stack(e_n, "separation")).max())
    flags = np.array([bool(n["direction_determined"]) for n in e_n])
    gap = np.where(flags, lam[:, 2] - lam[:, 1], 1.0)
    lam_tol = rtol * float(np.abs(lam).max()) + _entry(atol, "eigenvalues", len(e_n))
    vec_tol = np.minimum(1.0, (rtol * scale + _entry(atol, "eigenvector", len(e_n))) / gap + rtol)
    vec_e, vec_g = _stack(e_n, "eigenvector"), _stack(g_n, "eigenvector")
    d = np.abs(vec_g - vec_e).max(axis=1)
    top = np.sort(np.abs(vec_e), axis=1)
    tie = top[:, 2] - top[:, 1] <= vec_tol
    d = np.where(tie, np.minimum(d, np.abs(vec_g + vec_e).max(axis=1)), d)
    d = np.where(flags, d, 0.0)
    worst = max(worst, float((d / vec_tol).max()))
    bad_v = np.flatnonzero(~(d <= vec_tol))
    if bad_v.size:
        i = int(bad_v[0])
        problems.append(f"field 'eigenvector' node {i}: |diff| {d[i]:.3g} > allowed {vec_tol[i]:.3g} "
                        f"(gap {gap[i]:.3g}); {bad_v.size} differ")
    if "a_proj" in e_n[0] or any("a_proj" in g for g in g_n):
        p, r = _stress_fields(e_n, g_n, flags, lam, lam_tol, vec_tol, rtol, atol)
        problems += p
        worst = max(worst, r)
    for k in ("averaged_stress", "averaged_stress_measure"):   # averaging_radius > 0 (docs/oracle-separation.md)
        if any(k in n for n in e_n) or any(k in g for g in g_n):
            if any(k not in n for n in e_n) or any(k not in g for g in g_n):
                problems.append(f"field '{k}' missing on some nodes (averaging_radius > 0 puts it on every node)")
                worst = np.inf
                continue
            p, r = compare_fields(_stack(e_n, k), _stack(g_n, k), k, rtol, atol.get(k, 0.0), "node")
            problems += p
            worst = max(worst, r)
    return problems, worst


def _stress_fields(e_n: list[Mapping[str, Any]], g_n: list[Mapping[str, Any]], flags: np.ndarray, lam: np.ndarray,
                   lam_tol: np.ndarray, vec_tol: np.ndarray, rtol: float,
                   atol: Mapping[str, Any]) -> tuple[list[str], float]:
    """``a_proj`` and ``stress_measure`` of criterion "stress", compared where the direction is determined
    (elsewhere the normal is any vector of a plane, and so is the projected area).

    ``a_proj = 1/2 sum_e |a_e . n|`` moves by at most ``A |dn|`` with ``A = 1/2 sum_e |a_e|`` (the
    floor ``atol.a_proj`` per node, from the input) when the eigenvector moves by ``dn``: allowed
    ``rtol a_proj + A vec_tol``. ``stress_measure = 3 l3 / a_proj``: its relative errors add, so the
    allowed difference is ``3 lam_tol / a_proj + |stress_measure| (allowed_a / a_proj + rtol)``. A node with
    ``stress_defined`` false (``a_proj = 0``) has ``stress_measure`` null on both sides.
    """
    for k in ("a_proj", "stress_measure", "stress_defined"):
        if any(k not in n for n in e_n) or any(k not in n for n in g_n):
            return [f"field '{k}' missing (criterion 'stress' outputs have it on every node)"], np.inf
    ok = flags & np.array([bool(n["stress_defined"]) for n in e_n]) & np.array([bool(n["stress_defined"]) for n in g_n])
    if not ok.any():
        return [], 0.0
    a_e = np.array([float(n["a_proj"]) for n in e_n])
    a_g = np.array([float(n["a_proj"]) for n in g_n])
    star = _entry(atol, "a_proj", len(e_n))
    allowed_a = rtol * np.abs(a_e) + star * vec_tol
    sm_e = np.array([float(n["stress_measure"]) if ok[i] else 0.0 for i, n in enumerate(e_n)])
    sm_g = np.array([float(n["stress_measure"]) if ok[i] else 0.0 for i, n in enumerate(g_n)])
    a_safe = np.where(ok, np.abs(a_e), 1.0)
    allowed_s = 3 * lam_tol / a_safe + np.abs(sm_e) * (allowed_a / a_safe + rtol)
    problems, worst = [], 0.0
    for name, e, g, allowed in (("a_proj", a_e, a_g, allowed_a), ("stress_measure", sm_e, sm_g, allowed_s)):
        d = np.where(ok, np.abs(g - e), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(d == 0, 0.0, d / allowed)
        worst = max(worst, float(np.nanmax(r)))
        bad = np.flatnonzero(~(d <= allowed))
        if bad.size:
            i = int(bad[0])
            problems.append(f"field '{name}' node {i}: |diff| {d[i]:.3g} > allowed {allowed[i]:.3g}; "
                            f"{bad.size} differ")
    return problems, worst


def compare_documents(oracle: str, expected: Mapping[str, Any], got: Mapping[str, Any],
                      tolerance: Mapping[str, Any]) -> tuple[list[str], float]:
    """Dispatch on the oracle kind; returns (problems, largest drift as a fraction of the allowed).

    ACTUAL (``got``) is validated against the oracle's output schema first: a malformed document is
    one finding. A tolerance with a negative or non-finite number raises ``OracleInputError``.
    """
    if oracle == "element":
        return compare_element(expected, got, tolerance)
    if oracle == "separation":
        return compare_separation(expected, got, tolerance)
    if oracle == "fracture":
        return compare_fracture(expected, got, check_tolerance(tolerance)[0])
    if oracle == "trace":
        from ._trace_compare import compare_trace

        return compare_trace(expected, got, tolerance)
    if oracle == "cohesive":
        from ._cohesive_compare import compare_cohesive

        rtol, atol = check_tolerance(tolerance)
        bad = _invalid("cohesive", got)
        return (bad, np.inf) if bad else compare_cohesive(expected, got, rtol, atol)
    raise OracleInputError(f"unknown oracle kind {oracle!r}")


def guess_oracle(doc: Mapping[str, Any]) -> str:
    """The oracle kind of an output document from its keys."""
    if "elements" in doc:
        return "element"
    if "nodes" in doc:
        return "separation"
    if "tets" in doc and "points" in doc:
        return "fracture"
    if "steps" in doc:
        return "trace"
    if "pairs" in doc:
        return "cohesive"
    raise OracleInputError("not an oracle output (expected 'elements', 'nodes', a fracture output, 'pairs' or 'steps')")


# ---- fracture: canonical comparison (ductile/oracle/_fracture_compare.py) ----------------------------

from ._fracture_compare import compare_fracture  # noqa: E402  (re-exported: the public name of this module)
