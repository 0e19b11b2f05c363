"""The stress criterion (docs/method.md §16): the c = 1/3 identity, the model's decision, scenes, oracle."""

import math

import numpy as np
import pytest

from ductile import element as el
from ductile.fracture.model import STRESS_CONSTANT, FractureModel
from ductile.material import Material
from ductile.mesh import boundary_faces
from ductile.oracle.separation import separation_oracle
from ductile.physics import evaluate
from ductile.scene import SceneError, parse_scene
from ductile.state import State
from ductile_verification.common import committed_mesh, random_rotation
from helpers import bar_scene

MAT = Material(lam=1e6, mu=1e6, density=1000.0, fracture_stress=1e4)


def _state(kind: str, s: float, R: np.ndarray, mat: Material) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric stretch F and Cauchy stress of the PK2 stress s R diag R^T (SVK inverted exactly)."""
    d = {"uniaxial": (1.0, 0.0, 0.0), "shear": (1.0, -1.0, 0.0)}[kind]
    S = s * R @ np.diag(d) @ R.T
    E = (S - mat.lam * np.trace(S) / (3 * mat.lam + 2 * mat.mu) * np.eye(3)) / (2 * mat.mu)
    w, V = np.linalg.eigh(np.eye(3) + 2 * E)
    F = V @ np.diag(np.sqrt(w)) @ V.T
    return F, F @ S @ F.T / np.linalg.det(F)


def _random_mesh(seed: int):
    """The committed coarse cube with its interior nodes moved randomly (a new, irregular mesh)."""
    mesh = committed_mesh("cube_coarse.msh")
    rng = np.random.default_rng(seed)
    interior = np.setdiff1d(np.arange(mesh.n_nodes), np.unique(boundary_faces(mesh.tets)))
    h = float(np.cbrt(mesh.volumes().mean()))
    pts = mesh.points.copy()
    pts[interior] += rng.uniform(-0.15, 0.15, (len(interior), 3)) * h
    assert np.all(el.signed_volumes(pts[mesh.tets]) > 0)  # still a valid mesh
    return pts, mesh.tets, interior


def _measure(pts, tets, x, mat):
    B, vol = el.shape_gradients(pts[tets])
    es = evaluate(B, vol, x[tets], None, mat, None, viscosity=False, plasticity=False, split=True)
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, tets, len(pts))
    vals, vecs = el.largest_eigenpairs(zeta)
    a = el.projected_star_areas(x[tets], tets, vecs)
    return vals, vecs, a


@pytest.mark.parametrize("kind", ["uniaxial", "shear"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lambda_max_is_a_third_of_the_principal_stress_times_the_projected_area(kind, seed):
    pts, tets, interior = _random_mesh(seed)
    rng = np.random.default_rng(100 + seed)
    R = random_rotation(rng)
    s = float(rng.uniform(1e3, 5e4))
    F, sc = _state(kind, s, R, MAT)
    x = pts @ F.T
    vals, vecs, a = _measure(pts, tets, x, MAT)
    s_c = np.linalg.eigvalsh(sc)[-1]
    ratio = vals[interior] / (STRESS_CONSTANT * s_c * a[interior])
    # exact identity (§16); what remains is rounding in sums of ~20 element terms of similar size and in
    # the 3x3 eigen solve: a few 1e-16 each, so 1e-12 is far above it and far below any modelling effect
    assert np.abs(ratio - 1.0).max() < 1e-12
    # the eigenvector is the tensile principal direction (same rounding argument)
    n = np.linalg.eigh(sc)[1][:, -1]
    assert np.abs(np.abs(vecs[interior] @ n) - 1.0).max() < 1e-12


def test_boundary_nodes_never_exceed_the_interior_in_uniaxial_tension():
    # at a boundary node the unbalanced force F+ is subtracted: measure = s (1 - |sum a.n| / sum |a.n|) <= s
    pts, tets, interior = _random_mesh(3)
    F, sc = _state("uniaxial", 2e4, random_rotation(np.random.default_rng(7)), MAT)
    vals, _, a = _measure(pts, tets, pts @ F.T, MAT)
    s_c = np.linalg.eigvalsh(sc)[-1]
    # rounding of the identity as above
    assert (vals / (STRESS_CONSTANT * a)).max() <= s_c * (1 + 1e-12)


@pytest.mark.parametrize("factor, fails", [(1.001, True), (0.999, False)])
def test_the_model_fails_nodes_exactly_above_the_fracture_stress(factor, fails):
    mesh = committed_mesh("cube_coarse.msh")
    R = random_rotation(np.random.default_rng(5))
    # the Cauchy principal stress is nearly linear in the load: find the load of s_c = factor * sigma_f
    _, sc1 = _state("uniaxial", 1e4, R, MAT)
    s = 1e4 * factor * MAT.fracture_stress / np.linalg.eigvalsh(sc1)[-1]
    for _ in range(5):
        F, sc = _state("uniaxial", s, R, MAT)
        s *= factor * MAT.fracture_stress / np.linalg.eigvalsh(sc)[-1]
    F, sc = _state("uniaxial", s, R, MAT)
    assert abs(np.linalg.eigvalsh(sc)[-1] / MAT.fracture_stress - factor) < 1e-12
    st = State(mesh, MAT.density, x=mesh.points @ F.T)
    model = FractureModel(st, MAT, {"criterion": "stress"})
    es = evaluate(st.B, st.vol, st.element_points("x"), None, MAT, None, viscosity=False, plasticity=False,
                  split=True)
    events = model.step(st, es, 0, 0.0)
    assert bool(events) is fails
    if fails:
        assert events[0]["kind"] == "fracture"


def test_the_force_criterion_ignores_the_fracture_stress_and_infinite_fracture_stress_never_fails():
    mesh = committed_mesh("cube_coarse.msh")
    F, _ = _state("uniaxial", 5e4, np.eye(3), MAT)
    st = State(mesh, MAT.density, x=mesh.points @ F.T)
    es = evaluate(st.B, st.vol, st.element_points("x"), None, MAT, None, viscosity=False, plasticity=False,
                  split=True)
    # toughness infinite (MAT's default): the force criterion does nothing, whatever fracture_stress says
    assert FractureModel(st, MAT, {}).step(st, es, 0, 0.0) == []
    unbreakable = MAT.with_(fracture_stress=math.inf, toughness=1e-9)
    assert FractureModel(st, unbreakable, {"criterion": "stress"}).step(st, es, 0, 0.0) == []


BASE = bar_scene("lambda = 1e6\nmu = 1e6")


def test_scene_keys_of_the_stress_criterion_are_parsed():
    sc = parse_scene(BASE + "fracture_stress = 2.5e4\n\n[fracture]\nenabled = true\ncriterion = \"stress\"\n",
                     "s.toml")
    assert sc.data["material_object"].fracture_stress == 2.5e4
    assert sc.data["fracture"]["criterion"] == "stress"
    assert parse_scene(BASE, "s.toml").data["fracture"]["criterion"] == "force"


def test_bad_stress_criterion_scenes_are_refused_at_their_keys():
    with pytest.raises(SceneError, match=r"s.toml:12: 'fracture.criterion': must be one of 'force', 'stress'"):
        parse_scene(BASE + "\n[fracture]\ncriterion = \"strength\"\n", "s.toml")
    with pytest.raises(SceneError, match=r"'fracture.enabled': is true but the material's fracture_stress"):
        parse_scene(BASE + "toughness = 10.0\n\n[fracture]\nenabled = true\ncriterion = \"stress\"\n", "s.toml")
    with pytest.raises(SceneError, match=r"s.toml:10: 'material.fracture_stress': must be >= 0"):
        parse_scene(BASE + "fracture_stress = -1.0\n", "s.toml")


def test_material_json_keeps_the_force_fields_and_round_trips_the_fracture_stress():
    assert "fracture_stress" not in Material(lam=1.0, mu=1.0).to_json()
    m = Material.from_json({"lambda": 1.0, "mu": 1.0, "fracture_stress": 3.0})
    assert m.fracture_stress == 3.0 and Material.from_json(m.to_json()) == m
    assert math.isinf(Material.from_json({"lambda": 1.0, "mu": 1.0, "fracture_stress": None}).fracture_stress)
    with pytest.raises(ValueError, match="fracture_stress"):
        Material(lam=1.0, mu=1.0, fracture_stress=float("nan"))


def test_separation_oracle_reports_the_stress_measure_on_request():
    pts, tets, interior = _random_mesh(4)
    F, sc = _state("uniaxial", 3e4, random_rotation(np.random.default_rng(9)), MAT)
    data = {"points": pts.tolist(), "tets": tets.tolist(), "positions": (pts @ F.T).tolist(),
            "material": {"lambda": MAT.lam, "mu": MAT.mu}}
    plain = separation_oracle(data)
    assert "a_proj" not in plain["nodes"][0]
    out = separation_oracle({**data, "criterion": "stress"})
    for a, b in zip(plain["nodes"], out["nodes"]):  # the force criterion's fields are unchanged
        assert {k: a[k] for k in a} == {k: b[k] for k in a}
    measure = np.array([out["nodes"][i]["stress_measure"] for i in interior])
    # the §16 identity again, rounding only (see above)
    assert np.abs(measure / np.linalg.eigvalsh(sc)[-1] - 1.0).max() < 1e-12
