"""Every entry point refuses bad input with one clear error: a table of bad inputs.

Each row is one bad input to the command line (scene, mesh, material, oracle
or the command line itself), run in process through :func:`ductile.cli.main`
(the console script's own function). Each row asserts the exit status 2,
that the message is one line naming what is wrong (a fragment of it is the
row's expectation), and, for ``ductile run``, that the refused run left no
run directory behind. A few rows run the real console script in a
subprocess to check that no traceback reaches the terminal.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Callable

import meshio
import numpy as np
import pytest

from helpers import MESHES

from ductile.cli import main
from ductile.errors import MixedMeshWarning, MeshError
from ductile.io import read_mesh

BAR = MESHES / "bar_coarse.msh"

#: One positive tetrahedron and a second one sharing its face (0, 1, 2).
P5 = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]]
T2 = [[0, 1, 2, 3], [0, 2, 1, 4]]

ELEMENT_OK = {"material": {"lambda": 1e6, "mu": 1e6},
              "elements": [{"rest": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                            "position": [[0, 0, 0], [1.1, 0, 0], [0, 1, 0], [0, 0, 1]]}]}
FRACTURE_OK = {"points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], "tets": [[0, 1, 2, 3]],
               "node": 0, "normal": [1, 0, 0]}


def scene_text(mesh: str = f'file = "{BAR.as_posix()}"', material: str = 'preset = "demo_brittle"',
               extra: str = "", time: str = "duration = 0.001\nframes = 1") -> str:
    """A small valid scene with one part replaced."""
    return (f"[mesh]\n{mesh}\n[material]\n{material}\n[time]\n{time}\n[output]\npictures = false\n"
            f"vtu = false\n{extra}")


def vtu(points, cells, kind: str = "tetra") -> Callable[[Path], str]:
    """A mesh file written by meshio with the given (possibly bad) points and cells."""
    def make(d: Path) -> str:
        f = d / "bad.vtu"
        meshio.write(f, meshio.Mesh(np.asarray(points, dtype=float), [(kind, np.asarray(cells))]))
        return f.as_posix()
    return make


def text_file(name: str, content: str | bytes) -> Callable[[Path], str]:
    def make(d: Path) -> str:
        f = d / name
        (f.write_bytes if isinstance(content, bytes) else f.write_text)(content)
        return f.as_posix()
    return make


def msh_with_bad_node() -> Callable[[Path], str]:
    """bar_coarse.msh with the first tetrahedron's first node tag replaced by one no node has."""
    def make(d: Path) -> str:
        lines = BAR.read_text().splitlines()
        i = lines.index("$Elements") + 2
        while lines[i].split()[2] != "4":  # entity block header: dim tag type count; type 4 = tetra
            i += int(lines[i].split()[3]) + 1
        row = lines[i + 1].split()
        row[1] = "999999"
        lines[i + 1] = " ".join(row)
        f = d / "badnode.msh"
        f.write_text("\n".join(lines) + "\n")
        return f.as_posix()
    return make


def mesh_scene(make_mesh: Callable[[Path], str]) -> Callable[[Path], list[str]]:
    """argv for ``ductile run`` on a scene that reads the mesh ``make_mesh`` writes."""
    def argv(d: Path) -> list[str]:
        (d / "s.toml").write_text(scene_text(mesh=f'file = "{make_mesh(d)}"'))
        return ["run", str(d / "s.toml"), "-o", str(d / "out"), "--quiet"]
    return argv


def scene(**parts: str) -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        (d / "s.toml").write_text(scene_text(**parts))
        return ["run", str(d / "s.toml"), "-o", str(d / "out"), "--quiet"]
    return argv


def raw_scene(text: str) -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        (d / "s.toml").write_text(text)
        return ["run", str(d / "s.toml"), "-o", str(d / "out"), "--quiet"]
    return argv


def args(*a: str) -> Callable[[Path], list[str]]:
    """Fixed argv; ``{d}`` becomes the test's folder."""
    return lambda d: [x.replace("{d}", str(d)) for x in a]


def oracle(kind: str, doc) -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        f = d / "in.json"
        f.write_text(doc if isinstance(doc, str) else json.dumps(doc))
        return ["oracle", kind, str(f)]
    return argv


FRACTURE_SPHERE = """
[fracture]
enabled = true
[[obstacle]]
type = "plane"
point = [0.0, 0.0, -0.01]
normal = [0.0, 0.0, 1.0]
stiffness = 1e20
"""

# (id, argv builder, message fragment). Exit status 2 for every row.
ROWS = [
    # ---- scene files ------------------------------------------------------------------------
    ("scene-missing-file", args("run", "{d}/nope.toml", "-o", "{d}/out"), "no such scene file"),
    ("scene-unknown-builtin", args("run", "no_such_scene", "-o", "{d}/out"), "unknown scene 'no_such_scene'"),
    ("scene-not-toml", raw_scene("[mesh\nfile = 1\n"), "not valid TOML"),
    ("scene-unknown-key", scene(extra="[bogus]\nx = 1\n"), "'bogus': unknown key"),
    ("scene-no-mesh", raw_scene('[material]\npreset = "demo_brittle"\n'), "missing key 'mesh'"),
    ("scene-two-meshes", scene(mesh=f'file = "{BAR.as_posix()}"\nbox = {{ size = [1, 1, 1], h = 0.5 }}'),
     "give exactly one of file, box, cylinder, sphere, geo"),
    ("scene-negative-duration", scene(time="duration = -1.0"), "'time.duration'"),
    ("scene-dt-word", scene(time='dt = "fast"'), "'time.dt'"),
    ("scene-frames-float", scene(time="frames = 1.5"), "must be an integer"),
    ("scene-unknown-group", scene(extra='[[bc]]\ntype = "fixed"\nnodes = { group = "nowhere" }\n'), "nowhere"),
    ("scene-bad-bc-type", scene(extra='[[bc]]\ntype = "glue"\nnodes = { group = "xmin" }\n'), "'bc[0].type'"),
    ("scene-sphere-no-radius", scene(extra='[[obstacle]]\ntype = "sphere"\n'), "needs 'radius'"),
    ("scene-unknown-field", scene(extra='fields = ["temperature"]\n'), "unknown field 'temperature'"),
    ("scene-gravity-two", scene(extra="[physics]\ngravity = [0.0, -9.8]\n"), "'physics.gravity'"),
    ("scene-box-negative-h", scene(mesh="box = { size = [1.0, 0.2, 0.1], h = -0.05 }"), "'mesh.box.h'"),
    # ---- mesh files -------------------------------------------------------------------------
    ("mesh-missing", mesh_scene(lambda d: (d / "none.msh").as_posix()), "no such mesh file"),
    ("mesh-is-directory", mesh_scene(lambda d: (d / "adir.msh").mkdir() or (d / "adir.msh").as_posix()),
     "is a directory, not a mesh file"),
    ("mesh-unknown-extension", mesh_scene(text_file("m.mymesh", BAR.read_text())),
     "unknown mesh file extension '.mymesh'"),
    ("mesh-empty-msh", mesh_scene(text_file("e.msh", "")), "cannot read as a gmsh mesh file"),
    ("mesh-garbage-msh", mesh_scene(text_file("g.msh", "hello, not a mesh\n")), "cannot read as a gmsh mesh file"),
    ("mesh-truncated-msh", mesh_scene(text_file("t.msh", BAR.read_text()[:2000])),
     "cannot read as a gmsh mesh file"),
    ("mesh-binary-garbage-vtu", mesh_scene(text_file("b.vtu", bytes(range(256)) * 4)),
     "cannot read as a vtu mesh file"),
    ("mesh-msh-unknown-node-tag", mesh_scene(msh_with_bad_node()), "badnode.msh"),
    ("mesh-index-out-of-range", mesh_scene(vtu(P5, [[0, 1, 2, 3], [0, 2, 1, 9]])),
     "outside the file's 5 nodes"),
    ("mesh-non-manifold", mesh_scene(vtu(P5 + [[1, 1, 1]], T2 + [[0, 2, 1, 5]])),
     "non-manifold mesh: face with nodes [0, 1, 2] is shared by 3 elements"),
    ("mesh-huge-coordinates", mesh_scene(vtu(np.array(P5) * 1e200, T2)), "beyond the float64 range"),
    ("mesh-nan-coordinate", mesh_scene(vtu(P5[:4] + [[0, 0, float("nan")]], T2)), "non-finite coordinates"),
    ("mesh-zero-volume", mesh_scene(vtu(P5 + [[0.5, 0.5, 0]], T2 + [[0, 1, 2, 5]])), "zero volume"),
    ("mesh-repeated-node", mesh_scene(vtu(P5, [[0, 1, 2, 3], [0, 2, 2, 4]])), "repeat a node"),
    ("mesh-no-tetrahedra", mesh_scene(vtu(P5[:3], [[0, 1, 2]], kind="triangle")), "no tetrahedra"),
    ("mesh-geo-missing", scene(mesh='geo = { file = "nowhere.geo" }'), "no such geometry file"),
    ("mesh-geo-garbage", lambda d: text_file("bad.geo", "Point(1) = {0, 0, 0, ;\n")(d) and
     scene(mesh=f'geo = {{ file = "{(d / "bad.geo").as_posix()}", h = 0.1 }}')(d), "gmsh:"),
    # ---- materials and the step they imply --------------------------------------------------
    ("material-unknown-preset", scene(material='preset = "unobtainium"'), "unknown preset"),
    ("material-negative-young", scene(material="young = -1e6\npoisson = 0.3"), "'material.young': must be > 0"),
    ("material-poisson-half", scene(material="young = 1e6\npoisson = 0.5"), "'material'"),
    ("material-zero-density", scene(material='preset = "demo_brittle"\ndensity = 0.0'), "density"),
    ("material-wave-speed-overflow", scene(material="lambda = 1e308\nmu = 1e308"), "outside the float64 range"),
    ("material-huge-young", scene(material='preset = "demo_brittle"\nyoung = 1e30\npoisson = 0.3'),
     "the step is set by the elastic (CFL) bound: wave speed"),
    ("material-tiny-density", scene(material='preset = "demo_brittle"\ndensity = 1e-12'),
     "density 1e-12 kg/m^3"),
    ("material-huge-viscosity", scene(material='preset = "demo_brittle"\npsi = 1e12'),
     "the step is set by the viscous bound"),
    ("contact-huge-stiffness", scene(extra=FRACTURE_SPHERE.replace("[fracture]\nenabled = true\n", "")),
     "the step is set by the contact bound (penalty stiffness 1e+20"),
    ("fracture-zero-toughness", scene(material='preset = "demo_brittle"\ntoughness = 0.0',
                                      extra="[fracture]\nenabled = true\n"), "fracture with toughness 0"),
    ("fracture-zero-fracture-stress", scene(material='preset = "demo_brittle"\nfracture_stress = 0.0',
                                            extra='[fracture]\nenabled = true\ncriterion = "stress"\n'),
     "fracture_stress is 0 (fracture with fracture_stress 0"),
    # demo_brittle E = 5 MPa: toughness 1e-9 N over any node area below 1 m^2, or 1e-6 Pa, is a strain far below 1e-9
    ("fracture-tiny-toughness", scene(material='preset = "demo_brittle"\ntoughness = 1e-9',
                                      extra="[fracture]\nenabled = true\n"), "below 1e-09"),
    ("fracture-tiny-fracture-stress", scene(material='preset = "demo_brittle"\nfracture_stress = 1e-6',
                                            extra='[fracture]\nenabled = true\ncriterion = "stress"\n'),
     "below 1e-09"),
    # 1 m^3 at h = 1 mm: 8.5e9 regular tetrahedra of edge h, over MAX_ELEMENTS; refused before gmsh
    ("mesh-h-far-too-small", scene(mesh="box = { size = [1.0, 1.0, 1.0], h = 0.001 }"),
     "would have about 8.49e+09 tetrahedra"),
    ("cli-bench-infinite-size", args("bench", "--sizes", "inf"), "whole number of elements"),
    ("cli-bench-huge-size", args("bench", "--sizes", "1e30"), "whole number of elements"),
    ("cli-bench-json-root", args("bench", "--sizes", "200", "--json", "/"), "is a folder"),
    ("cli-bench-json-png", args("bench", "--sizes", "200", "--json", "{d}/out.png"), "would replace it"),
    ("cli-run-resume-empty", args("run", "--resume", "", "-o", "{d}/out"), "--resume needs the run directory"),
    # ---- oracles ----------------------------------------------------------------------------
    ("oracle-missing-file", args("oracle", "element", "{d}/none.json"), "no such input file"),
    ("oracle-directory", args("oracle", "element", "{d}"), "cannot read"),
    ("oracle-invalid-json", oracle("element", "{"), "invalid JSON at line 1"),
    ("oracle-not-object", oracle("element", "[]"), "expected a JSON object"),
    ("oracle-missing-material", oracle("element", {"elements": []}), "missing key 'material'"),
    ("oracle-negative-mu", oracle("element", {**ELEMENT_OK, "material": {"lambda": 1e6, "mu": -1}}), "'mu'"),
    ("oracle-nested-deeply", oracle("element", "[" * 5000 + "]" * 5000), "nested too deeply"),
    ("oracle-nan-literal", oracle("element", json.dumps(ELEMENT_OK).replace("1000000.0", "NaN", 1)), "NaN"),
    ("oracle-fracture-node-range", oracle("fracture", {**FRACTURE_OK, "node": 7}), "index 7 is outside [0, 4)"),
    ("oracle-fracture-zero-normal", oracle("fracture", {**FRACTURE_OK, "normal": [0, 0, 0]}), "zero vector"),
    ("oracle-fracture-huge-index", oracle("fracture", {**FRACTURE_OK, "tets": [[0, 1, 2, 10**30]]}),
     "tets[0][3]: node index 1000000000000000000000000000000 is outside [0, 4)"),
    # ---- the command line itself ------------------------------------------------------------
    ("cli-run-negative-duration", args("run", "bar_pull", "-o", "{d}/out", "--duration", "-1", "--quiet"),
     "duration must be a positive number"),
    ("cli-run-zero-dt", args("run", "bar_pull", "-o", "{d}/out", "--dt", "0", "--quiet"), "'dt': must be > 0"),
    ("cli-run-negative-max-steps", args("run", "bar_pull", "-o", "{d}/out", "--max-steps", "-1", "--quiet"),
     "--max-steps must be >= 0"),
    ("cli-run-over-max-steps", args("run", "bar_pull", "-o", "{d}/out", "--duration", "1000", "--quiet"),
     "over --max-steps 2000000: the step is set by the elastic (CFL) bound"),
    ("cli-run-small-max-steps", args("run", "bar_pull", "-o", "{d}/out", "--max-steps", "10", "--quiet"),
     "steps of 7.49e-05 s for 0.2 s (estimated stepping time"),
    ("cli-run-output-is-file", lambda d: text_file("f", "x")(d) and ["run", "bar_pull", "-o", str(d / "f"),
                                                                      "--duration", "1e-4", "--quiet"],
     "exists and is a file"),
    ("cli-mesh-unknown-suffix", args("mesh", "box", "--size", "1", "1", "1", "--h", "0.5", "-o", "{d}/m.xyz"),
     "unknown mesh file extension '.xyz'"),
    ("cli-mesh-output-directory", args("mesh", "box", "--size", "1", "1", "1", "--h", "0.5", "-o", "{d}"),
     "is a directory"),
    ("cli-mesh-infinite-size", args("mesh", "box", "--size", "1", "1", "inf", "--h", "0.5", "-o", "{d}/m.msh"),
     "box size must be three positive numbers"),
    ("cli-mesh-geo-directory", args("mesh", "geo", "{d}", "-o", "{d}/m.msh"), "is a directory, not a geometry"),
    # 1 m^3 at h = 1 mm through `ductile mesh`: the estimate of mesh-h-far-too-small, refused before gmsh
    ("cli-mesh-h-far-too-small", args("mesh", "box", "--size", "1", "1", "1", "--h", "0.001", "-o", "{d}/m.msh"),
     "would have about 8.49e+09 tetrahedra"),
]


@pytest.mark.parametrize("argv, expect", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_bad_input_is_one_clear_error(tmp_path, capsys, argv, expect):
    a = argv(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. orientation fixes; the refusal is what is tested
        code = main(a)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith(f"ductile {a[0]}") and ": error: " in err[0], err
    assert expect in err[0], err
    if a[0] == "run":
        out = Path(a[a.index("-o") + 1])
        assert not out.is_dir(), f"refused run left {out} behind"


def test_the_table_covers_every_kind_of_input():
    kinds = {r[0].split("-")[0] for r in ROWS}
    assert {"scene", "mesh", "material", "oracle", "cli"} <= kinds
    assert len(ROWS) >= 40


@pytest.mark.parametrize("argv, expect", [
    (["mesh", "box", "--size", "1", "1", "1", "--h", "0.5", "-o", "m.xyz"], "unknown mesh file extension"),
    (["run", "bar_pull", "--duration", "1000", "--quiet"], "over --max-steps"),
], ids=["mesh-suffix", "max-steps"])
def test_console_script_prints_no_traceback(tmp_path, argv, expect):
    p = subprocess.run([sys.executable, "-m", "ductile", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert expect in p.stderr
    assert not (tmp_path / "runs").exists()


def test_debug_shows_the_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "ductile", "--debug", "mesh", "box", "--size", "1", "1", "1",
                        "--h", "0.5", "-o", "m.xyz"], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode != 0
    assert "Traceback" in p.stderr and "MeshError" in p.stderr


def test_mixed_mesh_warns_with_the_count_of_dropped_cells(tmp_path):
    # two tetrahedra plus one hexahedron and two wedges on the side: 3 dropped volume cells, the
    # triangles (a boundary group) are not counted
    pts = np.array(P5 + [[2, 0, 0], [3, 0, 0], [3, 1, 0], [2, 1, 0], [2, 0, 1], [3, 0, 1], [3, 1, 1], [2, 1, 1]],
                   dtype=float)
    cells = [("tetra", np.array(T2)), ("hexahedron", np.array([[5, 6, 7, 8, 9, 10, 11, 12]])),
             ("wedge", np.array([[5, 6, 7, 9, 10, 11], [5, 7, 8, 9, 11, 12]])), ("triangle", np.array([[0, 1, 2]]))]
    f = tmp_path / "mixed.vtu"
    meshio.write(f, meshio.Mesh(pts, cells))
    with pytest.warns(MixedMeshWarning, match=r"dropped 3 non-tetrahedral volume cells \(1 hexahedron, 2 wedge\)"):
        m = read_mesh(f)
    # the hexahedron's and wedges' nodes are used by no tetrahedron: dropped with them
    assert (m.n_elements, m.n_nodes) == (2, 5)


def test_read_mesh_checks_indices_before_remapping(tmp_path):
    f = tmp_path / "oob.vtu"
    meshio.write(f, meshio.Mesh(np.array(P5, float), [("tetra", np.array([[0, 1, 2, 3], [0, 2, 1, 5]]))]))
    with pytest.raises(MeshError, match=r"oob.vtu: tetra cell 1 of its block uses node indices \[0, 2, 1, 5\]"):
        read_mesh(f)


def test_stresses_beyond_float64_end_the_run_with_a_named_error_and_no_numpy_warning():
    # E = 1e300 Pa and three times the stable step: the stresses overflow within a few steps.
    # The run must stop with a SimulationError naming an element and the step, and numpy's
    # "overflow/invalid value encountered" warnings must not reach the user on the way.
    from ductile.material import lame_from_young
    from ductile.scene import build_simulation
    from ductile.simulation import SimulationError

    sim = build_simulation("bar_break")
    lam, mu = lame_from_young(1e300, 0.3)
    sim.material = sim.material.with_(lam=lam, mu=mu)
    sim.update_dt()
    sim.user_dt = sim.dt = 3 * sim.stable_dt
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        with pytest.raises(SimulationError, match=r"(?s)(?=.*element \d+)(?=.*at step \d+)") as err:
            sim.step(60)
    assert err.value.element is not None and err.value.step > 0
    assert not [x for x in w if issubclass(x.category, RuntimeWarning)]
