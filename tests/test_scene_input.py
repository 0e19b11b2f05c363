"""Scene input that used to be accepted silently (or refused without saying where) is now
refused with file, line and key, or accepted as documented."""

import math
import shutil
import textwrap
import warnings

import pytest

from ductile import preset
from ductile.errors import ConditionConflictError
from ductile.io import read_mesh
from ductile.loads import Fixed, Group, PrescribedDisplacement, PrescribedVelocity
from ductile.scene import SceneError, build_simulation, load_scene, parse_scene
from ductile.simulation import Simulation
from helpers import bar_scene

BASE = bar_scene()


@pytest.mark.parametrize("name", ["..", ".", "../../escaped", "a/b", "a\\\\b", ""])
def test_a_scene_name_that_is_not_a_plain_file_name_is_refused(name):
    text = BASE.replace('name = "ok"', f'name = "{name}"')
    with pytest.raises(SceneError) as e:
        parse_scene(text, "n.toml")
    assert str(e.value).startswith("n.toml:2: 'scene.name': must be a plain file name"), str(e.value)


def test_a_run_name_taken_from_a_bad_file_name_is_refused(tmp_path):
    # "..toml" has the stem "." : the default run directory would be runs/.
    f = tmp_path / "..toml"
    f.write_text(BASE.replace('[scene]\nname = "ok"\n', ""))
    with pytest.raises(SceneError, match=r"\.\.toml: the run name taken from the file name must be a plain"):
        load_scene(f)
    assert parse_scene(BASE, "n.toml").name == "ok"


def _bar_scene(tmp_path, bcs: str):
    shutil.copy("meshes/bar.msh", tmp_path / "bar.msh")
    (tmp_path / "c.toml").write_text(BASE + bcs)
    return load_scene(tmp_path / "c.toml")


def test_two_kinematic_conditions_on_one_node_component_are_refused_naming_both(tmp_path):
    sc = _bar_scene(tmp_path, textwrap.dedent("""\
        [[bc]]
        name = "clamp"
        type = "fixed"
        nodes = { group = "xmin" }

        [[bc]]
        name = "pull"
        type = "velocity"
        nodes = { box = { lo = [-1, -1, -1], hi = [0.01, 1, 1] } }
        value = [0.1, 0.0, 0.0]
        """))
    with pytest.raises(SceneError) as e:
        build_simulation(sc)
    msg = str(e.value)
    # the line of the second condition's table header (line 14 of the file)
    assert msg.startswith(f"{tmp_path / 'c.toml'}:14: 'bc[1]'"), msg
    assert "condition 0 (Fixed 'clamp')" in msg and "condition 1 (PrescribedVelocity 'pull')" in msg
    assert "component x" in msg


def test_conditions_on_different_components_or_both_fixed_are_accepted(tmp_path):
    mesh = read_mesh("meshes/bar.msh")
    mat = preset("demo_brittle")
    # a roller in x and a driven y on the same face do not conflict
    sim = Simulation(mesh, mat, conditions=[Fixed(Group("xmin"), components=["x"]),
                                            PrescribedVelocity(Group("xmin"), value=(0, 0.1, 0), components=["y"])])
    assert len(sim.kinematic) == 2
    # two fixed sets prescribe the same zero velocity
    Simulation(mesh, mat, conditions=[Fixed(Group("xmin")), Fixed(Group("ymin"))])
    # but a displacement over a fixed set does (Python API: the same error, with both indices)
    with pytest.raises(ConditionConflictError) as e:
        Simulation(mesh, mat, conditions=[Fixed(Group("xmin")), Fixed(Group("xmax")),
                                          PrescribedDisplacement(Group("xmax"), value=(0, 0, 0.01))])
    assert (e.value.first, e.value.second) == (1, 2)


@pytest.mark.parametrize("material, switch, line", [
    ('preset = "glass"', "viscosity = true", 11),          # glass: phi = psi = 0
    ('preset = "demo_brittle"', "plasticity = true", 11),  # no elastic/plastic limit
    ('lambda = 1e6\nmu = 1e6', "fracture = true", 12),     # default toughness: infinite
])
def test_a_switch_that_would_do_nothing_is_refused(material, switch, line):
    text = BASE.replace('preset = "demo_brittle"', material) + f"\n[physics]\n{switch}\n"
    key = switch.split(" ")[0]
    with pytest.raises(SceneError) as e:
        parse_scene(text, "s.toml")
    assert str(e.value).startswith(f"s.toml:{line}: 'physics.{key}': is true but"), str(e.value)
    assert "would do nothing" in str(e.value)


def test_fracture_enabled_on_an_unbreakable_material_is_refused_at_its_key():
    text = BASE.replace('preset = "demo_brittle"', 'preset = "aluminium"') + "\n[fracture]\nenabled = true\n"
    with pytest.raises(SceneError, match=r"s.toml:11: 'fracture.enabled': is true but the material's toughness"):
        parse_scene(text, "s.toml")


def test_the_python_api_warns_about_a_switch_that_does_nothing():
    mesh = read_mesh("meshes/bar.msh")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        sim = Simulation(mesh, preset("glass"), viscosity=True)
    assert not sim.viscosity
    assert any("'viscosity'" in str(x.message) and "would do nothing" in str(x.message) for x in w)
    assert sim.warnings and "viscosity" in sim.warnings[0]


@pytest.mark.parametrize("spelling", ['"inf"', "inf", "+inf"])
def test_infinite_toughness_can_be_written(spelling):
    sc = parse_scene(BASE + f"toughness = {spelling}\n", "t.toml")
    assert math.isinf(sc.data["material_object"].toughness)
    with pytest.raises(SceneError, match=r"t.toml:9: 'material.toughness': must be a number >= 0 or \"inf\""):
        parse_scene(BASE + 'toughness = "infinite"\n', "t.toml")
    with pytest.raises(SceneError, match=r"t.toml:9: 'material.toughness': must be finite"):
        parse_scene(BASE + "toughness = -inf\n", "t.toml")


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + BASE.encode("utf-8"))
    assert load_scene(f).name == "ok"
    assert parse_scene("\ufeff" + BASE, "bom.toml").name == "ok"


def test_a_latin1_scene_is_refused_naming_the_file_and_line(tmp_path):
    f = tmp_path / "latin.toml"
    f.write_bytes(BASE.replace('name = "ok"', 'name = "ok"\ndescription = "d\xe9formation"').encode("latin-1"))
    with pytest.raises(SceneError) as e:
        load_scene(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}:3: not UTF-8 text (byte 0xe9"), msg
