"""``ductile oracle cohesive``: the law at the points of face pairs, against the verification case's
law written out independently (scalar Python), conservation laws, and a tolerance rule that catches a
1 % error in every field of the golden file (docs/oracle-cohesive.md)."""

import json

import numpy as np
import pytest

from ductile.cli import main
from ductile.oracle.cohesive import cohesive_oracle
from ductile.oracle.compare import compare_documents
from ductile_verification.cases.cohesive import LAW, SIZE, law_reference, paths
from ductile_verification.golden.generate import HERE

GOLDEN = json.loads((HERE / "cohesive_pairs.json").read_text())
LAW_IN = {"sigma_c": LAW.sigma_c, "fracture_energy": LAW.fracture_energy, "shear_factor": LAW.shear_factor,
          "penalty": LAW.penalty, "young": LAW.young, "size": SIZE}
TRI = np.array([[0.0, 0.0, 0.0], [0.031, 0.004, 0.0], [0.009, 0.027, 0.0]])


def _run(pairs, law=LAW_IN):
    return json.loads(json.dumps(_plain(cohesive_oracle({"law": law, "pairs": pairs}))))


def _plain(doc):
    from ductile.oracle._json import to_json

    return to_json(doc)


def _pair(d, kappa):
    second = TRI[[0, 2, 1]]
    return {"first": {"rest": TRI.tolist(), "position": TRI.tolist(), "kappa": [kappa] * 3},
            "second": [{"rest": second.tolist(), "position": (second + d).tolist(), "kappa": [kappa] * 3}]}


@pytest.mark.parametrize("name", list(paths()))
def test_oracle_follows_the_reference_law_along_every_path(name):
    """The verification case's paths, one oracle call per step with the history carried over from the
    last output: the first face's traction at each point equals ``law_reference`` (scalar Python, written
    apart from the kernels). Tolerance 1e-12 of sigma_c, stated before measuring: a rigid opening is the
    same at every point up to the rounding of one barycentric interpolation of coordinates ~0.03 m
    (~1e-17 m, times k = 2.5e9 Pa/m: ~1e-7 Pa = 1e-12 sigma_c) and a few dozen operations of the law."""
    k = LAW.penalty * LAW.young / SIZE
    kappa_ref, kappa = 0.0, 0.0
    worst = 0.0
    for d in paths()[name]:
        out = _run([_pair(d, kappa)])["pairs"][0]
        t_ref, kappa_ref = law_reference(d, kappa_ref, LAW, k)
        pts = out["first"]["points"]
        got = np.array([q["traction"] for q in pts])
        worst = max(worst, float(np.abs(got - t_ref).max()) / LAW.sigma_c)
        kappa = pts[0]["kappa"]
        assert abs(kappa - kappa_ref) <= 1e-12 * LAW.delta_c
    assert worst <= 1e-12, worst


def test_subdivided_side_conserves_momentum_and_area():
    """The pair whose second side is three faces: the weights of all points sum to the first face's
    area (each side carries half, docs/method.md §18.1) and the forces of the two sides are equal and
    opposite (f = -O^T w t, each row of O sums to zero). Tolerance 1e-12 relative: sums of 12 and 9
    terms of one size."""
    pair = GOLDEN["expected"]["pairs"][-1]
    assert len(pair["second"]) == 3
    faces = [pair["first"], *pair["second"]]
    area = 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    w = sum(q["weight"] for f in faces for q in f["points"])
    assert abs(w - area) <= 1e-12 * area
    f1 = np.sum(pair["first"]["forces"], axis=0)
    f2 = sum(np.sum(f["forces"], axis=0) for f in pair["second"])
    assert np.abs(f1 + f2).max() <= 1e-12 * np.abs(f1).max()


def test_dissipation_past_delta_c_is_the_rest_of_g_c():
    """From kappa = delta_c / 2 to past delta_c a point dissipates G_c - D(delta_c / 2), with
    D(kappa) = (kappa sigma_c - delta_0 T(kappa)) / 2 written out here; over the pair the area times
    that. Tolerance 1e-12 relative: a sum of six products."""
    dc, sc = LAW.delta_c, LAW.sigma_c
    k = LAW.penalty * LAW.young / SIZE
    d0 = sc / k
    D_half = 0.5 * (0.5 * dc * sc - d0 * sc * (dc - 0.5 * dc) / (dc - d0))
    area = 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    out = _run([_pair([0, 0, 1.3 * dc], 0.5 * dc)])["pairs"][0]
    want = area * (LAW.fracture_energy - D_half)
    assert abs(out["dissipation_increment"] - want) <= 1e-12 * want
    assert all(q["dissipation_density"] == pytest.approx(LAW.fracture_energy, rel=1e-12)
               for q in out["first"]["points"])


def _scaled(doc, field, factor):
    d = json.loads(json.dumps(doc))
    for p in d["pairs"]:
        if field in p:
            p[field] *= factor
        for f in [p["first"], *p["second"]]:
            if field == "forces":
                f["forces"] = (np.asarray(f["forces"]) * factor).tolist()
            for q in f["points"]:
                if field in q:
                    q[field] = (np.asarray(q[field]) * factor).tolist()
    return d


FIELDS = ["rest_point", "weight", "twin_barycentric", "opening", "normal", "effective_opening", "kappa", "traction",
          "stored_energy_density", "contact_energy_density", "dissipation_density", "forces", "stored_energy",
          "contact_energy", "dissipation_increment"]


@pytest.mark.parametrize("field", FIELDS)
def test_a_one_percent_error_in_any_field_of_the_golden_file_is_caught(field):
    """Every numeric field scaled by 1.01 differs (its nonzero entries are far above their floors:
    the floors are ~1e-12 of the terms, docs/oracle-cohesive.md), and by 1 + 1e-13 (a tenth of the
    stated rtol) agrees."""
    exp, tol = GOLDEN["expected"], GOLDEN["tolerance"]
    assert compare_documents("cohesive", exp, exp, tol)[0] == []
    problems, worst = compare_documents("cohesive", exp, _scaled(exp, field, 1.01), tol)
    assert problems and f"'{field}'" in problems[0] and worst > 1
    assert compare_documents("cohesive", exp, _scaled(exp, field, 1 + 1e-13), tol)[0] == []


def test_exact_fields_and_malformed_outputs_differ():
    exp, tol = GOLDEN["expected"], GOLDEN["tolerance"]
    d = json.loads(json.dumps(exp))
    d["pairs"][0]["first"]["points"][1]["facing"] = not d["pairs"][0]["first"]["points"][1]["facing"]
    assert "field 'facing' point 1" in compare_documents("cohesive", exp, d, tol)[0][0]
    d = json.loads(json.dumps(exp))
    d["pairs"][-1]["first"]["points"][0]["twin"] = 5
    assert "field 'twin'" in compare_documents("cohesive", exp, d, tol)[0][0]
    d = json.loads(json.dumps(exp))
    d["pairs"][0]["first"]["points"][0]["facing"] = "yes"
    assert "not a valid cohesive output" in compare_documents("cohesive", exp, d, tol)[0][0]
    d = json.loads(json.dumps(exp))
    del d["pairs"][2]
    assert compare_documents("cohesive", exp, d, tol)[0] == ["8 pairs, expected 9"]


def test_cli_reproduces_the_golden_file_and_refuses_bad_pairs_in_one_line(tmp_path, capsys):
    def _cli(doc):
        (tmp_path / "in.json").write_text(json.dumps(doc))
        rc = main(["oracle", "cohesive", str(tmp_path / "in.json")])
        out = capsys.readouterr()
        return rc, out.out, out.err

    rc, out, err = _cli(GOLDEN["input"])
    assert rc == 0, err
    assert compare_documents("cohesive", GOLDEN["expected"], json.loads(out), GOLDEN["tolerance"])[0] == []
    off = _pair([0, 0, 1e-4], 0.0)
    off["second"][0]["rest"] = (np.asarray(off["second"][0]["rest"]) + [0.05, 0, 0]).tolist()
    rc, out, err = _cli({"law": LAW_IN, "pairs": [off]})
    assert rc == 2 and err.count("\n") == 1 and "pairs[0].first: its Gauss point 0" in err and "not a pair" in err
    flat = _pair([0, 0, 0], 0.0)
    flat["first"]["rest"][2] = [0.062, 0.008, 0.0]
    rc, out, err = _cli({"law": LAW_IN, "pairs": [flat]})
    assert rc == 2 and "pairs[0].first.rest: degenerate rest triangle" in err
    rc, out, err = _cli({"law": {**LAW_IN, "penalty": 1e-3}, "pairs": []})
    assert rc == 2 and err.startswith("ductile oracle cohesive: error: law:") and "cohesive_penalty" in err
    rc, out, err = _cli({"law": LAW_IN, "pairs": [_pair([0, 0, 0], -1.0)]})
    assert rc == 2 and "pairs[0].first.kappa[0]: must be >= 0" in err
