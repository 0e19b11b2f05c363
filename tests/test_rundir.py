"""Run directories never destroy a user's data, and a run's status never lies.

Each data-loss case plants a sentinel file that must survive; every refusal
is one line on stderr with exit status 2 and no traceback.
"""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ductile.errors import CommandError
from ductile.scene import build_simulation
from helpers import SMALL_BOX, run_scene_text

MARKER = ".ductile-run"  # the contract: the marker's name (ductile.output.ownership.MARKER)

RUN = [sys.executable, "-m", "ductile", "run"]

BOX = SMALL_BOX


def scene(tmp_path: Path, name="small", bc_group="xmax", mesh=BOX, file="scene.toml") -> Path:
    p = tmp_path / file
    p.write_text(run_scene_text(name, mesh, bc_group))
    return p


def run(*args, cwd=None, env=None):
    return subprocess.run(RUN + [str(a) for a in args], capture_output=True, text=True, timeout=600, cwd=cwd,
                          env=env)


def refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    # one line of refusal; the small test box (h = its thickness) adds its CoarseMeshWarning line
    lines = [ln for ln in r.stderr.strip().splitlines() if "CoarseMeshWarning" not in ln
             and "gives 1 element size across" not in ln]
    assert "Traceback" not in r.stderr and len(lines) == 1, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr


def tree(path: Path) -> dict:
    """Every file under ``path`` with its bytes (to show that nothing changed)."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    out = d / "run"
    r = run(scene(d), "-o", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out


# ---- finding 1: --overwrite deletes only what a run wrote ------------------------------------
def test_overwrite_keeps_user_data_beside_a_summary_json(tmp_path):
    p = tmp_path / "p"
    (p / "precious").mkdir(parents=True)
    (p / "summary.json").write_text("{}")
    (p / "precious" / "thesis.tex").write_text("keep")
    r = run(scene(tmp_path), "-o", p, "--overwrite", "--quiet")
    refused(r, "not a run directory", MARKER)
    assert (p / "precious" / "thesis.tex").read_text() == "keep"


def test_overwrite_refuses_a_run_directory_holding_a_user_file_and_names_it(good_run, tmp_path):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    (d / "frames" / "notes.txt").write_text("keep")
    before = tree(d)
    r = run(scene(tmp_path), "-o", d, "--overwrite", "--quiet")
    refused(r, "frames/notes.txt", "no run wrote")
    assert tree(d) == before


def test_overwrite_replaces_a_run_it_wrote(good_run, tmp_path):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    old_id = json.loads((d / MARKER).read_text())["run_id"]
    (d / "frames" / "frame_0009.vtu").write_bytes(b"")  # not in the manifest: refused ...
    refused(run(scene(tmp_path), "-o", d, "--overwrite", "--quiet"), "frame_0009.vtu")
    (d / "frames" / "frame_0009.vtu").unlink()  # ... and once it is gone the run is replaced
    r = run(scene(tmp_path), "-o", d, "--overwrite", "--quiet")
    assert r.returncode == 0, r.stderr
    marker = json.loads((d / MARKER).read_text())
    assert marker["run_id"] != old_id
    assert sorted(tree(d)) == sorted([MARKER] + [m for m in marker["manifest"] if not m.endswith("/")])


@pytest.mark.parametrize("target", [".", ".."])
def test_overwrite_refuses_the_current_and_parent_folder(tmp_path, target):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    for d in (work, tmp_path / "a"):  # a summary.json made the old check take them for run directories
        (d / "sentinel.txt").write_text("keep")
        (d / "summary.json").write_text("{}")
    sc = scene(tmp_path)
    r = run(sc, "-o", target, "--overwrite", "--quiet", cwd=work)
    refused(r, "refusing")
    assert (work / "sentinel.txt").read_text() == "keep" and (tmp_path / "a" / "sentinel.txt").read_text() == "keep"


def test_overwrite_refuses_home_and_root(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / "sentinel.txt").write_text("keep")
    (home / "summary.json").write_text("{}")
    r = run(scene(tmp_path), "-o", home, "--overwrite", "--quiet", env={**os.environ, "HOME": str(home)})
    refused(r, "home folder")
    assert (home / "sentinel.txt").read_text() == "keep"
    # the root is refused before anything is looked at (check_target changes nothing)
    from ductile.output.ownership import check_target

    with pytest.raises(CommandError, match="filesystem root"):
        check_target(Path(os.path.abspath(os.sep)), overwrite=True)


def test_overwrite_never_follows_a_symbolic_link(good_run, tmp_path):
    import shutil

    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "sentinel.txt").write_text("keep")
    (outside / "summary.json").write_text("{}")
    link = tmp_path / "link"
    link.symlink_to(outside, target_is_directory=True)
    refused(run(scene(tmp_path), "-o", link, "--overwrite", "--quiet"), "symbolic link")
    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    (d / "frames" / "data").symlink_to(outside, target_is_directory=True)
    refused(run(scene(tmp_path), "-o", d, "--overwrite", "--quiet"), "frames/data (a symbolic link)")
    assert (outside / "sentinel.txt").read_text() == "keep"


@pytest.mark.parametrize("name", ["..", ".", "../../escaped", "a/b", ""])
def test_scene_name_must_be_a_plain_file_name(tmp_path, name):
    work = tmp_path / "w" / "x"
    work.mkdir(parents=True)
    (work / "sentinel.txt").write_text("keep")
    r = run(scene(tmp_path, name=name), "--overwrite", "--quiet", cwd=work)
    refused(r, "scene.name", "plain file name")
    assert sorted(p.name for p in work.iterdir()) == ["sentinel.txt"]
    assert not (tmp_path / "escaped").exists()


# ---- finding 3: nothing is touched before the scene, mesh and simulation are good ----------
def test_a_scene_with_a_typo_leaves_the_good_run_intact(good_run, tmp_path):
    before = tree(good_run)
    r = run(scene(tmp_path, bc_group="xmaxx"), "-o", good_run, "--overwrite", "--quiet")
    refused(r, "xmaxx")
    assert tree(good_run) == before


def test_a_mesh_kept_inside_the_run_directory_is_never_deleted(good_run, tmp_path):
    import shutil

    from ductile.meshing import box

    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    box((1.0, 0.2, 0.1), 0.1, output=d / "mesh.msh")
    r = run(scene(tmp_path, mesh=f'file = "{d / "mesh.msh"}"'), "-o", d, "--overwrite", "--quiet")
    refused(r, "mesh.msh", "no run wrote")
    assert (d / "mesh.msh").stat().st_size > 0


@pytest.mark.parametrize("case", ["missing mesh", "garbage mesh", "empty selection", "gmsh error", "bad override"])
def test_a_refused_run_leaves_nothing_behind(tmp_path, case):
    out = tmp_path / "out"
    args = ["-o", out, "--quiet"]
    if case == "missing mesh":
        sc = scene(tmp_path, mesh='file = "nowhere.msh"')
    elif case == "garbage mesh":
        (tmp_path / "bad.vtu").write_text("not a mesh")
        sc = scene(tmp_path, mesh='file = "bad.vtu"')
    elif case == "empty selection":
        sc = scene(tmp_path)
        sc.write_text(sc.read_text().replace('{ group = "xmax" }', "{ box = { lo = [5, 5, 5], hi = [6, 6, 6] } }"))
    elif case == "gmsh error":
        (tmp_path / "bad.geo").write_text("Point(1) = {0, 0, 0\n")
        sc = scene(tmp_path, mesh='geo = { file = "bad.geo", h = 0.1 }')
    else:
        sc, args = scene(tmp_path), args + ["--dt", "-1"]
    r = run(sc, *args)
    # the exit status of a garbage mesh (meshio's own message, status 1) belongs to the
    # mesh-input validation; here: refused, no traceback, and no directory left behind
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


# ---- finding 4: the final state is checked; a large step is said and refused ----------------
def test_a_run_that_inverts_in_its_last_step_fails(tmp_path):
    # 0.8 ms is ~8 times the bound of bar_pull: five steps of it invert elements in
    # the fifth, i.e. the final state, which the old check (at the start of each
    # force evaluation) never saw.
    out = tmp_path / "blowup"
    r = run("bar_pull", "--dt", "0.0008", "--duration", "0.004", "--frames", "1", "--force", "--quiet", "-o", out)
    assert r.returncode == 3, r.stderr
    assert "inverted" in r.stderr and "step 5 " in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "inverted" in s["error"]


def test_a_step_above_the_bound_is_warned_with_quiet_and_refused_far_above(tmp_path):
    sim = build_simulation(scene(tmp_path))
    r = run(scene(tmp_path), "--dt", 1.5 * sim.stable_dt, "--quiet", "-o", tmp_path / "a")
    assert r.returncode == 0 and "warning" in r.stderr and "exceeds the stable bound" in r.stderr, r.stderr
    r = run(scene(tmp_path), "--dt", 3 * sim.stable_dt, "--quiet", "-o", tmp_path / "b")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "times the stable bound" in r.stderr.splitlines()[-1] and "--force" in r.stderr.splitlines()[-1]
    assert not (tmp_path / "b").exists()


def test_check_state_finds_an_inverted_final_state():
    from ductile.simulation import SimulationError

    sim = build_simulation("bar_pull")
    sim.check_state()  # the rest state passes
    sim.state.x[:, 0] *= -1.0  # a mirror image: every element inverted
    with pytest.raises(SimulationError, match="inverted"):
        sim.check_state()


# ---- finding 5: gmsh leaves Ctrl-C to the run ----------------------------------------------
def test_meshing_keeps_the_python_sigint_handler():
    from ductile.meshing import box

    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    box((1.0, 0.2, 0.1), 0.1)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
