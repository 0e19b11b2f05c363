"""Scene files: built-ins load, bad input names file, line and key."""

import math
import textwrap

import numpy as np
import pytest

from ductile import preset
from ductile.io import read_mesh
from ductile.loads import PrescribedVelocity
from ductile.scene import DEFAULT_SCENE, SceneError, build_simulation, builtin_scenes, load_scene, parse_scene
from helpers import bar_scene

GOOD = bar_scene('preset = "demo_brittle"\npsi = 5.0', name="t") + textwrap.dedent("""
    [time]
    duration = 0.001
    frames = 1

    [[bc]]
    type = "fixed"
    nodes = { group = "xmin" }

    [[bc]]
    type = "velocity"
    nodes = { box = { lo = [0.99, -1, -1], hi = [2, 1, 1] } }
    value = [0.1, 0.0, 0.0]
    ramp_time = 0.01
    """)


def test_builtin_scenes_are_listed_and_all_validate():
    names = builtin_scenes()
    assert {"bar_pull", "slab_drop", "plate_impact", "vibrating_bar"} <= set(names)
    assert DEFAULT_SCENE in names
    for n in names:
        sc = load_scene(n)
        assert sc.name == n and names[n]  # each has a description


def test_a_scene_builds_the_simulation_it_describes(tmp_path):
    import shutil

    shutil.copy("meshes/bar.msh", tmp_path / "bar.msh")
    (tmp_path / "t.toml").write_text(GOOD)
    sim = build_simulation(load_scene(tmp_path / "t.toml"))
    # the preset with one override, exactly
    assert sim.material.psi == 5.0 and sim.material.mu == preset("demo_brittle").mu
    assert sim.viscosity and not sim.plasticity and not sim.contact and sim.model is None
    # the box selection picks exactly the xmax group of the mesh (x = 1)
    grip = sim.conditions[1]
    assert isinstance(grip, PrescribedVelocity)
    mesh = read_mesh("meshes/bar.msh")
    assert np.array_equal(grip.nodes(sim.state), np.sort(mesh.node_sets["xmax"]))
    # ramped velocity: half the value at half the ramp time
    assert grip.velocity(0.005)[0] == pytest.approx(0.05, rel=1e-12)
    sim.run()
    assert sim.state.t == pytest.approx(0.001, rel=1e-12)
    v = sim.state.v[grip.nodes(sim.state), 0]
    # Euler sets driven velocities at mid-step: v(t_end - h/2) of the ramp,
    # h the equal sub-step that fits the frame (<= the stable step)
    h = 0.001 / sim.state.step
    assert h <= sim.dt
    assert np.allclose(v, 0.1 * (0.001 - h / 2) / 0.01, rtol=1e-9)


@pytest.mark.parametrize("change, line, key", [
    (("duration = 0.001", "duraton = 0.001"), 12, "time.duraton"),
    (("psi = 5.0", "psi = -5.0"), 9, "material.psi"),
    (('type = "velocity"', 'type = "grip"'), 20, "bc[1].type"),
    (("frames = 1", "frames = 1.5"), 13, "time.frames"),
    (('preset = "demo_brittle"', 'preset = "unobtainium"'), 8, "material.preset"),
    (("ramp_time = 0.01", "frequency = 3.0"), 23, "bc[1].frequency"),
])
def test_bad_values_and_unknown_keys_name_file_line_and_key(change, line, key):
    text = GOOD.replace(*change)
    assert text != GOOD
    with pytest.raises(SceneError) as e:
        parse_scene(text, "my.toml")
    msg = str(e.value)
    assert msg.startswith(f"my.toml:{line}: '{key}'"), msg


def test_unknown_table_and_missing_sections_are_errors():
    with pytest.raises(SceneError, match=r"my.toml:\d+: 'obstacles': unknown key"):
        parse_scene(GOOD + "\n[obstacles]\nx = 1\n", "my.toml")
    with pytest.raises(SceneError, match="missing key 'mesh'"):
        parse_scene('[material]\npreset = "glass"\n', "my.toml")
    with pytest.raises(SceneError, match="not valid TOML"):
        parse_scene("[mesh\n", "my.toml")
    with pytest.raises(SceneError, match="unknown scene 'nope'"):
        load_scene("nope")


def test_unknown_group_is_an_error_naming_it(tmp_path):
    import shutil

    shutil.copy("meshes/bar.msh", tmp_path / "bar.msh")
    (tmp_path / "t.toml").write_text(GOOD.replace('group = "xmin"', 'group = "left"'))
    with pytest.raises(SceneError, match="no node set 'left'"):
        build_simulation(load_scene(tmp_path / "t.toml"))


def test_material_from_young_and_poisson():
    sc = parse_scene(GOOD.replace('preset = "demo_brittle"\npsi = 5.0', "young = 1e6\npoisson = 0.25"), "m.toml")
    m = sc.data["material_object"]
    assert m.young == pytest.approx(1e6, rel=1e-12) and m.poisson == pytest.approx(0.25, rel=1e-12)
    assert math.isinf(m.toughness)
