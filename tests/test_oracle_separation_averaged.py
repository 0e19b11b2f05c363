"""``ductile oracle separation`` with ``averaging_radius``: the averaged stress measure of the stress
criterion (docs/method.md §16.4, docs/oracle-separation.md) beside the existing fields."""

import json

import numpy as np
import pytest

from ductile.errors import OracleInputError
from ductile.io import read_mesh
from ductile.oracle.compare import compare_documents, default_tolerance
from ductile.oracle.separation import separation_oracle
from ductile_verification.common import MESHES

LAM, MU = 3.0e4, 1.0e4
F_HOM = np.array([[1.08, 0.03, 0.0], [0.01, 0.97, 0.02], [0.0, 0.015, 1.04]])


def _input(radius=None, criterion="stress", F=F_HOM):
    m = read_mesh(MESHES / "cube_coarse.msh")
    doc = {"material": {"lambda": LAM, "mu": MU}, "points": m.points.tolist(),
           "positions": (m.points @ F.T + [0.3, -0.2, 0.1]).tolist(), "tets": m.tets.tolist(),
           "criterion": criterion}
    if radius is not None:
        doc["averaging_radius"] = radius
    return doc


def _out(doc):
    return json.loads(json.dumps(separation_oracle(json.loads(json.dumps(doc)))))


def test_the_average_of_a_homogeneous_stress_is_that_stress():
    """A homogeneous deformation F of the gmsh cube: every element has the Cauchy stress
    F S F^T / det F with S = lambda/2 tr(eps) I + mu eps, eps = F^T F - I (half the paper's sigma,
    written out here), so every node's average is that tensor and its measure that tensor's largest
    eigenvalue, whatever the radius. Tolerance 1e-12 of the largest |entry|, stated before measuring:
    each element's F comes from a 3x3 solve of well-shaped elements (~1e-15 relative) and the average
    has weights summing to 1."""
    eps = F_HOM.T @ F_HOM - np.eye(3)
    S = 0.5 * LAM * np.trace(eps) * np.eye(3) + MU * eps
    want = F_HOM @ S @ F_HOM.T / np.linalg.det(F_HOM)
    scale = np.abs(want).max()
    for radius in (0.05, 0.4):
        nodes = _out(_input(radius))["nodes"]
        got = np.array([n["averaged_stress"] for n in nodes])
        assert np.abs(got - want).max() <= 1e-12 * scale, radius
        meas = np.array([n["averaged_stress_measure"] for n in nodes])
        assert np.abs(meas - np.linalg.eigvalsh(want)[-1]).max() <= 1e-12 * scale


def test_fields_only_with_a_positive_radius_and_the_others_unchanged():
    plain = _out(_input())["nodes"]
    for radius in (None, 0.0):
        assert _out(_input(radius))["nodes"] == plain
    with_avg = _out(_input(0.2))["nodes"]
    assert [{k: v for k, v in n.items() if not k.startswith("averaged_")} for n in with_avg] == plain
    assert all({"averaged_stress", "averaged_stress_measure"} <= set(n) for n in with_avg)
    with pytest.raises(OracleInputError, match='averaging_radius: needs criterion "stress"'):
        separation_oracle(_input(0.2, criterion="force"))
    with pytest.raises(OracleInputError, match="averaging_radius: must be >= 0"):
        separation_oracle(_input(-1.0))


def test_compare_catches_a_one_percent_error_of_the_averaged_fields():
    """Floors per node from the terms (docs/oracle-separation.md): ~1e-12 of the stress, so 1.01 times
    either field differs and 1 + 1e-13 agrees."""
    inp = _input(0.2, F=F_HOM + 0.02 * np.sin(np.arange(9)).reshape(3, 3))
    exp = _out(inp)
    tol = default_tolerance("separation", inp, exp)
    assert compare_documents("separation", exp, exp, tol)[0] == []
    for k in ("averaged_stress", "averaged_stress_measure"):
        for factor, differs in ((1.01, True), (1 + 1e-13, False)):
            got = json.loads(json.dumps(exp))
            for n in got["nodes"]:
                n[k] = (np.asarray(n[k]) * factor).tolist()
            problems = compare_documents("separation", exp, got, tol)[0]
            assert bool(problems) is differs, (k, factor, problems)
            assert not differs or f"'{k}'" in problems[0]
    got = json.loads(json.dumps(exp))
    del got["nodes"][3]["averaged_stress"]
    assert "missing" in compare_documents("separation", exp, got, tol)[0][-1]
