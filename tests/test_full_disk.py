"""A real full disk: a run on a 2 MB tmpfs runs into ENOSPC, says so in one line, and loses nothing.

The tmpfs is filled with a file of the user's until only a part of the run's outputs fits; the
run stops at the first write that does not fit. Freeing space (the user's file deleted) and
``ductile run --resume`` (or, when the disk was full before the first checkpoint, the same
command again) must give the uninterrupted run's outputs byte for byte (docs/scenes.md, "Life
cycle of a run directory"). ``test_lifecycle.py`` injects the same error at each final write;
here the kernel raises it, wherever the outputs happen to cross the limit.

Mounting needs root (CAP_SYS_ADMIN); elsewhere the tests are skipped, saying so.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ductile.cli import main
from ductile.output.ownership import MARKER

SCENE = """
[scene]
name = "disk"
[mesh]
box = { size = [1.0, 0.2, 0.2], h = 0.1 }
[material]
preset = "demo_brittle"
[time]
duration = 0.002
frames = 6
[output]
pictures = false
[[bc]]
type = "velocity"
nodes = { group = "xmax" }
value = [0.1, 0.0, 0.0]
"""


def _mount(d: Path) -> None:
    d.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command: a 2 MB tmpfs cannot be mounted here")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"mounting a 2 MB tmpfs needs root (CAP_SYS_ADMIN): {r.stderr.strip() or r.returncode}")


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MB tmpfs, unmounted afterwards."""
    d = tmp_path / "disk"
    _mount(d)
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    (d / "s.toml").write_text(SCENE)
    assert main(["run", str(d / "s.toml"), "-o", str(d / "run"), "--quiet"]) == 0
    return d / "s.toml", d / "run"


def _free(d: Path) -> int:
    st = os.statvfs(d)
    return st.f_bavail * st.f_frsize


def _size(d: Path) -> int:
    return sum(p.stat().st_size for p in d.rglob("*") if p.is_file())


def _outputs(d: Path) -> dict:
    """Every output byte for byte, ``state.npz`` array for array (its zip holds time stamps);
    ``summary.json`` and the marker hold wall times and a run id and are compared by their file list."""
    out: dict = {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
                 if p.is_file() and p.name not in ("summary.json", MARKER, "state.npz")}
    with np.load(d / "state.npz") as z:
        out["state.npz"] = {k: (z[k].dtype.str, z[k].tobytes()) for k in z.files}
    out["files"] = sorted(json.loads((d / "summary.json").read_text())["files"])
    return out


@pytest.mark.parametrize("fits", [pytest.param(0.05, marks=pytest.mark.slow), pytest.param(0.5, marks=pytest.mark.slow),
                                  pytest.param(1.02, marks=pytest.mark.slow), 1.08],
                         ids=["fits-5%", "fits-50%", "fits-102%", "fits-108%"])
def test_a_full_disk_is_one_line_and_resume_after_freeing_space_loses_nothing(reference, small_disk, capsys,
                                                                                fits):
    """``fits``: the room left on the disk, as a part of the uninterrupted run's outputs (450 kB;
    the checkpoint and the temporary copies take room too while the run lives). Measured when
    the test was written: 5% stops at frame 0, before the first checkpoint (the command is run
    again); 50% at frame 3; 102% at the marker; 108% at state.npz, the first final output. Each
    holds whichever write the limit falls on: one line naming the file, nothing lost."""
    sc, ref = reference
    room = int(fits * _size(ref))
    filler = small_disk / "my_data.bin"
    filler.write_bytes(b"\0" * (_free(small_disk) - room))
    mine = filler.read_bytes()
    out = small_disk / "run"
    code = main(["run", str(sc), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and "no space left on the device" in err[0], err
    named = err[0].split("ductile run: error: ", 1)[1].split(": no space", 1)[0]
    assert Path(named).parent.is_relative_to(out) and not Path(named).name.startswith(".tmp"), err
    assert filler.read_bytes() == mine  # the user's file untouched
    resumable = (out / "checkpoint.npz").is_file()
    assert (f"`ductile run --resume {out}`" in err[0]) == resumable, err
    assert list(out.rglob(".tmp*")) == []  # no temporary file fills the disk after the error

    filler.unlink()  # the user frees space
    again = ["run", "--resume", str(out)] if resumable else ["run", str(sc), "-o", str(out)]
    assert main([*again, "--quiet"]) == 0, capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert not (out / "checkpoint.npz").exists()
    assert _outputs(out) == _outputs(ref)
