"""The averaged stress measure of the stress criterion (``[fracture] averaging_radius``)."""

import warnings

import numpy as np
import pytest

from ductile import Material, element as el
from ductile.errors import ParamError
from ductile.fracture.averaging import averaged_stress, averaging_operator
from ductile.fracture.model import FractureModel
from ductile.mesh import TetMesh
from ductile.physics import evaluate
from ductile.scene import build_simulation
from ductile.state import State

from helpers import committed_mesh, rotation

MAT = Material(lam=1e6, mu=1e6, density=1000.0, toughness=1.0, fracture_stress=1e4, name="avg")


def _evaluated(mesh, x):
    st = State(mesh, MAT.density, x=x)
    es = evaluate(st.B, st.vol, st.element_points("x"), None, MAT, None, viscosity=False, plasticity=False,
                  split=True)
    return st, es


@pytest.mark.parametrize("radius", [0.01, 0.05, 0.2])
def test_a_homogeneous_state_reads_its_largest_principal_cauchy_stress_at_every_node(radius):
    # Rotated uniaxial stretch of the committed cube mesh: every element has the
    # same Cauchy stress, so every row average is that stress (rows sum to 1):
    # rounding of sums of up to a few hundred terms, 1e-12 relative.
    mesh = committed_mesh("cube_coarse.msh")
    R = rotation([1.0, 2.0, 3.0], 0.7)
    F = R @ np.diag([1.01, 0.998, 0.998]) @ R.T
    st, es = _evaluated(mesh, mesh.points @ F.T)
    model = FractureModel(st, MAT, {"criterion": "stress", "averaging_radius": radius})
    vals, vecs = model.detect_averaged(st, es)
    sc = el.cauchy_stress(es.F[:1], es.stress[:1])[0]
    w, V = np.linalg.eigh(sc)
    assert np.allclose(vals, w[-1], rtol=1e-12, atol=0)
    assert np.allclose(np.abs(vecs @ V[:, -1]), 1.0, rtol=0, atol=1e-9)


def test_rows_are_volume_weights_of_the_ball_grown_from_the_star():
    # Independent brute force on the committed cube: for each node, the elements
    # reachable from its star through shared faces with rest centroid within r
    # (Python sets and a queue), weights V_e / sum V. Exact: the same sums.
    mesh = committed_mesh("cube_coarse.msh")
    r = 0.3
    st = State(mesh, MAT.density)
    W = averaging_operator(st.rest, st.tets, st.vol, r).toarray()
    cent = st.rest[st.tets].mean(axis=1)
    faces: dict[tuple, list[int]] = {}
    for e, t in enumerate(st.tets.tolist()):
        for k in range(4):
            faces.setdefault(tuple(sorted(t[:k] + t[k + 1:])), []).append(e)
    nbr = [set() for _ in st.tets]
    for es_ in faces.values():
        if len(es_) == 2:
            nbr[es_[0]].add(es_[1])
            nbr[es_[1]].add(es_[0])
    for n in range(0, st.n_nodes, 7):
        star = {e for e, t in enumerate(st.tets.tolist()) if n in t}
        seen, todo = set(star), list(star)
        while todo:
            e = todo.pop()
            for f in nbr[e]:
                if f not in seen and np.linalg.norm(cent[f] - st.rest[n]) <= r:
                    seen.add(f)
                    todo.append(f)
        expect = np.zeros(st.n_elements)
        idx = sorted(seen)
        expect[idx] = st.vol[idx] / st.vol[idx].sum()
        assert np.allclose(W[n], expect, rtol=1e-14, atol=0), n


def test_material_across_a_crack_is_never_averaged():
    # Two tetrahedra that touch along a whole face but share no node (a crack):
    # each node averages its own element only, whatever the radius.
    a = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    b = a.copy()
    b[3] = [0, 0, -1]
    pts = np.vstack([a, b])
    tets = np.array([[0, 1, 2, 3], [4, 6, 5, 7]])
    mesh = TetMesh(pts, tets)
    st = State(mesh, MAT.density)
    W = averaging_operator(st.rest, st.tets, st.vol, 10.0).toarray()
    assert np.array_equal(W[:4], np.tile([1.0, 0.0], (4, 1)))
    assert np.array_equal(W[4:], np.tile([0.0, 1.0], (4, 1)))
    # with the face shared (the same mesh uncracked), both elements join every node's set
    joined = TetMesh(a.tolist() + [[0, 0, -1]], np.array([[0, 1, 2, 3], [0, 2, 1, 4]]))
    sj = State(joined, MAT.density)
    Wj = averaging_operator(sj.rest, sj.tets, sj.vol, 10.0).toarray()
    assert np.allclose(Wj.sum(axis=1), 1.0, rtol=1e-15) and (Wj > 0).all()


def test_averaged_stress_is_the_weighted_mean_of_element_cauchy_stresses():
    mesh = committed_mesh("cube_coarse.msh")
    rng = np.random.default_rng(3)
    x = mesh.points + 0.002 * rng.standard_normal(mesh.points.shape)
    st, es = _evaluated(mesh, x)
    W = averaging_operator(st.rest, st.tets, st.vol, 0.25)
    got = averaged_stress(W, es.F, es.stress)
    sc = el.cauchy_stress(es.F, es.stress)
    expect = np.einsum("ne,eab->nab", W.toarray(), sc)
    assert np.allclose(got, expect, rtol=1e-13, atol=1e-13 * np.abs(sc).max())


def test_averaging_needs_the_stress_criterion():
    with pytest.raises(ParamError, match="averaging_radius.*needs criterion = 'stress'"):
        FractureModel(State(committed_mesh("cube_coarse.msh"), 1000.0), MAT, {"averaging_radius": 0.1})


def _torn_bar_sim():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation("bar_break", fracture={"enabled": True, "criterion": "stress",
                                                      "averaging_radius": 0.06, "snap": 0.25, "min_quality": 0.1})
    sim.material = sim.material.with_(fracture_stress=2.0e4)
    sim.model.material = sim.material
    return sim


@pytest.fixture(scope="module")
def torn_bar():
    """bar_break with the averaged stress criterion, fracture_stress 2e4 Pa, 260 steps (events from about step 225)."""
    sim = _torn_bar_sim()
    checks = []

    def compare(s, kind, info):
        model = s.model
        if kind == "step" and model._averaging is not None and model.events and \
                model.events[-1]["step"] == s.state.step - 1:
            st = s.state
            checks.append(abs(model._averaging[1] - averaging_operator(st.rest, st.tets, st.vol, 0.06)).max())
    sim.hooks.append(compare)
    sim.step(260)
    return sim, checks


def test_local_updates_after_events_equal_a_full_rebuild(torn_bar):
    # After every step with events the operator is updated row by row near the
    # change; it must equal a full rebuild on the new mesh entry for entry
    # (the same computation on the same rows: exactly 0 difference).
    sim, checks = torn_bar
    splits = [e for e in sim.model.events if e.get("status") == "split"]
    assert splits, "the bar must crack in 260 steps for this test to say anything"
    assert checks and max(checks) == 0.0
    # and only a fraction of the rows was recomputed: fewer than a full build per event step
    steps_with_events = len({e["step"] for e in sim.model.events})
    assert sim.model.averaging_rows < sim.state.n_nodes * (1 + steps_with_events)


def test_the_averaged_measure_evaluates_without_the_split_and_gives_the_same_run(torn_bar, monkeypatch):
    # The averaged measure reads F and the stress only; the tensile/compressive split (the separation
    # tensor's input) does not enter the forces, so leaving it out must change nothing: the run with
    # the split forced back on is bitwise the same (positions, velocities, elements, events).
    sim, _ = torn_bar
    assert sim.evaluate().forces_tensile is None
    monkeypatch.setattr(FractureModel, "needs_split_forces", property(lambda self: True))
    ref = _torn_bar_sim()
    ref.step(260)
    assert ref.evaluate().forces_tensile is not None
    assert [e for e in sim.model.events if e.get("status") == "split"], "the bar must crack for this to say anything"
    assert ref.model.events == sim.model.events
    for name in ("x", "v", "tets"):
        assert np.array_equal(getattr(ref.state, name), getattr(sim.state, name)), name


def test_the_separation_tensor_criteria_still_evaluate_the_split():
    # the papers' detection (and the local stress criterion) builds zeta from the split forces
    sim = build_simulation("bar_break")
    assert sim.model is not None and sim.model.needs_split_forces
    assert sim.evaluate().forces_tensile is not None


def test_a_run_continued_from_a_checkpoint_after_events_is_the_uninterrupted_run(torn_bar, tmp_path):
    # The operator's rows updated after events keep their entries in another order than a rebuild,
    # and the order is the average's summation order: a checkpoint carries the operator itself, so
    # continuing from step 235 (events begin near 225) reaches the 260-step state bit for bit.
    from ductile import checkpoint

    sim, _ = torn_bar
    first = _torn_bar_sim()
    first.step(235)
    assert first.model.events, "the checkpoint must come after events for this to say anything"
    checkpoint.save(first, tmp_path / "c.npz")
    cont = _torn_bar_sim()
    checkpoint.restore(cont, tmp_path / "c.npz")
    cont.step(25)
    assert cont.model.events == sim.model.events
    for name in ("x", "v", "tets"):
        assert np.array_equal(getattr(cont.state, name), getattr(sim.state, name)), name
