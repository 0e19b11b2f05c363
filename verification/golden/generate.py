"""Generate the golden vectors (``element_*``, ``separation_*``, ``fracture_*``, ``cohesive_*``, ``trace_*.json``)
from ductile itself.

Usage::

    python -m verification.golden.generate           # rewrite the files
    python -m verification.golden.generate --check   # summary; exit 1 if regenerating differs (drift)

Each file holds ``input`` (a document its oracle, ``ductile oracle element``,
``separation`` or ``fracture``, reads verbatim), ``expected`` (the oracle's
output document for it), ``tolerance`` (how close another implementation must
come: ``rtol`` and absolute floors ``atol`` per field, ``docs/oracle-tolerance.md``)
and ``produced_by``.
Inputs come from a seeded generator (numpy PCG64 streams are stable across
versions) rounded to 12 significant digits, so the files are short and
exactly reproducible; expected outputs come from :func:`ductile.physics.evaluate`
and :mod:`ductile.element`, and the test suite checks their elastic parts
against exact rational arithmetic as well.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ductile import __version__
from ductile import element as el
from ductile.material import Material
from ductile.oracle.compare import compare_documents, default_tolerance
from ductile.oracle.compare import compare_fracture as _compare_fracture
from ductile.physics import evaluate
from ductile_verification.common import MESHES
from ductile_verification.golden.cohesive import cohesive_docs

HERE = Path(__file__).resolve().parent

FIELDS = ["volume", "beta", "F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress",
          "stress_tensile", "stress_compressive", "forces", "forces_tensile", "forces_compressive"]


def _r(a: np.ndarray) -> np.ndarray:
    return np.vectorize(lambda x: float(f"{x:.12g}"))(np.asarray(a, dtype=float))


def element_output(doc: dict[str, Any]) -> dict[str, Any]:
    """The element oracle's output for an input document, from the library kernels.

    Node order as given; ``forces`` are the forces each element exerts on its
    nodes; ``stress`` is the paper's sigma (elastic part twice the second
    Piola-Kirchhoff stress). The plastic update always runs (limits 0, 0 keep
    the plastic strain zero: the brittle model), and the updated
    ``plastic_strain`` and the ``elastic_strain`` are returned,
    in the field order of the element oracle (``docs/oracle-element.md``).
    """
    mat = Material.from_json(doc["material"])
    els = doc["elements"]
    rest = np.array([e["rest"] for e in els], dtype=float)
    x = np.array([e["position"] for e in els], dtype=float)
    v = np.array([e["velocity"] for e in els], dtype=float)
    has_p = any("plastic_strain" in e for e in els)
    ep = np.array([e.get("plastic_strain", np.zeros((3, 3))) for e in els], dtype=float) if has_p else None
    B, vol = el.shape_gradients(rest)
    s = evaluate(B, vol, x, v, mat, ep, viscosity=True, plasticity=True, split=True)
    nu = el.strain_rate(s.F, el.deformation_gradient(v, B))
    out = {"volume": vol, "beta": el.beta_matrices(rest), "F": s.F, "strain": s.strain, "strain_rate": nu,
           "plastic_strain": s.plastic_strain, "elastic_strain": s.elastic_strain,
           "stress": s.stress, "stress_tensile": s.stress_tensile, "stress_compressive": s.stress_compressive,
           "forces": s.forces, "forces_tensile": s.forces_tensile, "forces_compressive": s.forces_compressive}
    keys = list(out)
    return {"elements": [{k: (float(out[k][i]) if k == "volume" else out[k][i].tolist()) for k in keys}
                         for i in range(len(els))]}


def _mat(lam, mu, phi=0.0, psi=0.0, rho=1000.0, tau=None, g1=0.0, g2=0.0) -> dict[str, Any]:
    return {"lambda": lam, "mu": mu, "phi": phi, "psi": psi, "density": rho, "toughness": tau,
            "elastic_limit": g1, "plastic_limit": g2}


def _elements(rest, pos, vel, eps_p=None) -> list[dict[str, Any]]:
    out = []
    for i in range(len(rest)):
        d = {"rest": _r(rest[i]).tolist(), "position": _r(pos[i]).tolist(), "velocity": _r(vel[i]).tolist()}
        if eps_p is not None:
            d["plastic_strain"] = _r(eps_p[i]).tolist()
        out.append(d)
    return out


REF = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])


def cases() -> dict[str, tuple[str, dict[str, Any], float]]:
    """Name -> (description, oracle input, relative tolerance)."""
    rng = np.random.default_rng(6)
    c: dict[str, tuple[str, dict[str, Any], float]] = {}
    s = 1.5
    c["uniaxial"] = ("reference tet stretched 1.5x along x, at rest; closed form: strain diag(1.25, 0, 0)",
                     {"material": _mat(1.0e4, 2.0e4),
                      "elements": _elements(REF[None], (REF * [s, 1, 1])[None], np.zeros((1, 4, 3)))}, 1e-12)
    shear = np.array([[1, 0.3, 0], [0, 1, 0], [0, 0, 1.0]])
    c["shear_viscous"] = ("simple shear 0.3 with a prescribed velocity gradient (viscous stress on)",
                          {"material": _mat(1.0e4, 2.0e4, phi=50.0, psi=80.0),
                           "elements": _elements(REF[None], (REF @ shear.T)[None],
                                                 (REF @ np.array([[0.1, 2.0, 0], [0, -0.05, 0.5],
                                                                  [0.3, 0, 0]]).T)[None])}, 1e-12)
    m = 16
    rest = REF + 0.15 * rng.standard_normal((m, 4, 3))
    A = np.eye(3) + 0.25 * rng.standard_normal((m, 3, 3))
    pos = np.einsum("eab,eib->eia", A, rest) + rng.standard_normal((m, 1, 3))
    vel = rng.standard_normal((m, 4, 3))
    det = np.linalg.det(el.edge_matrix(pos)) / np.linalg.det(el.edge_matrix(rest))
    keep = det > 0.2
    c["random_batch"] = ("random well-shaped elements, random affine deformations and velocities, "
                         "viscosity on (a batch: implementations must not mix elements)",
                         {"material": _mat(3.0e4, 1.0e4, phi=10.0, psi=20.0),
                          "elements": _elements(rest[keep], pos[keep], vel[keep])}, 1e-12)
    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    R = R * np.sign(np.linalg.det(R))
    c["rigid_motion"] = ("rigid rotation plus translation: strain, stress and forces vanish to rounding "
                         "(compare with the absolute tolerance relative to lambda + mu)",
                         {"material": _mat(1.0e4, 2.0e4),
                          "elements": _elements(REF[None], (REF @ R.T + [0.5, -1.0, 2.0])[None],
                                                np.zeros((1, 4, 3)))}, 1e-12)
    c["stretch_10x"] = ("extreme stretch 10x plus shear (SVK closed form still holds)",
                        {"material": _mat(1.0e4, 2.0e4),
                         "elements": _elements(REF[None], (REF @ np.array([[10, 2, 0], [0, 1, 0.5],
                                                                           [0, 0, 1.0]]).T)[None],
                                               np.zeros((1, 4, 3)))}, 1e-12)
    sl = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-4]])
    c["sliver_1e4"] = ("sliver of aspect ratio ~1e4 (four nearly coplanar nodes) under a 20% stretch: "
                       "a well-implemented float64 kernel loses about log10(1e4) digits",
                       {"material": _mat(1.0e4, 2.0e4),
                        "elements": _elements(sl[None], (sl * [1.2, 1, 1])[None], np.zeros((1, 4, 3)))}, 1e-9)
    g1, g2 = 0.05, 0.2
    rest = REF + 0.1 * rng.standard_normal((6, 4, 3))
    Fs = [np.diag([1.02, 1, 1]), np.diag([1.06, 1, 1]), np.array([[1, 0.1, 0], [0, 1, 0], [0, 0, 1.0]]),
          np.diag([1.6, 0.8, 0.8]), np.diag([1.2, 0.95, 0.95]), np.eye(3)]
    pos = np.einsum("eab,eib->eia", np.array(Fs), rest)
    eps_p = np.zeros((6, 3, 3))
    eps_p[4] = np.diag([0.1, -0.05, -0.05])
    eps_p[5] = np.diag([0.12, -0.06, -0.06])
    c["plastic"] = ("ductile model (gamma1 = 0.05, gamma2 = 0.2): below yield, past yield, shear, beyond the "
                    "cap, loaded with prior plastic strain, and unloaded to the rest shape (reverse yield)",
                    {"material": _mat(1.0e4, 2.0e4, g1=g1, g2=g2),
                     "elements": _elements(rest, pos, np.zeros((6, 4, 3)), eps_p)}, 1e-12)
    c.update(coverage_cases(rng))
    return c


def _rotation(rng: np.random.Generator) -> np.ndarray:
    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    return R * np.sign(np.linalg.det(R))


#: float64 unit roundoff, for tolerances derived from a condition number
EPS = 2.0 ** -52


def coverage_cases(rng: np.random.Generator) -> dict[str, tuple[str, dict[str, Any], float]]:
    """Cases for situations the first golden set did not cover (orientation, inversion, collapse,
    spin, plasticity with viscosity and with large rotation, a sliver far from the origin)."""
    c: dict[str, tuple[str, dict[str, Any], float]] = {}
    neg = REF[[0, 2, 1, 3]]
    Fn = np.array([[1.2, 0.1, 0.0], [0.0, 0.9, 0.2], [0.05, 0.0, 1.1]])
    c["negative_orientation"] = ("the reference tet with local nodes 1 and 2 (zero-based) swapped, so det Dm < 0, "
                                 "under a general affine map: volume |det Dm|/6, forces as for the positive order",
                                 {"material": _mat(1.0e4, 2.0e4, phi=5.0, psi=7.0),
                                  "elements": _elements(neg[None], (neg @ Fn.T)[None],
                                                        (neg @ (0.3 * Fn).T)[None])}, 1e-12)
    inv = REF.copy()
    inv[3] = [0.1, 0.2, -0.5]                  # node 4 pushed through the face (1, 2, 3): det F < 0
    col = np.zeros((4, 3)) + [0.3, -0.2, 0.1]  # every node at one point: F = 0, strain = -I
    flat = REF.copy()
    flat[3] = [0.2, 0.3, 0.0]                  # node 4 in the plane of the others: det F = 0
    c["inverted_collapsed"] = ("world shapes a simulation must survive: inverted (det F < 0), collapsed to a point "
                               "(F = 0) and flattened into a plane (det F = 0)",
                               {"material": _mat(1.0e4, 2.0e4),
                                "elements": _elements(np.array([REF, REF, REF]), np.array([inv, col, flat]),
                                                      np.zeros((3, 4, 3)))}, 1e-12)
    R = _rotation(rng)
    U = np.array([[1.1, 0.05, 0.0], [0.05, 0.95, 0.0], [0.0, 0.0, 1.0]])
    W = np.array([[0.0, -3.0, 1.0], [3.0, 0.0, -2.0], [-1.0, 2.0, 0.0]])   # spin [1/s]
    pos = REF @ (R @ U).T + [1.0, 2.0, 3.0]
    vel = (pos - pos.mean(axis=0)) @ W.T + 0.05 * rng.standard_normal((4, 3))
    c["spinning_strained"] = ("a strained element rotated by a random rotation and spinning at about 3.7 rad/s "
                              "plus a small random velocity: the strain rate sees only the stretching part",
                              {"material": _mat(1.0e4, 2.0e4, phi=20.0, psi=30.0),
                               "elements": _elements(REF[None], pos[None], vel[None])}, 1e-12)
    g1, g2 = 0.05, 0.2
    rest = REF + 0.1 * rng.standard_normal((3, 4, 3))
    Fs = np.array([np.diag([1.08, 0.97, 0.97]), np.diag([1.3, 0.9, 0.9]), np.eye(3) + [[0, 0.15, 0], [0, 0, 0],
                                                                                        [0, 0, 0]]])
    pos = np.einsum("eab,eib->eia", Fs, rest)
    vel = rng.standard_normal((3, 4, 3))
    c["plastic_viscous"] = ("ductile model with viscosity: yield, cap and shear, with random velocities (the "
                            "plastic update uses the total strain only; the viscous stress adds to the elastic)",
                            {"material": _mat(1.0e4, 2.0e4, phi=40.0, psi=60.0, g1=g1, g2=g2),
                             "elements": _elements(rest, pos, vel, np.zeros((3, 3, 3)))}, 1e-12)
    Rs = np.array([_rotation(rng) for _ in range(3)])
    pos_r = np.einsum("eab,eib->eia", Rs, pos) + rng.standard_normal((3, 1, 3))
    ep = np.array([np.diag([0.06, -0.03, -0.03]), np.zeros((3, 3)), np.diag([0.02, -0.01, -0.01])])
    c["plastic_rotated"] = ("the same deformations rotated by large random rotations and translated, with prior "
                            "plastic strain: the material-frame update must not see the rotation",
                            {"material": _mat(1.0e4, 2.0e4, g1=g1, g2=g2),
                             "elements": _elements(rest, pos_r, np.zeros((3, 4, 3)), ep)}, 1e-12)
    sl = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-4]])
    Rsl = _rotation(rng)
    offset = np.array([3.0e4, -6.0e4, 1.5e4])   # far enough that a 4x4 inverse fails by a wide margin
    far = sl @ Rsl.T + offset
    far_pos = (sl * [1.2, 1, 1]) @ Rsl.T + offset
    far_r = _r(far)
    kappa = float(np.linalg.cond(el.edge_matrix(far_r[None])[0]))
    c["sliver_far"] = ("the 1e4 sliver rotated and translated about 7e4 edge lengths from the origin, stretched "
                       "20%: the edge-matrix form loses log10 cond(Dm) digits, a direct inverse of the 4x4 "
                       "[[m1..m4], [1 1 1 1]] about log10(7e4) more, so this case separates the two (rtol: "
                       "ductile.oracle.compare.element_rtol, 10 eps kappa T_F / |F|)",
                       {"material": _mat(1.0e4, 2.0e4),
                        "elements": _elements(far[None], far_pos[None], np.zeros((1, 4, 3)))},
                       float(f"{100 * EPS * kappa:.2g}"))
    return c


def generate() -> dict[str, dict[str, Any]]:
    """All golden documents, keyed by file name."""
    docs = element_docs()
    docs.update(separation_docs())
    docs.update(fracture_docs())
    docs.update(trace_docs())
    docs.update(cohesive_docs(__version__, _tolerance))
    return docs


TOLERANCE_RULE = ("per field k: |got - expected| <= rtol * S_k + atol[k] entry by entry, S_k = max |expected[k]| "
                  "over the file; atol[k] = rtol * T_k with T_k the scale of the terms summed to form k "
                  "(docs/oracle-tolerance.md)")


def _tolerance(oracle: str, inp: dict[str, Any], expected: dict[str, Any], rtol: float,
               reason: str) -> dict[str, Any]:
    tol = default_tolerance(oracle, inp, expected, rtol)
    by_field = {"rtol_fields": tol["rtol_fields"]} if "rtol_fields" in tol else {}
    return {"rtol": tol["rtol"], **by_field, "atol": tol["atol"], "rule": TOLERANCE_RULE, "reason": reason}


#: the rtol each element or separation case states at least (element_rtol may raise it)
_LOWER_RTOL: dict[str, float] = {}


def element_docs() -> dict[str, dict[str, Any]]:
    """The element-oracle golden documents."""
    docs = {}
    for name, (desc, inp, rtol) in cases().items():
        _LOWER_RTOL[f"element_{name}.json"] = rtol
        docs[f"element_{name}.json"] = {
            "oracle": "element",
            "description": desc,
            "produced_by": f"verification/golden/generate.py from ductile {__version__} kernels "
                           "(ductile.physics.evaluate, ductile.element); elastic parts cross-checked against "
                           "exact rational arithmetic in tests/test_golden.py",
            "tolerance": _tolerance("element", inp, element_output(inp), rtol,
                                    "float64 rounding of well-conditioned 3x3 algebra is ~1e-15; 1e-12 leaves "
                                    "room for other summation orders; slivers lose log10 cond(Dm) digits more"),
            "input": inp,
            "expected": element_output(inp),
        }
    return docs


# ---- separation oracle -------------------------------------------------------------------------

def separation_cases() -> dict[str, tuple[str, dict[str, Any], float]]:
    """Name -> (description, separation-oracle input, rtol)."""
    from ductile.io import read_mesh
    from ductile_verification.cases.thesis import five_tet_cube

    rng = np.random.default_rng(12)
    c: dict[str, tuple[str, dict[str, Any], float]] = {}
    cube = five_tet_cube(1.0)
    P = cube.points
    x = P @ np.array([[1.3, 0.1, 0.0], [0.0, 0.9, 0.05], [0.0, 0.0, 1.05]]).T
    x = x + 0.05 * rng.standard_normal(P.shape)
    c["cube5_stretched"] = ("the 5-tet unit cube stretched 1.3x along x with shear and random node offsets, "
                            "random velocities, viscous material",
                            {"material": _mat(1.0e4, 2.0e4, phi=10.0, psi=20.0),
                             "points": _r(P).tolist(), "positions": _r(x).tolist(),
                             "velocities": _r(0.5 * rng.standard_normal(P.shape)).tolist(),
                             "tets": cube.tets.tolist()}, 1e-12)
    R = _rotation(rng)
    c["cube5_rigid"] = ("the 5-tet cube rotated rigidly and translated: every force is rounding, so zeta "
                        "vanishes to the absolute floor and no direction is determined",
                        {"material": _mat(1.0e4, 2.0e4), "points": _r(P).tolist(),
                         "positions": _r(P @ R.T + [3.0, -1.0, 2.0]).tolist(), "tets": cube.tets.tolist()},
                        1e-12)
    c["cube5_uniaxial"] = ("the 5-tet cube under a uniform 1.2x stretch along z: the four corners of one element "
                           "only (nodes 1, 2, 4, 7) have zeta = 0 (one element: m(F) = m(f)), so no direction "
                           "(flag false, not a tie of nonzero eigenvalues); the other four a determined one",
                           {"material": _mat(1.0e4, 2.0e4), "points": _r(P).tolist(),
                            "positions": _r(P * [1.0, 1.0, 1.2]).tolist(), "tets": cube.tets.tolist()}, 1e-12)
    m = read_mesh(MESHES / "cube_coarse.msh")
    pts = _r(m.points)
    F = np.array([[1.1, 0.05, 0.0], [0.0, 0.97, 0.02], [0.01, 0.0, 0.98]])
    xs = pts @ F.T + 0.1 * np.sin(3 * pts[:, [1, 2, 0]]) * [0.1, 0.05, 0.08]
    ep = np.array([np.diag(d) for d in 0.01 * rng.uniform(-1, 1, (len(m.tets), 3))])
    ep -= np.trace(ep, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    c["cube_coarse_plastic"] = ("the committed gmsh cube (meshes/cube_coarse.msh), deformed non-uniformly, "
                                "random velocities, ductile viscous material with a random deviatoric prior "
                                "plastic strain per element",
                                {"material": _mat(3.0e4, 1.0e4, phi=5.0, psi=5.0, g1=0.02, g2=0.1),
                                 "points": pts.tolist(), "positions": _r(xs).tolist(),
                                 "velocities": _r(0.2 * rng.standard_normal(pts.shape)).tolist(),
                                 "tets": m.tets.tolist(), "plastic_strain": _r(ep).tolist()}, 1e-12)
    return c


def separation_docs() -> dict[str, dict[str, Any]]:
    """The separation-oracle golden documents."""
    from ductile.oracle.separation import separation_oracle

    docs = {}
    for name, (desc, inp, rtol) in separation_cases().items():
        docs[f"separation_{name}.json"] = {
            "oracle": "separation", "description": desc,
            "produced_by": f"verification/golden/generate.py from ductile {__version__} "
                           "(ductile.oracle.separation.separation_oracle)",
            "tolerance": _tolerance("separation", inp, None, rtol,
                                    "zeta sums m(f) = f f^T / |f| of element forces (~1e-15 each); the "
                                    "eigenvector is compared only where determined, to the floor over the gap"),
            "input": inp, "expected": separation_oracle(json.loads(json.dumps(inp))),
        }
    return docs


# ---- fracture oracle ---------------------------------------------------------------------------

TET1 = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]
TWO = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [1, 1, 1.0]]  # two tets sharing face (1, 2, 3)


def fracture_cases() -> dict[str, tuple[str, dict[str, Any], float]]:
    """Name -> (description, fracture-oracle input, rtol)."""
    from ductile.io import read_mesh

    c: dict[str, tuple[str, dict[str, Any], float]] = {}
    c["one_tet_two_cuts"] = ("one tet, failing node 0, plane cutting the two edges (1,2) and (1,3) away from "
                             "their ends: two bisections, 3 + 1 elements on the two sides",
                             {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [1.0, -0.6, -0.7],
                              "snap": 0.05}, 1e-12)
    c["one_tet_snapped"] = ("one tet, failing node 0, plane cutting edge (1,2) at edge parameter 0.97 (within "
                            "snap = 0.1 of node 2) and edge (1,3) at 0.67: node 2 counts as on the plane for all "
                            "its edges, so only edge (1,3) is bisected (2 tets)",
                            {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [1.0, -0.03, -0.5],
                             "snap": 0.1}, 1e-12)
    c["one_tet_node_and_edge"] = ("one tet, failing node 0, plane through node 1 and the midpoint of edge (2,3): "
                                  "one cut point at an existing node, one on an edge: 2 tets",
                                  {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [0.0, 1.0, -1.0]},
                                  1e-12)
    c["one_tet_through_face"] = ("one tet, failing node 0, plane through its face (0,1,2): nodes 1 and 2 on "
                                 "the plane, no cut, one side only: unchanged",
                                 {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [0.0, 0.0, 1.0]},
                                 1e-12)
    c["one_tet_misses"] = ("one tet, plane through the failing node only, missing the element: unchanged",
                           {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [1.0, 1.0, 1.0]}, 1e-12)
    c["two_tets_node_off_face"] = ("two tets sharing a face, failing node 0 off the shared face, plane "
                                   "cutting edges of the shared face: the neighbour is split too (conformity)",
                                   {"points": TWO, "tets": [[0, 1, 2, 3], [1, 2, 3, 4]], "node": 0,
                                    "normal": [1.0, -0.5, -0.4]}, 1e-12)
    c["two_tets_node_on_face"] = ("two tets sharing a face, failing node 1 on the shared face, plane "
                                  "separating the two elements along the shared face's other nodes",
                                  {"points": TWO, "tets": [[0, 1, 2, 3], [1, 2, 3, 4]], "node": 1,
                                   "normal": [0.0, 0.3, -1.0]}, 1e-12)
    rng = np.random.default_rng(66)
    F = np.array([[1.1, 0.05, 0.0], [0.0, 0.97, 0.02], [0.01, 0.0, 0.98]])
    m = read_mesh(MESHES / "cube_coarse.msh")
    pts = _r(m.points)
    inner = np.setdiff1d(np.arange(m.n_nodes), m.boundary_nodes())
    node = int(inner[np.argmin(np.linalg.norm(m.points[inner] - m.points.mean(axis=0), axis=1))])
    n = rng.standard_normal(3)
    c["cube_coarse_deformed"] = ("committed gmsh cube (meshes/cube_coarse.msh), deformed affinely with random "
                                 "velocities, central interior node, random plane, snap 0.1 and quality bound "
                                 "0.01 (the simulation's defaults)",
                                 {"points": pts.tolist(), "positions": _r(pts @ F.T).tolist(),
                                  "velocities": _r(rng.standard_normal(pts.shape) * 0.1).tolist(),
                                  "tets": m.tets.tolist(), "node": node, "normal": _r(n / np.linalg.norm(n)).tolist(),
                                  "snap": 0.1, "min_quality": 0.01}, 1e-12)
    base = c["cube_coarse_deformed"][1]
    c["cube_coarse_plain"] = ("the cube_coarse_deformed event with snap 0 and no quality bound: the baseline "
                              "against which the next two cases differ",
                              {**base, "snap": 0.0, "min_quality": 0.0}, 1e-12)
    c["cube_coarse_snap_03"] = ("the cube_coarse_deformed event with snap 0.3: snapping removes cut edges "
                                "(fewer elements and nodes than the baseline cube_coarse_plain)",
                                {**base, "snap": 0.3, "min_quality": 0.0}, 1e-12)
    c["cube_coarse_quality_005"] = ("the cube_coarse_deformed event with snap 0 and quality bound 0.05: "
                                    "bisections that would make elements of quality below 0.05 have the near "
                                    "end of their edge snapped (fewer elements than cube_coarse_plain)",
                                    {**base, "snap": 0.0, "min_quality": 0.05}, 1e-12)
    c["one_tet_quality_bound"] = ("one tet, cuts at edge parameters 0.625 and 0.833 (outside snap 0.1), quality "
                                  "bound 0.1: a final element of the two-bisection plan has quality below 0.1, "
                                  "so the near end of that cut's edge (1,2) is snapped: node 2 (the cut lies 1/6 of the edge "
                                  "from it): 2 tets, not 3",
                                  {"points": TET1, "tets": [[0, 1, 2, 3]], "node": 0, "normal": [1.0, -0.2, -0.6],
                                   "snap": 0.1, "min_quality": 0.1}, 1e-12)
    c["one_tet_negative_orientation"] = ("one_tet_two_cuts with the element given in negative orientation "
                                         "(zero-based local positions 1 and 2 swapped): it is reoriented by "
                                         "swapping positions 2 and 3 before the event",
                                         {"points": TET1, "tets": [[0, 2, 1, 3]], "node": 0,
                                          "normal": [1.0, -0.6, -0.7], "snap": 0.05}, 1e-12)
    return c


def fracture_docs() -> dict[str, dict[str, Any]]:
    """The fracture-oracle golden documents."""
    from ductile.oracle.fracture import fracture_oracle

    docs = {}
    for name, (desc, inp, rtol) in fracture_cases().items():
        docs[f"fracture_{name}.json"] = {
            "oracle": "fracture", "description": desc,
            "produced_by": f"verification/golden/generate.py from ductile {__version__} "
                           "(ductile.oracle.fracture.fracture_oracle: one event of ductile.fracture.remesh.split_node)",
            "tolerance": {"rtol": rtol, "atol": {},
                          "rule": "canonical (ductile oracle compare): status exactly; nodes matched by rest and "
                                  "world position and copy side, then points, positions, velocities to rtol * max "
                                  "|expected| per field; elements (with side) and crack faces as sets of oriented "
                                  "simplices up to rotation; edge nodes by edge, parameter to rtol; invariants "
                                  "(crack area, volume and mass per side) to rtol of the totals",
                          "reason": "the event is decided by node signs and edge parameters, so topology is "
                                    "exact; new coordinates are one interpolation (~1e-16)"},
            "input": inp, "expected": fracture_oracle(json.loads(json.dumps(inp))),
        }
    return docs


def compare_fracture(expected: dict[str, Any], got: dict[str, Any], rtol: float) -> list[str]:
    """Differences between two fracture-oracle outputs (canonical: any numbering)."""
    return _compare_fracture(expected, got, rtol)[0]


# ---- step-level trace ------------------------------------------------------------------------

TRACE_STEPS = 12
#: seed of the rest-position perturbation of the traced cube: chosen (tools: the probe in
#: trace_gaps) so that at every step every node's largest eigenvalue is at least 1e-6 (relative)
#: away from the toughness, the failing nodes' eigenvalues differ pairwise by at least 1e-6
#: relative, and their two largest eigenvalues too
TRACE_SEED = 4
TRACE_PERTURBATION = 0.003   # [m], 3 % of the cube's edge


def trace_cube() -> Any:
    """The thesis' 5-tet cube with seeded rest perturbation, every corner driven outward, fracture on."""
    from ductile.loads import Box, PrescribedVelocity
    from ductile.material import preset
    from ductile.mesh import TetMesh
    from ductile.simulation import Simulation
    from ductile_verification.cases.thesis import EXPANSION_RATE, TOUGHNESS, five_tet_cube

    m = five_tet_cube()
    rng = np.random.default_rng(TRACE_SEED)
    P = _r(m.points + TRACE_PERTURBATION * rng.uniform(-1, 1, m.points.shape))
    c = P.mean(axis=0)
    conds = [PrescribedVelocity(Box(p - 1e-9, p + 1e-9), value=tuple(EXPANSION_RATE * (p - c)), name=f"corner{i}")
             for i, p in enumerate(P)]
    return Simulation(TetMesh(P, m.tets, node_sets={}), preset("demo_brittle", toughness=TOUGHNESS),
                      conditions=conds, fracture={"enabled": True})


def trace_gaps(records: list[np.ndarray], tau: float) -> float:
    """Smallest relative gap of a trace's decisions (see :data:`TRACE_SEED`)."""
    g = np.inf
    for w in records:
        lam = w[:, 2]
        g = min(g, float(np.min(np.abs(lam - tau)) / tau))
        f = np.flatnonzero(lam > tau)
        if f.size:
            g = min(g, float(((w[f, 2] - w[f, 1]) / np.abs(w[f, 2])).min()))
            srt = np.sort(lam[f])
            if len(srt) > 1:
                g = min(g, float((np.diff(srt) / srt[1:]).min()))
    return g


def _run_trace() -> tuple[Any, dict[str, Any], list[dict[str, Any]], list[np.ndarray]]:
    """The traced run: ductile's trace oracle (:func:`ductile.oracle.trace.run_trace`) on the input of
    :func:`trace_cube`; returns (simulation, input, step records, eigenvalues of every detection)."""
    from ductile.oracle.trace import run_trace

    sim = trace_cube()
    inp = {"points": sim.state.rest.tolist(), "initial_tets": sim.state.tets.tolist(),
           "driven_velocities": {str(i): v.tolist() for i, v in enumerate(sim.state.v)},
           "material": sim.material.to_json(), "integrator": sim.integrator, "steps": TRACE_STEPS,
           "fracture": {"snap": sim.model.snap, "min_quality": sim.model.min_quality, "min_size": sim.model.min_size},
           # the velocity each corner is driven at (imposed after every kick; copies of a driven node stay
           # driven): driven_velocities above are the velocities before step 1, zeros
           "prescribed_velocities": {str(i): [float(x) for x in c.value] for i, c in enumerate(sim.conditions)},
           "safety": sim.safety}
    ran, steps, records = run_trace(json.loads(json.dumps(inp)))
    return ran, inp, steps, records


def trace_docs() -> dict[str, dict[str, Any]]:
    """A step-level trace of the perturbed 5-tet cube (corners driven apart) through its first fractures."""
    from ductile_verification.cases.thesis import EXPANSION_RATE, TOUGHNESS

    sim, inp, steps, records = _run_trace()
    gap = trace_gaps(records, TOUGHNESS)
    return {"trace_thesis_cube.json": {
        "oracle": "trace",
        "description": "the thesis' 5-tet cube (edge 0.1 m, nodes i + 2j + 4k at (i, j, k) * 0.1) with its rest "
                       f"positions perturbed by up to {TRACE_PERTURBATION} m (seed {TRACE_SEED}), every corner "
                       f"driven at the prescribed velocity {EXPANSION_RATE} * (corner - centre) [m/s], centre the mean "
                       "of the perturbed rest points, imposed after each kick (input.driven_velocities holds the "
                       "velocities before step 1: zeros, the initial velocity; copies of a driven node stay driven), "
                       f"demo_brittle material with toughness {TOUGHNESS} N, viscosity on, fracture on (snap 0.1, "
                       f"quality bound 0.01, min_size {sim.model.min_size:g}, fragment pass; after a step's events "
                       "the forces are evaluated again on the split mesh before the kick), "
                       "semi-implicit Euler at the default stable step; state after each step and the largest "
                       "separation eigenvalue of every node at that step's detection. Smallest relative gap of any "
                       f"decision (eigenvalue vs toughness, processing order, normal direction): {gap:.3g}",
        "produced_by": f"verification/golden/generate.py from ductile {__version__} "
                       "(verification.golden.generate.trace_cube, ductile.oracle.trace.run_trace)",
        "tolerance": trace_file_tolerance(inp, {"steps": steps}, gap),
        "input": inp,
        "expected": {"steps": steps},
    }}


def trace_file_tolerance(inp: dict[str, Any], expected: dict[str, Any], gap: float) -> dict[str, Any]:
    """The trace file's tolerance: ``rtol`` and the per-step, per-node floors of
    :func:`ductile.oracle._trace_compare.trace_tolerance` (docs/oracle-tolerance.md, "The trace")."""
    from ductile.oracle._trace_compare import trace_tolerance

    tol = trace_tolerance(inp, expected)
    return {"rtol": tol["rtol"], "atol_steps": tol["atol_steps"],
            "rule": "per step, field k, node e: |diff| <= rtol * max |expected[k]| of the step + atol_steps[step][k][e] "
                    "(rest, x, v: no floor; forces and largest_eigenvalues: the floors of that node in that step's "
                    "state; an event's eigenvalue that of its node, its normal atol_steps[step].normal[event]); t, dt "
                    "to rtol; counts, connectivity (numbering-free) and events (kind, node, status, copy, "
                    "elements_created) exactly (docs/oracle-tolerance.md)",
            "reason": "rounding differences grow through the steps; every decision of the trace is at "
                      f"least {gap:.2g} (relative) away from a tie, far above rounding"}


def compare(expected: dict[str, Any], got: dict[str, Any], tolerance: dict[str, Any]) -> list[str]:
    """Differences between two element-oracle outputs under a golden file's ``tolerance`` (empty: agree)."""
    return compare_documents("element", expected, got, tolerance)[0]


def drift(old: dict[str, Any], new: dict[str, Any]) -> tuple[list[str], float]:
    """Disagreements between a committed golden document and a regenerated one, and the largest
    difference as a fraction of the allowed (under the committed file's tolerance)."""
    tol = old["tolerance"]
    if new["oracle"] in ("element", "separation", "fracture", "cohesive"):
        return compare_documents(new["oracle"], old["expected"], new["expected"], tol)
    from ductile.oracle._trace_compare import compare_trace as _compare_trace

    return _compare_trace(old["expected"], new["expected"], tol)


def _contains(old: Any, new: Any) -> bool:
    """``new`` holds every key of ``old`` with the same value, at any depth (it may add keys)."""
    if isinstance(old, dict) and isinstance(new, dict):
        return set(old) <= set(new) and all(_contains(old[k], new[k]) for k in old)
    return bool(old == new)


def _adds_only(old: Any, new: Any) -> bool:
    """``new`` is ``old`` with keys added and nothing else changed."""
    return _contains(old, new) and old != new


def retolerance(directory: Path = HERE) -> list[str]:
    """Rewrite only the ``tolerance`` (and ``description``) of every committed golden file, from its
    committed ``input`` and ``expected`` (``expected`` stays byte for byte what it is; ``input`` only
    gains keys the generator added, none of its values change): the floors and rtol of the current rule.
    Returns the names of the files whose tolerance changed."""
    docs = generate()
    changed = []
    for fname, new in docs.items():
        path = directory / fname
        old = json.loads(path.read_text())
        if new["oracle"] in ("element", "separation"):
            tol = _tolerance(new["oracle"], old["input"], old["expected"], _LOWER_RTOL.get(fname, 1e-12),
                             new["tolerance"]["reason"])
        elif new["oracle"] == "trace":
            tol = {**new["tolerance"], **trace_file_tolerance(old["input"], old["expected"], 0.0)}
            tol["reason"] = new["tolerance"]["reason"]
        else:
            tol = new["tolerance"]
        grown = _adds_only(old["input"], new["input"])
        if tol != old["tolerance"] or new["description"] != old["description"] or grown:
            old["tolerance"] = tol
            old["description"] = new["description"]     # words about the tolerance are kept true
            if grown:
                old["input"] = new["input"]             # keys added to an input, none of its values changed
            path.write_text(json.dumps(old, indent=1) + "\n")
            changed.append(fname)
    return changed


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``, or ``--tolerances-only``) the golden files."""
    p = argparse.ArgumentParser(prog="python -m verification.golden.generate")
    p.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    p.add_argument("--tolerances-only", action="store_true",
                   help="rewrite only the tolerance of each committed file (input and expected unchanged)")
    p.add_argument("--dir", default=str(HERE))
    a = p.parse_args(argv)
    if a.tolerances_only:
        for fname in retolerance(Path(a.dir)):
            print(f"tolerance rewritten: {fname}")
        return 0
    bad, worst, worst_file = 0, 0.0, ""
    docs = generate()
    for fname, doc in docs.items():
        path = Path(a.dir) / fname
        if a.check:
            if not path.is_file():
                bad += 1
                print(f"{fname}: missing")
                continue
            old = json.loads(path.read_text())
            pr, w = drift(old, doc)
            if old["input"] != doc["input"]:
                pr = ["input changed"] + pr
            if pr:
                bad += 1
                print(f"{fname}: drift: " + "; ".join(pr))
            if w > worst:
                worst, worst_file = w, fname
        else:
            path.write_text(json.dumps(doc, indent=1) + "\n")
            print(f"wrote {path}")
    if a.check:
        stale = sorted({q.name for q in Path(a.dir).glob("*.json")} - set(docs))
        for fname in stale:
            bad += 1
            print(f"{fname}: not produced by the generator (stale)")
        where = f" ({worst_file})" if worst_file else ""
        print(f"checked {len(docs)} golden files: {len(docs) - (bad - len(stale))} agree, {bad} differ; largest "
              f"drift {worst:.3g} of the allowed tolerance{where}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
