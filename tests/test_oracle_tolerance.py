"""The tolerances bind: in every golden file a 1 % error of any field of any element, node or
event is caught, and an error of 0.1x the allowed difference passes. Exempt (docs/oracle-tolerance.md):
entries that vanish, i.e. whose largest |value| is below 1e-9 of the entry's natural scale (plastic
strain of a brittle material, the strain rate at rest, the compressive part of a pure tension, every
strain of a rigid motion): 1 % of rounding noise is rounding noise."""

import copy
import json

import numpy as np
import pytest

from ductile.oracle.compare import compare_documents
from ductile_verification.golden.generate import HERE

ELEMENT = sorted(HERE.glob("element_*.json"))
SEPARATION = sorted(HERE.glob("separation_*.json"))
FRACTURE = sorted(HERE.glob("fracture_*.json"))
#: which natural scale each element field has (the value of that field for a unit strain or rate)
GROUP = {"F": "F", "strain": "strain", "plastic_strain": "strain", "elastic_strain": "strain",
         "strain_rate": "rate", "stress": "stress", "stress_tensile": "stress", "stress_compressive": "stress",
         "forces": "force", "forces_tensile": "force", "forces_compressive": "force", "volume": "volume",
         "beta": "beta"}


def _load(p):
    return json.loads(p.read_text())


def _scales(inp, e):
    """Natural scales of element e, from its input only (independent of the tolerance)."""
    m = inp["material"]
    rest, pos, vel = (np.asarray(inp["elements"][e][k], float) for k in ("rest", "position", "velocity"))
    Dm = (rest[1:] - rest[0]).T
    B = np.linalg.inv(Dm)
    b = np.abs(B).max()
    vol = abs(np.linalg.det(Dm)) / 6
    F = np.abs(pos.T).max() * b + 1.0
    k = 3 * m["lambda"] + 2 * m["mu"] + 3 * m.get("phi", 0) + 2 * m.get("psi", 0)
    return {"F": F, "strain": max(1.0, F * F), "rate": np.abs(vel).max() * b * F, "stress": k * max(1.0, F * F),
            "force": k * max(1.0, F * F) * vol * b * F, "volume": vol, "beta": 1.0}


def _vanishes(value, scale):
    return float(np.abs(np.asarray(value, float)).max()) <= 1e-9 * scale


@pytest.mark.parametrize("path", ELEMENT, ids=lambda p: p.stem)
def test_element_one_percent_is_caught_and_a_tenth_of_the_allowed_passes(path):
    d = _load(path)
    exp, tol = d["expected"], d["tolerance"]
    exempt = []
    for k in GROUP:
        for e in range(len(exp["elements"])):
            g = copy.deepcopy(exp)
            g["elements"][e][k] = (np.asarray(exp["elements"][e][k], float) * 1.01).tolist()
            if k == "volume":
                g["elements"][e][k] = float(g["elements"][e][k])
            caught = bool(compare_documents("element", exp, g, tol)[0])
            if _vanishes(exp["elements"][e][k], _scales(d["input"], e)[GROUP[k]]):
                exempt.append((k, e))
            else:
                assert caught, (path.name, k, e)
    # 0.1x the allowed difference on every entry of every field at once: agrees
    g = copy.deepcopy(exp)
    rtol = tol["rtol"]
    for k in GROUP:
        E = np.array([el[k] for el in exp["elements"]], float)
        a = np.broadcast_to(np.asarray(tol["atol"].get(k, 0.0), float), (len(E),))
        for part in ([slice(None)] if k != "beta" else [np.s_[..., :3], np.s_[..., 3]]):
            s = tol.get("rtol_fields", {}).get(k, rtol) * np.abs(E[part]).max()
            E[part] = E[part] + 0.1 * (s + a.reshape((-1,) + (1,) * (E[part].ndim - 1)))
        for e, el in enumerate(g["elements"]):
            el[k] = float(E[e]) if k == "volume" else E[e].tolist()
    problems, worst = compare_documents("element", exp, g, tol)
    # (the subtraction of two numbers 1e13 times larger than their difference rounds it by ~1e-3)
    assert problems == [] and 0.05 < worst <= 0.11, (problems, worst)
    # the slivers: their stated rtol, not a floor, is what allows a difference of F
    if "sliver" in path.name:
        assert tol["rtol"] * np.abs(exp["elements"][0]["F"]).max() > 10 * tol["atol"]["F"][0]


@pytest.mark.parametrize("path", SEPARATION, ids=lambda p: p.stem)
def test_separation_one_percent_is_caught(path):
    d = _load(path)
    exp, tol = d["expected"], d["tolerance"]
    # natural scale: the nodal force a strain of one produces, max_e (3 lambda + 2 mu) vol_e |B_e|
    m, P = d["input"]["material"], np.asarray(d["input"]["points"], float)
    Dm = np.swapaxes(P[np.asarray(d["input"]["tets"])][:, 1:] - P[np.asarray(d["input"]["tets"])][:, :1], 1, 2)
    z = float(((3 * m["lambda"] + 2 * m["mu"]) * np.abs(np.linalg.det(Dm)) / 6
               * np.abs(np.linalg.inv(Dm)).max(axis=(1, 2))).max())
    for i, n in enumerate(exp["nodes"]):
        for k in ("separation", "eigenvalues"):
            g = copy.deepcopy(exp)
            g["nodes"][i][k] = (np.asarray(n[k]) * 1.01).tolist()
            caught = bool(compare_documents("separation", exp, g, tol)[0])
            # exempt: a node whose tensor vanishes (rigid motion: below 1e-9 of the force scale)
            assert caught or np.abs(n[k]).max() <= 1e-9 * z, (path.name, k, i)
        g = copy.deepcopy(exp)
        g["nodes"][i]["direction_determined"] = not n["direction_determined"]
        assert compare_documents("separation", exp, g, tol)[0], (path.name, i)


@pytest.mark.parametrize("path", FRACTURE, ids=lambda p: p.stem)
def test_fracture_one_percent_is_caught(path):
    d = _load(path)
    exp, tol = d["expected"], d["tolerance"]
    for k in ("points", "positions", "velocities"):
        g = copy.deepcopy(exp)
        g[k] = (np.asarray(exp[k]) * 1.01).tolist()
        g["invariants"]["crack_triangles"] = np.asarray(g["points"])[np.asarray(g["crack_faces"], int)].tolist() \
            if g["crack_faces"] else []
        if not np.abs(np.asarray(exp[k])).max() == 0:
            assert compare_documents("fracture", exp, g, tol)[0], (path.name, k)
    for k in ("crack_area",):
        if exp["invariants"][k] > 0:
            g = copy.deepcopy(exp)
            g["invariants"][k] *= 1.01
            assert compare_documents("fracture", exp, g, tol)[0], (path.name, k)
    for side in ("positive", "total"):
        for inv in ("volume", "mass"):
            g = copy.deepcopy(exp)
            g["invariants"][inv][side] *= 1.01
            assert compare_documents("fracture", exp, g, tol)[0], (path.name, inv, side)
