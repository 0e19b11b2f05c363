"""Fault injection on a run directory: a signal at every write call of a small run, then ``--resume``.

A small run (the 227-element bar of ``tests/test_lifecycle.py``, 3 frames, pictures on; the
checkpoints after the first step and at the end) is first run uninterrupted with every write counted: each
``Ownership.put`` (a frame, a checkpoint, a final output, the pictures) and the removal of the
checkpoint. Then, for each write call ``i`` in turn and each of SIGTERM and SIGKILL, the run is
started again with the signal sent to itself just before write ``i``, and resumed with
``ductile run --resume`` until its summary says ``ok`` (a SIGTERM ends with ``interrupted``,
resumed once; a SIGKILL leaves a killed directory).

Outcome of a scenario:

* ``identical``: complete (status ok, no checkpoint, no temporary file), the same file list as
  the uninterrupted run, every output byte for byte the same (frames, ``run.pvd``,
  ``energy.csv``, pictures), and ``state.npz`` array for array (the zip's time stamps differ);
  ``summary.json`` and the marker hold wall times and a run id and are not compared;
* ``different``: complete but some output differs;
* ``lost``: ``--resume`` refused or failed, or the directory is not complete.

Expected before measuring: every scenario ``identical`` (docs/scenes.md, "Life cycle of a run
directory"). ``python verification/studies/rundir_faults.py`` prints the counts; it takes a few
minutes (two to four processes per scenario) and is not part of the test suite.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SCENE = """
[scene]
name = "faults"
[mesh]
box = { size = [1.0, 0.2, 0.1], h = 0.1 }
[material]
preset = "demo_brittle"
[time]
duration = 0.003
frames = 3
[output]
pictures = true
checkpoint_every = 60.0
[[bc]]
type = "velocity"
nodes = { group = "xmax" }
value = [0.1, 0.0, 0.0]
"""

#: The child: the command line with a signal sent to itself just before write number ``at``
#: (``at = 0``: count the writes, print the count last).
CHILD = r"""
import os, signal, sys
from ductile.output import ownership as o
from ductile.cli import main

at, sig, argv = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
orig_put, orig_disown = o.Ownership.put, o.Ownership.disown
n = [0]

def tick():
    n[0] += 1
    if n[0] == at:
        os.kill(os.getpid(), getattr(signal, sig))

def put(self, rel, write):
    tick()
    return orig_put(self, rel, write)

def disown(self, rel):
    tick()
    return orig_disown(self, rel)

o.Ownership.put, o.Ownership.disown = put, disown
code = main(["run"] + argv)
if at == 0:
    print(n[0])
sys.exit(code)
"""


def _outputs(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and p.name not in ("summary.json", ".ductile-run", "state.npz")}


def _same_state(a: Path, b: Path) -> bool:
    A, B = np.load(a / "state.npz"), np.load(b / "state.npz")
    return sorted(A.files) == sorted(B.files) and all(
        A[k].dtype == B[k].dtype and np.array_equal(A[k], B[k]) for k in A.files)


def _child(at: int, sig: str, scene: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHILD, str(at), sig, str(scene), "-o", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=900)


def _outcome(ref: Path, out: Path) -> str:
    for _ in range(3):  # a SIGTERM leaves "interrupted": one resume; never more than two are needed
        s = out / "summary.json"
        if s.is_file() and json.loads(s.read_text()).get("status") == "ok" and not (out / "checkpoint.npz").exists():
            break
        r = subprocess.run([sys.executable, "-m", "ductile", "run", "--resume", str(out), "--quiet"],
                           capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            return "lost"
    else:
        return "lost"
    s_ref = json.loads((ref / "summary.json").read_text())
    s_out = json.loads((out / "summary.json").read_text())
    if list(out.rglob(".tmp*")) or sorted(s_ref["files"]) != sorted(s_out["files"]):
        return "different"
    return "identical" if _outputs(ref) == _outputs(out) and _same_state(ref, out) else "different"


def study(work: Path | None = None) -> dict:
    """Run every scenario; return the counts and the write-call count."""
    work = Path(tempfile.mkdtemp(prefix="ductile-faults-")) if work is None else work
    scene = work / "faults.toml"
    scene.write_text(SCENE)
    ref = work / "ref"
    r = _child(0, "SIGTERM", scene, ref)
    if r.returncode != 0:
        raise RuntimeError(f"the uninterrupted run failed: {r.stderr.strip()}")
    writes = int(r.stdout.split()[-1])
    counts = {"identical": 0, "different": 0, "lost": 0}
    rows = []
    for sig in ("SIGTERM", "SIGKILL"):
        for at in range(1, writes + 1):
            out = work / f"{sig}-{at:03d}"
            _child(at, sig, scene, out)
            if not out.exists():  # the signal came before the directory held anything: nothing to lose
                res = "identical" if _child(0, sig, scene, out).returncode == 0 and _outcome(ref, out) == "identical" \
                    else "lost"
            else:
                res = _outcome(ref, out)
            counts[res] += 1
            rows.append((sig, at, res))
    return {"writes": writes, "scenarios": len(rows), "counts": counts, "rows": rows}


def main() -> None:
    res = study()
    for sig, at, outcome in res["rows"]:
        print(f"{sig:<8} before write {at:>3}: {outcome}")
    c = res["counts"]
    print(f"{res['writes']} write calls x 2 signals = {res['scenarios']} scenarios: {c['identical']} identical, "
          f"{c['different']} different, {c['lost']} lost")


if __name__ == "__main__":
    main()
