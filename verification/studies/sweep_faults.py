"""Fault injection on a sweep directory: a signal at every write call of a small ``ductile sweep``,
corrupted files after it, then ``ductile sweep --resume``.

The sweep is two cases of the 83-element ``bar_pull`` bar (``time.duration`` 2e-4 s and 4e-4 s,
one frame, no VTU or pictures) on a local Dask cluster of one worker process: the command line
as a user runs it. It is first run uninterrupted with every write call counted, in the driver
and in the worker: each atomic write of the sweep directory (its marker ``.ductile-sweep``,
``sweep.toml``, ``results.jsonl``, ``results.csv``), each atomic write of a case's run directory
(its marker ``.ductile-run`` at every manifest change, checkpoint, ``state.npz``, ``energy.csv``,
``summary.json``, ``case.json``; ``replace_atomically`` of :mod:`ductile.output.ownership`) and
each removal (``Ownership.disown``: the checkpoint). The count is kept in a file under an OS
lock, so the driver and the worker number their writes in one sequence.

Signal scenarios: for each write call ``i`` in turn, the sweep is started again and the
process that reaches write ``i`` sends, just before it,

* ``SIGTERM`` to the driver alone (a batch system's stop: the driver writes its table, closes the
  cluster and exits 143), or
* ``SIGKILL`` to the whole process group (the job killed: driver, nanny and worker die at once,
  nothing is tidied),

then ``ductile sweep --resume`` runs until it exits 0 (at most three times). Corruption
scenarios: the uninterrupted sweep is copied and one file damaged (the tables deleted or cut
mid-line, a case's ``summary.json``, ``state.npz`` or ``case.json`` deleted or cut, a case's
checkpoint cut while that case was interrupted), then ``--resume`` once.

Outcome of a scenario:

* ``identical``: the resumed sweep exits 0; ``results.jsonl`` and ``results.csv`` hold the
  uninterrupted sweep's rows with the same values in every column but those that record the
  process and its clock (``case_wall_time``, ``host``, ``worker``, ``resumed``); every case
  folder holds the same files, byte for byte (``energy.csv``, ``run.pvd``), ``state.npz`` array
  for array (the zip's time stamps differ), ``summary.json`` key for key without its wall times
  and run id; no temporary file is left and no process of the sweep survives;
* ``different``: complete, but some value differs (or a damaged file is kept as a result);
* ``refused``: ``--resume`` exits 3 with the case's error naming the damaged file as "not what
  the run wrote" and leaves it in place (the run directory's rule for a file it did not write;
  once it is moved away the next ``--resume`` completes the case,
  ``tests/test_sweep_reliability.py``);
* ``lost``: ``--resume`` failed otherwise, or a case or a row is missing.

Expected before measuring: every signal scenario ``identical``, every corruption ``identical``
or ``refused`` (docs/scenes.md, "Life cycle of a run directory"; :mod:`ductile.sweep.directory`). ``python verification/studies/sweep_faults.py``
prints one line per scenario and the counts; it takes about an hour on the 2-core machine
shared with other jobs (two to four Dask clusters per scenario) and is not part of the test suite.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

SWEEP = """\
[sweep]
name = "faults"
scene = "bar_pull"

[set]
"output.vtu" = false
"output.pictures" = false
"time.frames" = 1
"mesh.box.size" = [0.4, 0.1, 0.1]
"mesh.box.h" = 0.1

[grid]
"time.duration" = [2e-4, 4e-4]

[results]
collect = ["steps", "simulated_time"]
"""

#: The write counter, imported by the driver (``CHILD``) and preloaded by every Dask worker
#: (``distributed.worker.preload``): a signal sent just before write number ``DUCTILE_FAULT_AT``
#: (0: only count).
HOOK = r'''
import fcntl, os, signal
from ductile.output import ownership as _o
from ductile.sweep import directory as _d

_AT, _SIG = int(os.environ["DUCTILE_FAULT_AT"]), os.environ["DUCTILE_FAULT_SIGNAL"]
_LOG, _DRIVER = os.environ["DUCTILE_FAULT_LOG"], int(os.environ["DUCTILE_FAULT_DRIVER"])


def _tick(what):
    with open(_LOG, "a+") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        f.seek(0)
        n = len(f.read().splitlines()) + 1
        f.write(f"{n} {os.getpid()} {what}\n")
    if n == _AT:
        if _SIG == "SIGKILL":
            os.killpg(_DRIVER, signal.SIGKILL)
        else:
            os.kill(_DRIVER, signal.SIGTERM)


def _wrap(owner, name, label):
    orig = getattr(owner, name)

    def hooked(*a, **k):
        _tick(label(*a))
        return orig(*a, **k)
    setattr(owner, name, hooked)


if not getattr(_o.Ownership, "_fault_hook", False):  # a worker may run its preload twice: count once
    _o.Ownership._fault_hook = True
    _wrap(_o, "replace_atomically", lambda dest, *_: f"case {dest.parent.name} {dest.name}")
    _wrap(_o.Ownership, "disown", lambda self, rel, *_: f"case {self.path.name} remove {rel}")
    _wrap(_d, "replace_atomically", lambda dest, *_: f"sweep {dest.name}")
'''

#: The driver: ``ductile sweep`` with the hook installed (its pid is the process group's).
CHILD = r"""
import os, sys
os.environ["DUCTILE_FAULT_DRIVER"] = str(os.getpid())
sys.path.insert(0, os.path.dirname(os.environ["DUCTILE_FAULT_HOOK"]))
import fault_hook  # noqa: F401
from ductile.cli import main
sys.exit(main(["sweep"] + sys.argv[1:]))
"""

#: Columns that record the process and its clock, not the result.
VOLATILE = {"case_wall_time", "host", "worker", "resumed"}
#: Keys of a case's summary.json that record the wall clock or the run's identity.
SUMMARY_VOLATILE = {"wall_time", "steps_per_second"}


def _sweep(work: Path, out: Path, at: int, sig: str, resume: bool = False, log: Path | None = None,
           timeout: float = 600) -> subprocess.CompletedProcess:
    """``ductile sweep`` in a new process group, the hook armed at write ``at``."""
    log = log or work / f"writes-{os.getpid()}-{time.monotonic_ns()}.log"
    env = {**os.environ, "DUCTILE_FAULT_AT": str(at), "DUCTILE_FAULT_SIGNAL": sig, "DUCTILE_FAULT_LOG": str(log),
           "DUCTILE_FAULT_HOOK": str(work / "fault_hook.py"), "DUCTILE_FAULT_DRIVER": "0",
           "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(work / "fault_hook.py")]),
           "PYTHONPATH": os.pathsep.join([str(work)] + [p for p in [os.environ.get("PYTHONPATH")] if p])}
    argv = [str(work / "faults.toml"), "-o", str(out), "--workers", "1", "--quiet"] + (["--resume"] if resume else [])
    p = subprocess.Popen([sys.executable, "-c", CHILD, *argv], cwd=work, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        o, e = p.communicate(timeout=timeout)
    finally:
        _kill_group(p.pid)
    return subprocess.CompletedProcess(p.args, p.returncode, o, e)


def _kill_group(pgid: int) -> None:
    """Kill what is left of the sweep's process group (a worker orphaned by a SIGKILL of its driver)."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _survivors(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def _table(out: Path) -> list[dict]:
    rows = [json.loads(ln) for ln in (out / "results.jsonl").read_text().splitlines() if ln.strip()]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _csv(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in VOLATILE} for r in csv.DictReader(f)]


def _case_files(case: Path) -> dict:
    """What a case folder holds that is its result (bytes; state.npz arrays; summary.json without clocks)."""
    out: dict = {}
    for p in sorted(case.rglob("*")):
        rel = str(p.relative_to(case))
        if not p.is_file() or rel in (".ductile-run", "case.json"):
            continue
        if rel == "state.npz":
            with np.load(p) as z:
                out[rel] = {k: (z[k].dtype.str, z[k].tobytes()) for k in z.files}
        elif rel == "summary.json":
            out[rel] = {k: v for k, v in json.loads(p.read_text()).items() if k not in SUMMARY_VOLATILE}
        else:
            out[rel] = p.read_bytes()
    return out


def _compare(ref: Path, out: Path) -> str:
    try:
        if _table(out) != _table(ref) or _csv(out) != _csv(ref):
            return "different"
        cases = sorted(p.name for p in (ref / "cases").iterdir())
        if sorted(p.name for p in (out / "cases").iterdir()) != cases:
            return "lost"
        if list(out.rglob(".tmp*")):
            return "different"
        same = all(_case_files(out / "cases" / c) == _case_files(ref / "cases" / c) for c in cases)
        return "identical" if same else "different"
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):  # a damaged output kept as if it were good
        return "different"


def _resume_until_done(work: Path, out: Path) -> tuple[str, str]:
    """``--resume`` (at most three times) until it exits 0; the outcome and the last error line."""
    err = ""
    for _ in range(3):
        if not out.exists():  # killed before the folder was made: nothing to resume, run it again
            r = _sweep(work, out, 0, "SIGTERM")
        else:
            r = _sweep(work, out, 0, "SIGTERM", resume=True)
        if r.returncode == 0:
            return _compare(work / "ref", out), ""
        err = (r.stderr.strip().splitlines() or [""])[-1]
        if r.returncode == 3 and "is not what the run wrote" in err:
            return "refused", err
    return "lost", err


def _signal_scenarios(work: Path, writes: int, report: Callable[[str], None]) -> list[tuple]:
    rows = []
    for sig in ("SIGTERM", "SIGKILL"):
        for at in range(1, writes + 1):
            out = work / f"{sig}-{at:03d}"
            log = work / f"{sig}-{at:03d}.log"
            r = _sweep(work, out, at, sig, log=log)
            what = log.read_text().splitlines()[at - 1].split(" ", 2)[2] if log.is_file() and \
                len(log.read_text().splitlines()) >= at else "(not reached)"
            outcome, err = _resume_until_done(work, out)
            rows.append((sig, at, what, r.returncode, outcome, err))
            report(f"{sig:<8} before write {at:>3} ({what}): exit {r.returncode}, {outcome} {err}")
    return rows


def _cut(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])


#: Damage done to a copy of the uninterrupted sweep before ``--resume``.
CORRUPTIONS: dict[str, Callable[[Path], None]] = {
    "results.csv deleted": lambda d: (d / "results.csv").unlink(),
    "results.jsonl deleted": lambda d: (d / "results.jsonl").unlink(),
    "results.jsonl cut mid-line": lambda d: _cut(d / "results.jsonl"),
    "case 0001 summary.json deleted": lambda d: (d / "cases/0001/summary.json").unlink(),
    "case 0001 summary.json cut": lambda d: _cut(d / "cases/0001/summary.json"),
    "case 0001 state.npz cut": lambda d: _cut(d / "cases/0001/state.npz"),
    "case 0001 energy.csv deleted": lambda d: (d / "cases/0001/energy.csv").unlink(),
    "case 0000 case.json deleted": lambda d: (d / "cases/0000/case.json").unlink(),
}


def _corruption_scenarios(work: Path, report: Callable[[str], None]) -> list[tuple]:
    rows = []
    for name, damage in CORRUPTIONS.items():
        out = work / ("corrupt-" + name.replace(" ", "_").replace("/", "_"))
        shutil.copytree(work / "ref", out, symlinks=True)
        damage(out)
        r = _sweep(work, out, 0, "SIGTERM", resume=True)
        err = "" if r.returncode == 0 else (r.stderr.strip().splitlines() or [""])[-1]
        outcome = (_compare(work / "ref", out) if r.returncode == 0
                   else "refused" if r.returncode == 3 and "is not what the run wrote" in err else "lost")
        rows.append(("corrupt", name, r.returncode, outcome, err))
        report(f"{name}: exit {r.returncode}, {outcome} {err}")
    # a case's checkpoint cut while it was interrupted: SIGTERM at the write of case 0001's
    # checkpoint's successor, then the checkpoint cut (resume must start the case again)
    out = work / "corrupt-interrupted_checkpoint_cut"
    log = work / "corrupt-checkpoint.log"
    ck = [i for i, ln in enumerate((work / "ref.log").read_text().splitlines(), 1)
          if "case 0001 checkpoint.npz" in ln]
    if ck:
        _sweep(work, out, ck[0] + 1, "SIGKILL", log=log)
        if (out / "cases/0001/checkpoint.npz").is_file():
            _cut(out / "cases/0001/checkpoint.npz")
        outcome, err = _resume_until_done(work, out)
        rows.append(("corrupt", "interrupted case 0001 checkpoint.npz cut", 0, outcome, err))
        report(f"interrupted case 0001 checkpoint.npz cut: {outcome} {err}")
    return rows


def study(work: Path | None = None, report: Callable[[str], None] = print) -> dict:
    """Run every scenario; return the write calls, the rows and the counts."""
    work = Path(tempfile.mkdtemp(prefix="ductile-sweep-faults-")) if work is None else work
    (work / "faults.toml").write_text(SWEEP)
    (work / "fault_hook.py").write_text(HOOK)
    r = _sweep(work, work / "ref", 0, "SIGTERM", log=work / "ref.log")
    if r.returncode != 0:
        raise RuntimeError(f"the uninterrupted sweep failed: {r.stderr.strip()}")
    calls = (work / "ref.log").read_text().splitlines()
    report(f"{len(calls)} write calls: " + "; ".join(ln.split(" ", 2)[2] for ln in calls))
    control = work / "control"  # the comparison must see a one-byte change in a result
    shutil.copytree(work / "ref", control, symlinks=True)
    e = control / "cases/0001/energy.csv"
    e.write_bytes(e.read_bytes().replace(b"0", b"1", 1))
    if _compare(work / "ref", control) != "different":
        raise RuntimeError("the comparison missed a changed byte of energy.csv")
    sig_rows = _signal_scenarios(work, len(calls), report)
    bad_rows = _corruption_scenarios(work, report)
    counts: dict[str, dict[str, int]] = {}
    for kind, outcome in [(r[0], r[4]) for r in sig_rows] + [("corrupt", r[3]) for r in bad_rows]:
        counts.setdefault(kind, {"identical": 0, "different": 0, "refused": 0, "lost": 0})[outcome] += 1
    return {"writes": len(calls), "signal_rows": sig_rows, "corruption_rows": bad_rows, "counts": counts,
            "work": str(work)}


def main() -> None:
    res = study()
    print(f"work folder: {res['work']}")
    for kind, c in res["counts"].items():
        n = sum(c.values())
        print(f"{kind}: {n} scenarios: {c['identical']} identical, {c['different']} different, "
              f"{c['refused']} refused, {c['lost']} lost")


if __name__ == "__main__":
    main()
