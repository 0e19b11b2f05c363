"""Run directories: one writer at a time, checked files, a manifest that stays inside its folder.

Concurrency is tested with real processes (a live run and a second ``ductile run`` on the same
folder); the file checks with real runs whose files are then deleted, truncated or edited.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ductile.errors import CommandError
from ductile.output.lock import LOCK_NAME, DirectoryLock
from ductile.output.ownership import MARKER

RUN = [sys.executable, "-m", "ductile", "run"]

SCENE = """
[scene]
name = "safe"
[mesh]
box = {{ size = [1.0, 0.2, 0.2], h = 0.1 }}
[material]
preset = "demo_brittle"
[time]
duration = {duration}
frames = {frames}
[output]
pictures = {pictures}
checkpoint_every = 0.05
[[bc]]
type = "velocity"
nodes = {{ group = "xmax" }}
value = [0.1, 0.0, 0.0]
"""


def scene(d: Path, duration=0.002, frames=2, pictures="false") -> Path:
    p = d / "s.toml"
    p.write_text(SCENE.format(duration=duration, frames=frames, pictures=pictures))
    return p


def run(*args, cwd=None):
    return subprocess.run(RUN + [str(a) for a in args], capture_output=True, text=True, timeout=600, cwd=cwd)


def refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr


def tree(path: Path) -> dict:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def interrupted_run(d: Path, out: Path, frames_before=1, **kw) -> None:
    """A run stopped by SIGINT once ``frames_before`` frames (after the first) are written."""
    p = subprocess.Popen(RUN + [str(scene(d, **kw)), "-o", str(out), "--quiet", "--max-steps", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while not (out / "frames" / f"frame_{frames_before:04d}.vtu").exists():
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 130, err
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    r = run(scene(d), "-o", d / "run", "--quiet")
    assert r.returncode == 0, r.stderr
    return d / "run"


# ---- W1: one writer -------------------------------------------------------------------------
def test_a_live_run_is_locked_against_overwrite_and_resume_and_the_lock_goes_with_it(tmp_path):
    sc = scene(tmp_path, duration=1.0, frames=100)
    out = tmp_path / "run"
    live = subprocess.Popen(RUN + [str(sc), "-o", str(out), "--quiet", "--max-steps", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while not (out / "checkpoint.npz").exists():
            assert live.poll() is None and time.monotonic() < deadline, live.communicate()
            time.sleep(0.02)
        for argv in ([sc, "-o", out, "--overwrite", "--quiet"], ["--resume", out, "--quiet"]):
            r = run(*argv)
            refused(r, str(out), f"pid {live.pid}", "being written")
        assert live.poll() is None  # the refusals did not disturb it
    finally:
        live.send_signal(signal.SIGTERM)
        _, err = live.communicate(timeout=600)
    assert live.returncode == 143, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert s["frames"] == len([f for f in s["files"] if f.startswith("frames/")])  # no frame twice
    assert not (out / LOCK_NAME).exists()  # released with the process
    DirectoryLock(out).acquire().release()


def test_resume_reads_the_checkpoint_once(tmp_path, monkeypatch):
    """State and frame list come from one reading (two readings could see two checkpoints)."""
    import ductile.state as state_mod
    from ductile.output.rundir import resume_run

    out = tmp_path / "run"
    interrupted_run(tmp_path, out, duration=0.004, frames=4)
    calls = []
    real = state_mod.load_state

    def counting(path):
        calls.append(Path(path).name)
        return real(path)

    monkeypatch.setattr(state_mod, "load_state", counting)
    _, summary = resume_run(out)
    assert summary["status"] == "ok"
    assert calls.count("checkpoint.npz") == 1, calls


# ---- W2: the files a summary lists are there and are the run's --------------------------------
@pytest.mark.parametrize("damage", ["delete", "truncate"])
def test_resume_refuses_when_a_frame_written_before_the_checkpoint_is_gone_or_changed(tmp_path, damage):
    out = tmp_path / "run"
    interrupted_run(tmp_path, out, duration=0.004, frames=4, frames_before=2)
    f = out / "frames" / "frame_0001.vtu"
    if damage == "delete":
        f.unlink()
    else:
        f.write_bytes(f.read_bytes()[:100])
    r = run("--resume", out, "--quiet")
    refused(r, "frames/frame_0001.vtu", "--overwrite")
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"  # not called complete


def test_every_listed_file_is_recorded_with_its_size_and_hash(good_run):
    import hashlib

    marker = json.loads((good_run / MARKER).read_text())
    listed = json.loads((good_run / "summary.json").read_text())["files"]
    for rel in listed:
        if rel == "summary.json":
            continue
        data = (good_run / rel).read_bytes()
        assert marker["hashes"][rel] == [len(data), hashlib.sha256(data).hexdigest()], rel


# ---- D5: the manifest names only paths inside the folder ----------------------------------
@pytest.mark.parametrize("entry", ["../victim.txt", "/tmp/victim.txt", "frames/../../victim.txt", "./x", ""])
def test_a_marker_naming_paths_outside_its_folder_is_refused_and_nothing_is_deleted(good_run, tmp_path, entry):
    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    m = json.loads((d / MARKER).read_text())
    m["manifest"].append(entry.replace("/tmp/victim.txt", str(victim)))
    (d / MARKER).write_text(json.dumps(m))
    before = tree(d)
    for argv in ([scene(tmp_path), "-o", d, "--overwrite", "--quiet"], ["--resume", d, "--quiet"]):
        refused(run(*argv), "is not a path inside the run directory")
    assert victim.read_text() == "keep" and tree(d) == before


def test_overwrite_refuses_a_listed_file_that_is_no_longer_the_runs(good_run, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    (d / "energy.csv").write_text("the user's own table, saved under the run's name\n")
    before = tree(d)
    refused(run(scene(tmp_path), "-o", d, "--overwrite", "--quiet"), "energy.csv", "not what the run wrote")
    assert tree(d) == before


# ---- D7: a failed overwrite leaves the old run whole ------------------------------------
def test_an_overwrite_that_cannot_move_the_old_run_aside_changes_nothing(good_run, tmp_path, monkeypatch):
    import ductile.output.ownership as own
    from ductile.output.rundir import run_scene

    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    before = tree(d)
    real = os.rename

    def rename(a, b):
        if Path(a).name == "run.pvd":  # sorted after frames/ and energy.csv: those are moved back
            raise PermissionError(1, "Operation not permitted", str(a))
        return real(a, b)

    monkeypatch.setattr(own.os, "rename", rename)
    with pytest.raises(CommandError, match="cannot move the old run aside .*run.pvd.*nothing was changed"):
        run_scene(scene(tmp_path), d, overwrite=True)
    assert tree(d) == before


def test_an_overwrite_whose_new_run_fails_before_its_first_frame_puts_the_old_run_back(good_run, tmp_path,
                                                                                       monkeypatch):
    from ductile.output.rundir import RunDirectory, run_scene

    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    before = tree(d)

    def broken(self, sim):
        raise OSError(5, "Input/output error", "frames/frame_0000.vtu")

    monkeypatch.setattr(RunDirectory, "frame", broken)
    with pytest.raises(OSError, match="Input/output error"):
        run_scene(scene(tmp_path), d, overwrite=True)
    assert tree(d) == before


def test_a_successful_overwrite_removes_the_old_run_it_set_aside(good_run, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    old_id = json.loads((d / MARKER).read_text())["run_id"]
    r = run(scene(tmp_path), "-o", d, "--overwrite", "--quiet")
    assert r.returncode == 0, r.stderr
    marker = json.loads((d / MARKER).read_text())
    assert marker["run_id"] != old_id and "aside" not in marker
    assert sorted(tree(d)) == sorted([MARKER] + [m for m in marker["manifest"] if not m.endswith("/")])


# ---- W8, W9: resume keeps the backend and adds up the wall time ------------------------------
def test_resume_refuses_another_backend(tmp_path):
    pytest.importorskip("numba")
    out = tmp_path / "run"
    interrupted_run(tmp_path, out, duration=0.004, frames=4)
    refused(run("--resume", out, "--backend", "numba", "--quiet"), "backend numpy", "--backend numba")
    r = run("--resume", out, "--backend", "numpy", "--quiet")  # the same backend is fine
    assert r.returncode == 0, r.stderr


def test_wall_time_sums_the_legs_of_a_resumed_run(tmp_path):
    """The first leg sleeps 0.6 s inside the run; the resumed leg takes a few steps. The final
    wall_time must include the first leg (>= 0.6 s) and steps_per_second be steps over it."""
    from ductile.output.rundir import resume_run, run_scene

    def slow_then_stop(sim, event, info):
        if event == "frame" and info["frame"] == 1:
            time.sleep(0.6)
            os.kill(os.getpid(), signal.SIGINT)  # the run's handler: a clean stop at the next step

    out = tmp_path / "run"
    _, s1 = run_scene(scene(tmp_path, duration=0.004, frames=4), out,
                      before_run=lambda sim, d: sim.hooks.append(slow_then_stop))
    assert s1["status"] == "interrupted" and s1["wall_time"] >= 0.6
    _, s2 = resume_run(out)
    assert s2["status"] == "ok"
    assert s2["wall_time"] >= s1["wall_time"]
    assert s2["steps_per_second"] == pytest.approx(s2["steps"] / s2["wall_time"], rel=1e-12)


# ---- messages -----------------------------------------------------------------------------
def test_resume_of_a_folder_without_a_marker_says_so(tmp_path):
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "notes.txt").write_text("keep")
    refused(run("--resume", tmp_path / "plain", "--quiet"), "not a run directory", "resume")
    assert "clear" not in run("--resume", tmp_path / "plain").stderr
    assert sorted(os.listdir(tmp_path / "plain")) == ["notes.txt"]  # no lock file left in it


def test_resume_of_an_empty_path_is_refused(tmp_path):
    r = run("--resume", "", "--quiet", cwd=tmp_path)
    refused(r, "--resume needs the run directory")
    assert not (tmp_path / "runs").exists()


def test_resume_of_a_finished_run_says_it_finished(good_run):
    refused(run("--resume", good_run, "--quiet"), "the run finished", "status 'ok'")


def test_resume_of_a_run_killed_before_its_first_checkpoint_starts_it_again(good_run, tmp_path):
    """No step to keep: --resume runs it from the start, as the marker records it, to the same frames."""
    d = tmp_path / "run"
    shutil.copytree(good_run, d)
    for f in ("summary.json", "state.npz", "run.pvd", "energy.csv", "frames/frame_0001.vtu", "frames/frame_0002.vtu"):
        (d / f).unlink()  # as a run killed right after its first frame leaves it (no checkpoint yet)
    r = run("--resume", d, "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads((d / "summary.json").read_text())["status"] == "ok"
    for f in ("frames/frame_0000.vtu", "frames/frame_0002.vtu", "energy.csv"):
        assert (d / f).read_bytes() == (good_run / f).read_bytes(), f


def test_resume_without_a_checkpoint_after_an_interruption_does_not_say_it_finished(tmp_path):
    out = tmp_path / "run"
    interrupted_run(tmp_path, out, duration=0.004, frames=4)
    (out / "checkpoint.npz").unlink()
    r = run("--resume", out, "--quiet")
    refused(r, "never wrote one, or it was removed", "'interrupted'")
    assert "finished" not in r.stderr


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_a_truncated_or_corrupt_checkpoint_is_one_line(tmp_path, damage):
    out = tmp_path / "run"
    interrupted_run(tmp_path, out, duration=0.004, frames=4)
    ck = out / "checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2] if damage == "truncate" else b"PK\x03\x04garbage")
    refused(run("--resume", out, "--quiet"), "checkpoint.npz", "checkpoint")


def test_resume_from_another_working_folder_uses_the_scenes_own_mesh(tmp_path):
    """The scene's folder is stored absolute: a resume elsewhere must not pick up another bar.msh."""
    from ductile import meshing
    from ductile.io import read_mesh

    src = tmp_path / "src"
    src.mkdir()
    meshing.box((1.0, 0.2, 0.1), 0.1, output=src / "bar.msh")
    text = scene(src, duration=0.004, frames=4).read_text().replace(
        "box = { size = [1.0, 0.2, 0.2], h = 0.1 }", 'file = "bar.msh"')
    (src / "s.toml").write_text(text)
    out = tmp_path / "run"
    p = subprocess.Popen(RUN + ["s.toml", "-o", str(out), "--quiet"], cwd=src, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    while not (out / "frames" / "frame_0001.vtu").exists():
        assert p.poll() is None, p.communicate()
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=600)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    meshing.box((2.0, 0.2, 0.1), 0.1, output=elsewhere / "bar.msh")  # a different bar.msh here
    r = run("--resume", out, "--quiet", cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    mine = read_mesh(src / "bar.msh").n_elements
    assert mine != read_mesh(elsewhere / "bar.msh").n_elements
    assert json.loads((out / "summary.json").read_text())["parameters"]["mesh"]["elements"] == mine
