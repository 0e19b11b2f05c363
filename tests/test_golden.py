"""Golden vectors: regenerating them gives the committed files (no drift), and the
committed expectations agree with independent references (exact rationals, the
plasticity formulas written out here, closed forms)."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ductile_verification.references.exact import element_exact
from ductile_verification.golden.generate import HERE, compare, compare_fracture, drift, generate, trace_docs

FILES = sorted(HERE.glob("element_*.json"))
FRACTURE_FILES = sorted(HERE.glob("fracture_*.json"))
ALL = sorted(HERE.glob("*.json"))


def _load(p):
    return json.loads(Path(p).read_text())


def test_files_match_generator():
    docs = generate()
    assert sorted(docs) == [p.name for p in ALL]
    for p in ALL:
        old, new = _load(p), docs[p.name]
        assert old["input"] == new["input"], p.name
        # the file's own tolerance (1e-12 relative; 1e-9 for the sliver and the trace) is the drift bound
        assert drift(old, new)[0] == [], p.name


def test_trace_repeats_bit_for_bit():
    """Project rule: ties and signs are decided deterministically, so runs repeat exactly."""
    a, b = trace_docs(), trace_docs()
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    steps = a["trace_thesis_cube.json"]["expected"]["steps"]
    assert steps[-1]["n_elements"] > 5 and any(e.get("kind") == "fracture" for s in steps for e in s["events"])


def test_check_cli_passes():
    out = subprocess.run([sys.executable, "-m", "verification.golden.generate", "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_elastic_parts_equal_exact_rationals(path):
    d = _load(path)
    m = d["input"]["material"]
    rtol = d["tolerance"]["rtol"]
    plastic = any("plastic_strain" in e for e in d["input"]["elements"])
    for i, (e_in, e_out) in enumerate(zip(d["input"]["elements"], d["expected"]["elements"])):
        ex = element_exact(np.array(e_in["rest"]), np.array(e_in["position"]), m["lambda"], m["mu"])
        # exactly computed volume, F and strain; rounding of ~1e-15 is far inside rtol plus the element's floors
        atol = {k: v[i] for k, v in d["tolerance"]["atol"].items()}
        assert abs(e_out["volume"] - ex["volume"]) <= rtol * ex["volume"]
        for k in ("F", "strain"):
            scale = max(np.abs(ex[k]).max(), 1.0 if k == "strain" else 0.0)
            assert np.abs(np.array(e_out[k]) - ex[k]).max() <= rtol * scale + atol[k], (path.name, k)
        beta = np.array(e_out["beta"])
        M = np.vstack([np.array(e_in["rest"]).T, np.ones(4)])
        assert np.abs(beta @ M - np.eye(4)).max() <= rtol * np.abs(M).max() * np.abs(beta).max()
        if m["phi"] == 0 and m["psi"] == 0 and not plastic:
            s = (m["lambda"] + m["mu"]) * max(1.0, np.abs(ex["strain"]).max())
            assert np.abs(np.array(e_out["stress"]) - ex["stress"]).max() <= rtol * s + atol["stress"]
            fs = 0.5 * ex["volume"] * s * np.abs(ex["F"]).max() * np.abs(ex["B"]).max()
            assert np.abs(np.array(e_out["forces"]) - ex["forces"]).max() <= rtol * fs * 10 + atol["forces"]


def test_split_identities_hold_in_every_file():
    for p in FILES:
        for e in _load(p)["expected"]["elements"]:
            s, sp, sm = (np.array(e[k]) for k in ("stress", "stress_tensile", "stress_compressive"))
            sc = max(np.abs(s).max(), 1e-300)
            # sigma+ + sigma- = sigma, sigma+ PSD, sigma- NSD (eigen-decomposition rounding, 1e-12 of |sigma|)
            assert np.abs(sp + sm - s).max() <= 1e-12 * sc
            assert np.linalg.eigvalsh(sp).min() >= -1e-12 * sc and np.linalg.eigvalsh(sm).max() <= 1e-12 * sc
            f, fp, fm = (np.array(e[k]) for k in ("forces", "forces_tensile", "forces_compressive"))
            assert np.abs(fp + fm - f).max() <= 1e-12 * max(np.abs(f).max(), np.abs(fp).max(), 1e-300)


def test_plastic_file_follows_the_formulas():
    """docs/method.md §8.2 written out independently, element by element."""
    d = _load(HERE / "element_plastic.json")
    g1, g2 = d["input"]["material"]["elastic_limit"], d["input"]["material"]["plastic_limit"]
    regimes = []
    for e_in, e_out in zip(d["input"]["elements"], d["expected"]["elements"]):
        eps = np.array(e_out["strain"])
        ep = np.array(e_in["plastic_strain"])
        ee = eps - ep
        dev = ee - np.trace(ee) / 3 * np.eye(3)
        n = np.linalg.norm(dev)
        if n > g1:
            t = ep + (n - g1) / n * dev
            new = t * min(1.0, g2 / np.linalg.norm(t))
            regimes.append("cap" if np.linalg.norm(t) > g2 else "yield")
        else:
            new = ep
            regimes.append("elastic")
        got = np.array(e_out["plastic_strain"])
        assert np.abs(got - new).max() <= 1e-12 * max(np.abs(new).max(), 1.0)  # 1e-12 at strains >= 0.05
        assert abs(np.trace(got) - np.trace(ep)) <= 1e-14  # increments are deviatoric
        assert np.abs(np.array(e_out["elastic_strain"]) - (eps - got)).max() <= 1e-14
    # the file exercises every regime of the plastic update (docs/method.md §8.4)
    assert regimes == ["elastic", "yield", "yield", "cap", "cap", "yield"]


@pytest.mark.skipif(importlib.util.find_spec("ductile.oracle.element") is None,
                    reason="the element oracle is not in this build")
@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_element_oracle_reproduces_golden(path):
    d = _load(path)
    out = subprocess.run([sys.executable, "-m", "ductile", "oracle", "element", "-"],
                         input=json.dumps(d["input"]), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert compare(d["expected"], json.loads(out.stdout), d["tolerance"]) == []


#: (status, elements, nodes) each canonical case must give, derived by hand from the rules of
#: docs/oracle-fracture.md: every cut edge adds a node and splits every element around it in two,
#: a split adds the copy of the failing node.
CANONICAL = {
    "fracture_one_tet_two_cuts.json": ("split", 3, 4 + 2 + 1),          # 2 bisections of one tet: 3 tets
    "fracture_one_tet_snapped.json": ("split", 2, 4 + 1 + 1),           # node 2 snapped: 1 bisection
    "fracture_one_tet_node_and_edge.json": ("split", 2, 4 + 1 + 1),     # through node 1 and edge (2,3)
    "fracture_one_tet_through_face.json": ("unchanged", 1, 4),
    "fracture_one_tet_misses.json": ("unchanged", 1, 4),
    "fracture_two_tets_node_off_face.json": ("split", 6, 5 + 2 + 1),    # both cut edges are shared: 3 + 3
    "fracture_two_tets_node_on_face.json": ("split", 5, 5 + 2 + 1),
    "fracture_one_tet_quality_bound.json": ("split", 2, 4 + 1 + 1),     # one cut's near end snapped by quality
    "fracture_one_tet_negative_orientation.json": ("split", 3, 4 + 2 + 1),  # as two_cuts once reoriented
}


def test_snap_and_quality_bound_change_the_cube_event():
    """The snap and quality-bound cases must exercise their rule: each differs from the plain event."""
    plain = _load(HERE / "fracture_cube_coarse_plain.json")["expected"]
    for name in ("fracture_cube_coarse_snap_03.json", "fracture_cube_coarse_quality_005.json"):
        o = _load(HERE / name)["expected"]
        assert o["status"] == plain["status"] == "split"
        # fewer cut edges: every removed cut removes one edge node and at least one bisection
        assert len(o["edge_nodes"]) < len(plain["edge_nodes"]) and len(o["tets"]) < len(plain["tets"]), name


def _lumped(points, tets, vel):
    x = np.asarray(points)[np.asarray(tets)]
    vol = np.linalg.det(np.swapaxes(x[:, 1:] - x[:, :1], 1, 2)) / 6
    m = np.bincount(np.asarray(tets).ravel(), weights=np.repeat(np.abs(vol) / 4, 4), minlength=len(points))
    return vol, m, (m[:, None] * np.asarray(vel)).sum(0), (m[:, None] * np.asarray(points)).sum(0)


@pytest.mark.parametrize("path", FRACTURE_FILES, ids=lambda p: p.stem)
def test_fracture_golden_invariants(path):
    d = _load(path)
    i, o = d["input"], d["expected"]
    if path.name in CANONICAL:
        assert (o["status"], len(o["tets"]), len(o["points"])) == CANONICAL[path.name]
    vin = i.get("velocities", np.zeros_like(np.asarray(i["points"])).tolist())
    v0, m0, p0, c0 = _lumped(i["points"], i["tets"], vin)
    v1, m1, p1, c1 = _lumped(o["points"], o["tets"], o["velocities"])
    assert (v1 > 0).all()  # never a zero or negative volume
    # volume, mass, momentum and centre of mass unchanged (docs/method.md §7.13), to rounding (1e-12 relative)
    assert abs(m1.sum() - m0.sum()) <= 1e-12 * m0.sum()
    assert np.abs(p1 - p0).max() <= 1e-12 * max(np.abs(m0[:, None] * np.asarray(vin)).sum(), 1e-300)
    assert np.abs(c1 - c0).max() <= 1e-12 * np.abs(m0[:, None] * np.asarray(i["points"])).sum()
    # conforming: every face shared by at most two elements
    t = np.asarray(o["tets"])
    faces = np.sort(t[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    assert counts.max() <= 2
    # copies sit where their originals are; new edge nodes lie between input nodes
    org = np.asarray(o["node_origin"])
    P = np.asarray(o["points"])
    cp = np.flatnonzero(org >= 0)
    assert np.array_equal(P[cp], np.asarray(i["points"])[org[cp]])
    if o["status"] == "split":
        n = i["node"]
        copy = int(np.flatnonzero(org == n)[-1])
        assert copy != n
        # the two copies are used by elements on opposite sides of the plane only
        pos = np.asarray(o["positions"])
        side = (pos - pos[n]) @ np.asarray(i["normal"], float)
        cen = lambda e: side[t[e]].sum()  # noqa: E731
        a = [e for e in range(len(t)) if n in t[e]]
        b = [e for e in range(len(t)) if copy in t[e]]
        assert a and b and all(cen(e) >= 0 for e in a) and all(cen(e) <= 0 for e in b)


@pytest.mark.skipif(importlib.util.find_spec("ductile.oracle.fracture") is None,
                    reason="the fracture oracle is not in this build")
@pytest.mark.parametrize("path", FRACTURE_FILES, ids=lambda p: p.stem)
def test_fracture_oracle_reproduces_golden(path):
    d = _load(path)
    out = subprocess.run([sys.executable, "-m", "ductile", "oracle", "fracture", "-"],
                         input=json.dumps(d["input"]), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert compare_fracture(d["expected"], json.loads(out.stdout), d["tolerance"]["rtol"]) == []


def test_check_prints_a_summary():
    out = subprocess.run([sys.executable, "-m", "verification.golden.generate", "--check"],
                         capture_output=True, text=True)
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith(f"checked {len(ALL)} golden files: {len(ALL)} agree, 0 differ; largest drift "), last


def test_check_reports_drift_beyond_the_tolerance(tmp_path):
    """A committed number moved by 10x its allowed difference is reported with the file and field."""
    import shutil

    for p in ALL:
        shutil.copy(p, tmp_path / p.name)
    d = _load(tmp_path / "element_uniaxial.json")
    e = d["expected"]["elements"][0]
    e["stress"][0][0] += 10 * (d["tolerance"]["rtol"] * abs(e["stress"][0][0]) + d["tolerance"]["atol"]["stress"][0])
    (tmp_path / "element_uniaxial.json").write_text(json.dumps(d))
    out = subprocess.run([sys.executable, "-m", "verification.golden.generate", "--check", "--dir", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 1
    assert "element_uniaxial.json: drift: field 'stress' element 0" in out.stdout
    assert f"{len(ALL) - 1} agree, 1 differ" in out.stdout


def test_trace_records_the_initial_mesh_and_decisions_far_from_ties():
    from ductile_verification.cases.thesis import TOUGHNESS
    from ductile_verification.golden.generate import _run_trace, trace_gaps

    d = _load(HERE / "trace_thesis_cube.json")
    inp = d["input"]
    # the initial connectivity references only the 8 initial nodes (the old file held final ids)
    assert len(inp["points"]) == 8 and len(inp["initial_tets"]) == 5
    assert sorted({v for t in inp["initial_tets"] for v in t}) == list(range(8))
    assert len(inp["driven_velocities"]) == 8
    steps = d["expected"]["steps"]
    n_before = [8] + [s["n_nodes"] for s in steps[:-1]]
    assert [len(s["largest_eigenvalues"]) for s in steps] == n_before   # every node at each detection
    # every decision at least 1e-6 (relative) from a tie, recomputed from a fresh run
    _, _, _, records = _run_trace()
    assert trace_gaps(records, TOUGHNESS) >= 1e-6
