"""The oracle contract holds for an outside implementation.

``tests/independent`` implements the element, separation and fracture oracles
from the documents alone (it imports nothing of ductile, checked below). It
must pass every golden file under the file's own tolerance and agree with
ductile's oracles on generated cases (random, degenerate, large rotation,
slivers far from the origin). ``ductile oracle compare`` must report agreement
for a renumbered input and name each defect of a deliberately wrong output.
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ductile.oracle._json import to_json
from ductile.oracle.cases import _element, _material, _rot
from ductile.oracle.compare import compare_documents, default_tolerance
from ductile.oracle.element import element_oracle
from ductile.oracle.fracture import fracture_oracle
from ductile.oracle.separation import separation_oracle
from ductile_verification.common import MESHES
from ductile_verification.golden.generate import HERE

from independent import cohesive as ind_coh
from independent import element as ind_el
from independent import fracture as ind_fr
from independent import separation as ind_sep

INDEPENDENT = Path(__file__).resolve().parent / "independent"
IND = {"element": ind_el.element_oracle, "separation": ind_sep.separation_oracle,
       "fracture": ind_fr.fracture_oracle, "cohesive": ind_coh.cohesive_oracle}
OURS = {"element": element_oracle, "separation": separation_oracle, "fracture": fracture_oracle}
GOLDEN = sorted(p for p in HERE.glob("*.json") if not p.name.startswith("trace_"))


def test_independent_code_imports_nothing_of_ductile():
    for p in INDEPENDENT.glob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            assert not any(n.split(".")[0].startswith("ductile") for n in names), (p.name, names)


@pytest.mark.parametrize("path", GOLDEN, ids=lambda p: p.stem)
def test_independent_implementation_passes_every_golden_file(path):
    d = json.loads(path.read_text())
    got = json.loads(json.dumps(IND[d["oracle"]](d["input"])))
    problems, worst = compare_documents(d["oracle"], d["expected"], got, d["tolerance"])
    assert problems == [], problems
    assert worst <= 1.0


def test_a_direct_4x4_inverse_fails_the_far_sliver_but_not_the_well_shaped_files():
    """The far sliver separates the two ways of forming beta (its reason for being a golden case)."""
    for name, should_fail in (("element_sliver_far.json", True), ("element_random_batch.json", False)):
        d = json.loads((HERE / name).read_text())
        got = json.loads(json.dumps(ind_el.element_oracle(d["input"], four_by_four=True)))
        problems, _ = compare_documents("element", d["expected"], got, d["tolerance"])
        assert bool(problems) == should_fail, (name, problems)


# ---- generated cases ------------------------------------------------------------------------

def element_case(kind, rng):
    """One generated element-oracle input of the given kind (the generator `ductile oracle conform` uses)."""
    return _element(kind, rng)[0]


def _rtol(kind):
    # slivers lose log10 cond(Dm) (up to 4) digits in beta; the floors carry the rest (docs/oracle-tolerance.md)
    return 1e-8 if kind == "sliver_far" else 1e-12


@pytest.mark.parametrize("kind", ["random", "large_rotation", "degenerate", "sliver_far"])
def test_independent_element_agrees_on_generated_cases(kind):
    rng = np.random.default_rng(["random", "large_rotation", "degenerate", "sliver_far"].index(kind) + 100)
    worst = 0.0
    for _ in range(20):
        doc = element_case(kind, rng)
        ours = json.loads(json.dumps(to_json(element_oracle(doc))))
        theirs = json.loads(json.dumps(ind_el.element_oracle(doc)))
        tol = default_tolerance("element", doc, ours, _rtol(kind))
        problems, w = compare_documents("element", ours, theirs, tol)
        assert problems == [], problems
        worst = max(worst, w)
    print(f"{kind}: largest difference {worst:.3g} of the allowed")


def mesh_case(kind, rng):
    """A 5-tet cube (8 nodes) or a 2x1x1 block of two cubes, deformed per kind."""
    from ductile_verification.cases.thesis import five_tet_cube

    cube = five_tet_cube(1.0)
    pts, tets = cube.points.copy(), cube.tets.copy()
    pts2 = np.vstack([pts, pts[[1, 3, 5, 7]] + [1, 0, 0]])
    if kind != "degenerate":
        pts = pts + 0.05 * rng.standard_normal(pts.shape)
    x = pts @ (np.eye(3) + 0.2 * rng.standard_normal((3, 3))).T
    if kind == "large_rotation":
        x = x @ _rot(rng).T
    if kind == "degenerate":               # symmetric: equal eigenvalues, undetermined directions
        x = pts * [1.0, 1.0, 1.2]
    if kind == "far":
        pts, x = pts + 1e3, x + [1e3, -2e3, 5e2]
    del pts2
    return pts, x, tets


@pytest.mark.parametrize("kind", ["random", "large_rotation", "degenerate", "far"])
def test_independent_separation_agrees_on_generated_cases(kind):
    rng = np.random.default_rng(["random", "large_rotation", "degenerate", "far"].index(kind) + 200)
    for _ in range(10):
        pts, x, tets = mesh_case(kind, rng)
        doc = {"points": pts.tolist(), "positions": x.tolist(), "tets": tets.tolist(),
               "velocities": (0.3 * rng.standard_normal(pts.shape)).tolist(),
               "material": _material(rng, plastic=kind != "degenerate")}
        if kind == "degenerate":
            del doc["velocities"]
        ours = separation_oracle(doc)
        theirs = json.loads(json.dumps(ind_sep.separation_oracle(doc)))
        problems, _ = compare_documents("separation", ours, theirs, default_tolerance("separation", doc, None))
        assert problems == [], problems
        if kind == "degenerate":
            assert not all(n["direction_determined"] for n in ours["nodes"])   # the case reaches the flag


def fracture_inputs(rng, n):
    """Random events: the gmsh cube (random node, random plane, snap and quality), translated far
    from the origin for half of them, and the 5-tet cube."""
    from ductile.io import read_mesh
    from ductile_verification.cases.thesis import five_tet_cube

    m = read_mesh(MESHES / "cube_coarse.msh")
    cube = five_tet_cube(1.0)
    out = []
    for i in range(n):
        pts, tets = (m.points, m.tets) if i % 3 else (cube.points, cube.tets)
        x = pts @ (np.eye(3) + 0.1 * rng.standard_normal((3, 3))).T
        if i % 2:
            pts, x = pts + [1e3, 2e2, -5e2], x @ _rot(rng).T + 1e3
        node = int(rng.integers(len(pts)))
        out.append({"points": pts.tolist(), "positions": x.tolist(), "velocities": rng.standard_normal(pts.shape).tolist(),
                    "tets": tets.tolist(), "node": node, "normal": rng.standard_normal(3).tolist(),
                    "snap": float(rng.choice([0.0, 0.05, 0.1, 0.3])),
                    "min_quality": float(rng.choice([0.0, 0.01, 0.05]))})
    return out


def test_independent_fracture_agrees_on_generated_cases():
    rng = np.random.default_rng(300)
    statuses = []
    for doc in fracture_inputs(rng, 24):
        ours = fracture_oracle(json.loads(json.dumps(doc)))
        theirs = json.loads(json.dumps(ind_fr.fracture_oracle(doc)))
        problems, _ = compare_documents("fracture", ours, theirs, {"rtol": 1e-12})
        assert problems == [], problems
        statuses.append(ours["status"])
    assert statuses.count("split") >= 12      # the generated events mostly split


# ---- ductile oracle compare ----------------------------------------------------------------

def _relabelled(doc, rng):
    """The same mesh with nodes and elements renumbered and each element's nodes rotated evenly."""
    n = len(doc["points"])
    perm = rng.permutation(n)                 # new node k is old node perm[k]
    new_of = np.argsort(perm)
    r = dict(doc)
    for k in ("points", "positions", "velocities"):
        if k in doc:
            r[k] = [doc[k][perm[j]] for j in range(n)]
    t = new_of[np.asarray(doc["tets"])][rng.permutation(len(doc["tets"]))]
    r["tets"] = t[:, [1, 2, 0, 3]].tolist()  # an even permutation keeps the orientation
    r["node"] = int(new_of[doc["node"]])
    return r


def _compare_cli(tmp_path, expected, actual):
    a, b = tmp_path / "expected.json", tmp_path / "actual.json"
    a.write_text(json.dumps(expected))
    b.write_text(json.dumps(actual))
    return subprocess.run([sys.executable, "-m", "ductile", "oracle", "compare", str(a), str(b)],
                          capture_output=True, text=True)


def test_compare_agrees_with_a_renumbered_input(tmp_path):
    rng = np.random.default_rng(5)
    golden = json.loads((HERE / "fracture_cube_coarse_plain.json").read_text())
    inp = golden["input"]
    out = _compare_cli(tmp_path, golden, fracture_oracle(_relabelled(inp, rng)))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "agree" in out.stdout


def test_compare_names_each_defect_of_a_wrong_remesh(tmp_path):
    golden = json.loads((HERE / "fracture_cube_coarse_plain.json").read_text())
    w = json.loads(json.dumps(golden["expected"]))
    node, copy = w["node"], w["copy"]
    e = w["element_side"].index(-1)                         # one element moved to the wrong side
    w["tets"][e] = [node if v == copy else v for v in w["tets"][e]]
    w["element_side"][e] = 1
    w["crack_faces"].pop(0)                                 # one crack face missing
    q = w["edge_nodes"][0]                                  # one node at the wrong edge parameter
    q["parameter"] += 0.01
    a, b, s = q["edge"][0], q["edge"][1], q["parameter"]
    for k in ("points", "positions", "velocities"):
        w[k][q["node"]] = ((1 - s) * np.array(w[k][a]) + s * np.array(w[k][b])).tolist()
    # a consistent document (else compare refuses it as malformed): its crack triangles from its points
    w["invariants"]["crack_triangles"] = np.asarray(w["points"])[np.asarray(w["crack_faces"])].tolist()
    out = _compare_cli(tmp_path, golden, w)
    assert out.returncode == 1, out.stdout + out.stderr
    text = out.stdout
    assert "1 expected elements missing in actual" in text and "side -1" in text   # the element
    assert "1 actual elements not expected" in text and "side 1" in text
    assert "1 expected crack faces missing in actual" in text                    # the face
    assert "at parameter" in text and f"expected {golden['expected']['edge_nodes'][0]['parameter']:.9g}" in text


@pytest.mark.parametrize("name, field", [("element_rigid_motion.json", "forces"),
                                         ("separation_cube5_stretched.json", "eigenvalues")])
def test_compare_cli_on_element_and_separation_outputs(tmp_path, name, field):
    golden = json.loads((HERE / name).read_text())
    theirs = json.loads(json.dumps(IND[golden["oracle"]](golden["input"])))
    out = _compare_cli(tmp_path, golden, theirs)
    assert out.returncode == 0 and "agree" in out.stdout, out.stdout + out.stderr
    key = "elements" if golden["oracle"] == "element" else "nodes"
    tol = golden["tolerance"]
    theirs[key][0][field][0] = np.asarray(theirs[key][0][field][0], float).ravel()[0] + 1e3 * (
        tol["atol"][field][0] + tol["rtol"]) if field == "eigenvalues" else \
        (np.asarray(theirs[key][0][field][0]) + 1e3 * tol["atol"][field][0] + 1.0).tolist()
    out = _compare_cli(tmp_path, golden, theirs)
    assert out.returncode == 1 and f"field '{field}'" in out.stdout, out.stdout + out.stderr
