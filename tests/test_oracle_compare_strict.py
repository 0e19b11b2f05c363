"""``ductile oracle compare`` is strict and numbering-free.

Strict: ACTUAL is validated against the output schema and the statements that tie its fields
together before anything is compared, so a malformed document "differs" (one finding naming the
first violation) instead of agreeing through numpy's negative indexing or float truncation; the
tolerance and ``--input`` are checked (exit 2). Numbering-free: a renumbered output agrees, also
where coincident nodes (a pre-existing crack) can only be told apart through the connectivity,
and the oracle's own result at a cut exactly at the middle of its edge with the quality bound
active does not depend on the numbering.
"""

import copy as _copy
import json
import subprocess
import sys

import numpy as np
import pytest

from ductile.oracle.compare import compare_documents
from ductile.oracle.fracture import fracture_oracle
from ductile.oracle.separation import separation_oracle
from ductile_verification.golden.generate import HERE

from independent import fracture as ind_fr

CUBE = json.loads((HERE / "fracture_cube_coarse_plain.json").read_text())
ONE = json.loads((HERE / "fracture_one_tet_two_cuts.json").read_text())


def _cmp(expected, actual, oracle="fracture", tol=None):
    return compare_documents(oracle, expected, actual, tol or {"rtol": 1e-12})


def _mut(doc, fn):
    d = _copy.deepcopy(doc)
    fn(d)
    return d


def _set(path, value):
    def fn(d):
        o = d
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value(o[path[-1]]) if callable(value) else value
    return fn


def _last_node(d):
    return len(d["points"]) - 1


# (name, mutation of a correct fracture output, text of the expected finding)
MALFORMED = [
    ("minus_one_in_tets", lambda d: d["tets"][0].__setitem__(0, -1), "tets[0][0]: must be >= 0"),
    ("minus_one_in_crack_faces", lambda d: d["crack_faces"][0].__setitem__(1, -1), "crack_faces[0][1]: must be >= 0"),
    ("copy_minus_one", _set(["copy"], -1), "copy: must be >= 0"),
    ("copy_out_of_range", lambda d: d.__setitem__("copy", len(d["points"])), "is not a copy of node"),
    ("node_truncated", _set(["node"], lambda v: v + 0.9), "node: expected an integer"),
    ("tets_index_out_of_range", lambda d: d["tets"][1].__setitem__(2, len(d["points"])),
     "tets[1]: node index outside"),
    ("edge_node_is_an_input_node", lambda d: d["edge_nodes"][0].__setitem__("node", 1),
     "edge_nodes: the listed nodes must be exactly those with node_origin -1"),
    ("edge_node_listed_twice", lambda d: d["edge_nodes"].append(dict(d["edge_nodes"][0])),
     "edge_nodes: a node is listed twice"),
    ("edge_node_off_its_edge", lambda d: d["points"][d["edge_nodes"][0]["node"]].__setitem__(0, 0.123456),
     "edge_nodes[0]: points of the node not"),
    ("edge_end_is_a_created_node", lambda d: d["edge_nodes"][0]["edge"].__setitem__(1, d["edge_nodes"][1]["node"]),
     "the ends must be two distinct input nodes"),
    ("degenerate_crack_triangle", lambda d: d["invariants"]["crack_triangles"][0].__setitem__(
        1, d["invariants"]["crack_triangles"][0][0]), "invariants.crack_triangles[0]: not the rest coordinates"),
    ("element_side_boolean", lambda d: d["element_side"].__setitem__(d["element_side"].index(1), True),
     "element_side["),
    ("element_side_wrong", lambda d: d["element_side"].__setitem__(d["element_side"].index(1), 0),
     "but the element uses the node"),
    ("element_parent_out_of_range", lambda d: d["element_parent"].__setitem__(0, 10 ** 6), "element_parent"),
    ("copy_with_status_unchanged", _set(["status"], "unchanged"), "null exactly when not split"),
    ("extra_key", _set(["extra"], 1), "unknown key 'extra'"),
]


@pytest.mark.parametrize("name, mutate, finding", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_fracture_output_differs_naming_the_violation(name, mutate, finding):
    bad = _mut(ONE["expected"], mutate)
    problems, worst = _cmp(ONE["expected"], bad)
    assert len(problems) == 1 and problems[0].startswith("ACTUAL is not a valid fracture output"), problems
    assert finding in problems[0], problems
    assert worst == np.inf


@pytest.mark.parametrize("field, value", [("element_parent", None), ("node_origin", None)])
def test_every_fracture_field_is_compared(field, value):
    """element_parent and node_origin: a consistent but wrong value differs."""
    d = _copy.deepcopy(CUBE["expected"])
    if field == "element_parent":
        # a created element said to come from another input element (itself its own parent)
        e = next(i for i, p in enumerate(d["element_parent"]) if p != i)
        d["element_parent"][e] = next(p for p in range(len(d["tets"])) if d["element_parent"][p] == p
                                      and p != d["element_parent"][e])
    else:
        d["node_origin"][d["copy"]] = d["copy"]     # the copy said to be an input node of its own
        d["copy"] = None
        d["status"] = "split"
    problems, _ = _cmp(CUBE["expected"], d)
    assert problems, field
    if field == "element_parent":
        assert any("parent nodes" in p for p in problems), problems


def _relabel_output(out, perm):
    """The same output with output node k renamed perm[k] (every index field and table)."""
    perm = np.asarray(perm)
    inv = np.argsort(perm)
    r = _copy.deepcopy(out)
    for k in ("points", "positions", "velocities"):
        r[k] = [out[k][inv[j]] for j in range(len(perm))]
    r["node_origin"] = [int(perm[o]) if o >= 0 else -1 for o in (out["node_origin"][inv[j]] for j in range(len(perm)))]
    r["tets"] = perm[np.asarray(out["tets"])].tolist()
    r["crack_faces"] = perm[np.asarray(out["crack_faces"], dtype=np.int64).reshape(-1, 3)].tolist()
    r["node"] = int(perm[out["node"]])
    r["copy"] = None if out["copy"] is None else int(perm[out["copy"]])
    r["edge_nodes"] = [{"node": int(perm[it["node"]]), "edge": [int(perm[v]) for v in it["edge"]],
                        "parameter": it["parameter"]} for it in out["edge_nodes"]]
    return r


def _pre_cracked():
    """Two tets on either side of face (1, 2, 3), with that face's nodes duplicated (5, 6, 7): a crack
    already there. Nodes 1 and 5 (2 and 6, 3 and 7) coincide in rest and world space."""
    pts = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [1, 1, 1.0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]
    return {"points": pts, "tets": [[0, 1, 2, 3], [5, 7, 6, 4]], "node": 1, "normal": [0.0, 1.0, -1.0],
            "snap": 0.0}


def test_swapped_coincident_nodes_agree():
    inp = _pre_cracked()
    out = json.loads(json.dumps(fracture_oracle(inp)))
    assert out["status"] == "split"
    n = len(out["points"])
    perm = np.arange(n)
    perm[[2, 6]] = [6, 2]          # swap the labels of two coincident nodes (and so of their rows)
    perm[[3, 7]] = [7, 3]
    problems, worst = _cmp(out, _relabel_output(out, perm))
    assert problems == [] and worst == 0.0, problems
    # ... and a real difference between them is still seen: node 6's element taken by node 2
    wrong = _copy.deepcopy(out)
    wrong["tets"] = [[2 if v == 6 else v for v in t] for t in out["tets"]]
    problems, _ = _cmp(out, wrong)
    assert problems


def _octahedron(perm):
    """The 8-tet octahedral star of node 0 (vertices +-e_x, +-e_y, +-e_z), its 6 vertices renamed by perm."""
    V = [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    tets = [[0, sx, sy, sz] for sx in (1, 2) for sy in (3, 4) for sz in (5, 6)]
    p = np.r_[0, 1 + np.asarray(perm)]
    new_of = np.argsort(p)
    return {"points": [V[p[j]] for j in range(7)], "tets": new_of[np.asarray(tets)].tolist(), "node": 0,
            "normal": [1, -1, 0], "snap": 0.0, "min_quality": 0.3}


def test_the_half_way_snap_tie_does_not_depend_on_the_numbering():
    """Cuts at s = 1/2 exactly with the quality bound active: the near end is the end with the
    lexicographically smaller rest point (docs/oracle-fracture.md step 4); before, 19 of these 21
    numberings gave another mesh than the first."""
    rng = np.random.default_rng(0)
    ref = json.loads(json.dumps(fracture_oracle(_octahedron(np.arange(6)))))
    for _ in range(21):
        doc = _octahedron(rng.permutation(6))
        for impl in (fracture_oracle, ind_fr.fracture_oracle):
            problems, _ = _cmp(ref, json.loads(json.dumps(impl(json.loads(json.dumps(doc))))))
            assert problems == [], (impl.__module__, problems)


def _cli(tmp_path, expected, actual, *extra):
    a, b = tmp_path / "e.json", tmp_path / "a.json"
    a.write_text(json.dumps(expected))
    b.write_text(json.dumps(actual))
    return subprocess.run([sys.executable, "-m", "ductile", "oracle", "compare", str(a), str(b), *extra],
                          capture_output=True, text=True)


def test_cli_refuses_bad_tolerances_and_a_foreign_input(tmp_path):
    g = json.loads((HERE / "element_uniaxial.json").read_text())
    for rtol in ("-1", "nan", "inf"):
        out = _cli(tmp_path, g, g["expected"], "--rtol", rtol)
        assert out.returncode == 2 and "--rtol: must be a finite number >= 0" in out.stderr, out.stderr
    other = _copy.deepcopy(g["input"])
    other["material"]["lambda"] *= 100          # another material: its floors are 100x larger
    (tmp_path / "other.json").write_text(json.dumps(other))
    out = _cli(tmp_path, g, g["expected"], "--input", str(tmp_path / "other.json"))
    assert out.returncode == 2 and "not the input of the golden file EXPECTED" in out.stderr, out.stderr
    # a bare EXPECTED with a foreign input: ductile's oracle on it does not give EXPECTED (exit 2), so a
    # 50 % stress error cannot hide behind that input's floors
    wrong = _copy.deepcopy(g["expected"])
    wrong["elements"][0]["stress"][0][0] *= 1.5
    out = _cli(tmp_path, g["expected"], wrong, "--input", str(tmp_path / "other.json"))
    assert out.returncode == 2 and "does not give EXPECTED" in out.stderr, out.stderr
    (tmp_path / "own.json").write_text(json.dumps(g["input"]))
    out = _cli(tmp_path, g["expected"], wrong, "--input", str(tmp_path / "own.json"))
    assert out.returncode == 1 and "field 'stress'" in out.stdout, out.stdout
    bad = _copy.deepcopy(g)
    bad["tolerance"]["atol"]["stress"] = -1.0
    out = _cli(tmp_path, bad, g["expected"])
    assert out.returncode == 2 and "tolerance.atol.stress: floors must be finite numbers >= 0" in out.stderr


def test_separation_flag_must_be_a_boolean():
    g = json.loads((HERE / "separation_cube5_stretched.json").read_text())
    bad = _copy.deepcopy(g["expected"])
    bad["nodes"][0]["direction_determined"] = "yes"
    problems, _ = _cmp(g["expected"], bad, "separation", g["tolerance"])
    assert problems and "nodes[0].direction_determined: expected a boolean" in problems[0], problems


def _stress_case():
    g = json.loads((HERE / "separation_cube5_stretched.json").read_text())
    inp = dict(g["input"], criterion="stress")
    inp["material"] = dict(inp["material"], fracture_stress=1.0e3)
    return g, inp, json.loads(json.dumps(separation_oracle(inp)))


@pytest.mark.parametrize("mutation", ["a_proj_doubled", "a_proj_deleted", "stress_measure_doubled",
                                      "stress_measure_deleted"])
def test_stress_criterion_fields_are_compared(mutation):
    g, inp, out = _stress_case()
    i = next(k for k, n in enumerate(out["nodes"]) if n["direction_determined"] and n["stress_defined"])
    bad = _copy.deepcopy(out)
    field, how = mutation.rsplit("_", 1)
    if how == "doubled":
        bad["nodes"][i][field] *= 2
    else:
        del bad["nodes"][i][field]
    from ductile.oracle.compare import default_tolerance

    tol = default_tolerance("separation", inp, out)
    assert compare_documents("separation", out, out, tol)[0] == []
    problems, _ = compare_documents("separation", out, bad, tol)
    assert problems and field in problems[0], problems


def test_a_node_without_area_gets_null_and_a_flag_not_nan(tmp_path):
    """A single tet plus an unused node, criterion "stress": a_proj = 0 is a valid input (exit 0),
    stress_measure null and stress_defined false there, strict JSON, no warning."""
    doc = {"points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]],
           "positions": [[0, 0, 0], [1.2, 0.1, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]], "tets": [[0, 1, 2, 3]],
           "material": {"lambda": 1e4, "mu": 2e4, "fracture_stress": 1.0}, "criterion": "stress"}
    p = tmp_path / "in.json"
    p.write_text(json.dumps(doc))
    out = subprocess.run([sys.executable, "-W", "error", "-m", "ductile", "oracle", "separation", str(p)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    nodes = json.loads(out.stdout)["nodes"]
    assert nodes[4]["a_proj"] == 0.0 and nodes[4]["stress_measure"] is None and nodes[4]["stress_defined"] is False
    for n in nodes:
        assert n["stress_defined"] is (n["a_proj"] > 0)
        assert (n["stress_measure"] is None) is (not n["stress_defined"])
