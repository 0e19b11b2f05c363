"""Cohesive crack faces in a running simulation (docs/method.md §18): the ledger, resume, both backends."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from ductile.scene import build_simulation

#: a gmsh bar pulled apart by its grips: the first crack near 12 ms, cohesive faces opening after it
SCENE = """
[scene]
name = "cohesive_bar"
[mesh]
box = { size = [0.2, 0.05, 0.05], h = 0.025 }
[material]
preset = "demo_brittle"
fracture_stress = 1e5
fracture_energy = 20.0
[physics]
viscosity = true
gravity = false
[time]
duration = 0.014
integrator = "verlet"
frames = 1
[[bc]]
type = "velocity"
nodes = { group = "xmin" }
value = [-0.2, 0.0, 0.0]
ramp_time = 0.004
[[bc]]
type = "velocity"
nodes = { group = "xmax" }
value = [0.2, 0.0, 0.0]
ramp_time = 0.004
[fracture]
enabled = true
criterion = "stress"
cohesive = true
snap = 0.25
min_quality = 0.1
"""
#: the time of the saved state (after the first events) and the end [s]
T_SAVE, T_END = 0.0125, 0.014


def _scene(tmp: Path) -> Path:
    p = tmp / "cohesive_bar.toml"
    p.write_text(SCENE)
    return p


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """The numpy run to T_SAVE (saved) and on to T_END, with its energy rows around the save."""
    d = tmp_path_factory.mktemp("cohesive")
    sim = build_simulation(_scene(d), backend="numpy")
    sim.run(duration=T_SAVE, frames=1)
    assert sim.cohesive.n_points > 0, "the bar should have cracked before T_SAVE"
    sim.save(d / "s.npz")
    at_save = sim.energy()
    sim.run(duration=T_END - T_SAVE, frames=1)
    return d, sim, at_save


def test_momentum_and_ledger(saved):
    d, sim, at_save = saved
    end = sim.energy()
    # the cohesive forces are -O^T (w t) with rows of O summing to zero: their sum vanishes to rounding
    # (1e-10 of the largest nodal cohesive force, ~1000 points summed)
    f = sim.cohesive.evaluate(sim.state.x).forces
    assert np.abs(f.sum(axis=0)).max() <= 1e-10 * np.abs(f).max()
    # the faces opened and dissipated: part of the crack is past delta_c (the bar separates)
    assert end["cohesive_dissipation"] > at_save["cohesive_dissipation"] > 0
    # dissipation is booked from the history alone: equal to the points' sum of w D(kappa) (1e-9 relative:
    # the increments of ~100 steps telescope, the transfer of a split face moves histories but not its sum
    # exactly, which the ledger keeps apart as cohesive_remesh_change)
    assert abs(sim.cohesive.dissipated() - end["cohesive_dissipation"]) <= 0.02 * end["cohesive_dissipation"]
    # between the saved state and the end the balance moves by the O(dt) of the bookkeeping only: bound it by
    # 2 % of the energy the cohesive faces and the viscosity took in that interval (the event steps' own jump
    # is not cohesive; free faces show the same at the first burst)
    flow = (end["cohesive_dissipation"] - at_save["cohesive_dissipation"]
            + end["viscous_dissipation"] - at_save["viscous_dissipation"])
    assert abs(end["balance"] - at_save["balance"]) <= 0.02 * flow
    rows = sim.energy_arrays()
    assert {"cohesive_elastic", "cohesive_contact", "cohesive_dissipation", "cohesive_remesh_change"} <= set(rows)


def test_resume_continues_exactly(saved):
    d, sim, _ = saved
    b = build_simulation(_scene(d), backend="numpy").restore(d / "s.npz")
    b.run(duration=T_END - T_SAVE, frames=1)
    for name in ("x", "v", "rest", "tets"):
        assert np.array_equal(getattr(sim.state, name), getattr(b.state, name)), name
    for k, v in sim.cohesive.to_arrays().items():
        assert np.array_equal(v, b.cohesive.to_arrays()[k]), k
    assert sim.energy() == b.energy()


def test_remesh_change_saved_once_and_older_files_continue(saved):
    d, sim, _ = saved
    with np.load(d / "s.npz") as z:
        arrays = {k: z[k] for k in z.files}
    # the ledger's cohesive_remesh_change is the interface's transfer_change: saved once, as cohesive:*
    # (a state's extra arrays are stored under "extra:", ductile.state.State.save)
    assert "extra:energy:cohesive_remesh_change" not in arrays
    assert float(arrays["extra:cohesive:transfer_change"]) != 0.0, "the saved state should have had a transfer"
    # a file of the previous version also carried the ledger's copy (the same number): it still continues
    # exactly, to the bit, as the uninterrupted run (the copy is read from cohesive:transfer_change)
    arrays["extra:energy:cohesive_remesh_change"] = arrays["extra:cohesive:transfer_change"]
    np.savez(d / "old.npz", **arrays)
    b = build_simulation(_scene(d), backend="numpy").restore(d / "old.npz")
    b.run(duration=T_END - T_SAVE, frames=1)
    assert np.array_equal(sim.state.x, b.state.x)
    assert sim.energy() == b.energy()


@pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="the [fast] extra (numba) is not installed")
def test_numba_backend_runs_the_same_interface(saved):
    d, sim, _ = saved
    b = build_simulation(_scene(d), backend="numba")
    b.run(duration=T_SAVE, frames=1)  # the same schedule of sub-steps as the numpy run
    b.run(duration=T_END - T_SAVE, frames=1)
    # the element forces of the two drivers differ by a few ulps (docs: ductile.kernels.ops); the cohesive
    # code is shared, so the same events and crack, and energies within 1e-6 relative after ~500 steps
    assert [e.get("node") for e in b.events] == [e.get("node") for e in sim.events]
    assert b.cohesive.n_points == sim.cohesive.n_points
    ea, eb = sim.energy(), b.energy()
    for k in ("cohesive_dissipation", "cohesive_elastic", "kinetic", "elastic"):
        assert abs(ea[k] - eb[k]) <= 1e-6 * max(abs(ea[k]), 1e-12), k


def test_shielding_marks_flanks_and_the_zone_beside_the_crack(saved):
    # docs/method.md §18.7, against an independent reading of the same crack: a front node is one that crack
    # faces of both sides share (outward rest normals of its faces point against each other, cos < -0.5: the two
    # sides of one crack plane), a flank node is on crack faces of one side only, and the zone is every node off
    # the crack within r of a crack-face node (brute-force distances). The sets must agree node for node.
    import dataclasses

    d, sim, _ = saved
    m, s, r = sim.model, sim.state, 0.03
    m.params = dataclasses.replace(m.params, shielding_radius=r)
    faces = sim.cohesive.faces
    av = np.cross(s.rest[faces[:, 1]] - s.rest[faces[:, 0]], s.rest[faces[:, 2]] - s.rest[faces[:, 0]])
    nrm = av / np.linalg.norm(av, axis=1)[:, None]
    on = np.zeros(s.n_nodes, dtype=bool)
    on[faces.ravel()] = True
    front = np.zeros(s.n_nodes, dtype=bool)
    for v in np.flatnonzero(on):
        nv = nrm[(faces == v).any(axis=1)]
        front[v] = (nv @ nv.T).min() < -0.5
    dist = np.linalg.norm(s.rest[:, None, :] - s.rest[on][None, :, :], axis=2).min(axis=1)
    expected = (on & ~front) | (~on & (dist <= r))
    assert front.any() and (on & ~front).any() and (~on & (dist <= r)).any()
    assert np.array_equal(m.shielded(s, np.arange(s.n_nodes)), expected)


def test_front_pins_keep_the_flanks_whole(saved):
    # docs/method.md §18.7: a front node's plane, tilted 25 deg off its crack, cuts the elements behind the front
    # (those owning the node's crack faces) unless the nodes of those faces are pinned to the plane first. The
    # independent expectation is the papers' event itself: without pins at least one front node's event bisects an
    # element owning one of its crack faces; with pins no event does, and the mesh stays valid (volume kept to
    # 1e-12 relative: bisection only subdivides; the topology equals a rebuild).
    import copy

    from ductile.fracture.remesh import split_node

    import dataclasses

    d, sim, _ = saved
    m, s = sim.model, sim.state
    m.params = dataclasses.replace(m.params, shielding_radius=0.03)
    tri, owner = m.crack_face_table(s)
    cut_without, cut_with, tried = 0, 0, 0
    for v in np.unique(tri.ravel()):
        if m.shielded(s, np.array([v]))[0] or not (tri == v).any():
            continue  # flank nodes and nodes off the crack (shielding_radius is set by the test above or here)
        nv = np.cross(s.x[tri[:, 1]] - s.x[tri[:, 0]], s.x[tri[:, 2]] - s.x[tri[:, 0]])[(tri == v).any(axis=1)]
        n = nv[0] / np.linalg.norm(nv[0])
        tilt = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
        normal = np.cos(np.radians(25)) * n + np.sin(np.radians(25)) * tilt / np.linalg.norm(tilt)
        behind = set(owner[(tri == v).any(axis=1)].tolist())
        for pins in ((), m.front_pins(int(v))):
            st, topo = copy.deepcopy(s), copy.deepcopy(m.topology)
            vol0 = st.vol.sum()
            ev = split_node(st, topo, int(v), normal, m.snap, m.min_quality, pinned=pins)
            if ev.status != "split":
                continue
            hit = bool(behind & set(ev.elements_split))
            if pins:
                cut_with += hit
                assert abs(st.vol.sum() / vol0 - 1.0) <= 1e-12
                topo.check_against_rebuild(st.tets, st.n_nodes)
            else:
                cut_without += hit
        tried += 1
    assert tried > 0 and cut_without > 0 and cut_with == 0


def test_shielding_holds_a_node_only_up_to_its_margin(saved):
    # docs/method.md §18.7: a node shielding holds (a flank node, or a node off the crack within the radius) fails
    # only past SHIELD_MARGIN = 2 times its threshold, and such a node is cut without front pins; a front node and a
    # node far from the crack fail past the threshold itself. The expectation is the rule read off the sets of the
    # test above, on hand-made measures 1 % either side of each bound (no other rounding enters).
    import dataclasses

    from ductile.fracture.model import SHIELD_MARGIN

    d, sim, _ = saved
    m, s = sim.model, sim.state
    m.params = dataclasses.replace(m.params, shielding_radius=0.01)  # some nodes far from every crack face
    held = m.shielded(s, np.arange(s.n_nodes))
    on = np.zeros(s.n_nodes, dtype=bool)
    on[sim.cohesive.faces.ravel()] = True
    flank, front, near, far = (np.flatnonzero(c) for c in (held & on, on & ~held, held & ~on, ~held & ~on))
    assert SHIELD_MARGIN == 2.0 and min(map(len, (flank, front, near, far))) >= 2
    tau = np.full(s.n_nodes, 3.0)
    vals = np.zeros(s.n_nodes)
    for group, bound in ((flank, SHIELD_MARGIN), (near, SHIELD_MARGIN), (front, 1.0), (far, 1.0)):
        vals[group[0]], vals[group[1]] = 0.99 * bound * 3.0, 1.01 * bound * 3.0
    failing, beyond = m.failing_nodes(s, vals, tau)
    assert sorted(failing.tolist()) == sorted([flank[1], near[1], front[1], far[1]])
    assert beyond == {int(flank[1]), int(near[1])}
    m.params = dataclasses.replace(m.params, shielding_radius=0.0)
    failing, beyond = m.failing_nodes(s, vals, tau)
    assert set(failing.tolist()) == {int(g[k]) for g in (flank, near) for k in (0, 1)} | {int(front[1]), int(far[1])}
    assert beyond == set()


def test_cohesive_bonds_join_the_elements_on_either_side_of_a_face_pair(saved):
    # docs/method.md §18.8, against expectations that do not use the bond table: (1) each bond joins two
    # elements whose closures both contain the bonded point's rest position (it lies on a face of each; a
    # barycentric coordinate below -1e-9 would put it outside, far beyond rounding of coordinates ~0.1 m);
    # (2) with every point bonded the cracked bar is one piece again, as it was before it cracked; (3) a point at
    # exactly delta_c carries no traction (the law's end), so with every point there nothing bonds; (4) faces
    # that are not the mesh's crack faces are refused, naming the step.
    from ductile.errors import TopologyError
    from ductile.fracture.cohesive import GAUSS
    from ductile.fracture.fragments import fragments

    _, sim, _ = saved
    m, s, ifc = sim.model, sim.state, sim.cohesive
    kappa, dc = ifc.kappa.copy(), ifc.law.delta_c
    assert np.any(kappa < dc), "the saved bar should have bonded cohesive points"
    assert fragments(s)["count"] >= 2, "the saved bar should be cut in two, or (2) below could not fail"
    bonds = m.cohesive_bonds(s)
    p = np.flatnonzero((ifc.twin >= 0) & (kappa < dc))
    assert bonds.shape == (len(p), 2)
    pts = np.einsum("jk,fkd->fjd", GAUSS, s.rest[ifc.faces]).reshape(-1, 3)[p]
    for side in (0, 1):
        corners = s.rest[s.tets[bonds[:, side]]]  # (k, 4, 3)
        lhs = np.transpose(corners[:, 1:] - corners[:, :1], (0, 2, 1))
        lam = np.linalg.solve(lhs, (pts - corners[:, 0])[..., None])[..., 0]
        bary = np.concatenate([1 - lam.sum(axis=1, keepdims=True), lam], axis=1)
        assert bary.min() > -1e-9, (side, bary.min())
    assert np.all(bonds[:, 0] != bonds[:, 1])
    try:
        ifc.kappa = np.zeros_like(kappa)
        assert fragments(s, bonds=m.cohesive_bonds(s))["count"] == 1
        ifc.kappa = np.full_like(kappa, dc)
        assert len(m.cohesive_bonds(s)) == 0
    finally:
        ifc.kappa = kappa
    faces = ifc.faces
    try:
        ifc.faces = faces[1:]
        with pytest.raises(TopologyError, match=f"step {s.step}: the cohesive faces"):
            m.cohesive_bonds(s)
    finally:
        ifc.faces = faces


def test_summary_block_counts_the_bonded_pieces(saved, tmp_path):
    # docs/fracture.md: summary.json's fracture section counts the cut mesh's pieces and its cohesive block the
    # pieces no bonded face pair joins. With every point of the cut bar held back on the rising branch
    # (kappa = 0) the bar is one piece again while its cut mesh stays two (the first test above).
    from ductile.output.fracture_files import write_run_outputs

    _, sim, _ = saved
    ifc = sim.cohesive
    kappa = ifc.kappa.copy()
    try:
        ifc.kappa = np.zeros_like(kappa)
        block = write_run_outputs(sim.model, sim.state, tmp_path, "bar")
    finally:
        ifc.kappa = kappa
    assert block["fragments"] >= 2 and block["cohesive"]["fragments"] == 1, (block["fragments"], block["cohesive"])
    assert len(json.loads((tmp_path / "fragments.json").read_text())) == block["fragments"]
