"""A sweep never writes into a folder it did not create, never deletes what it did not write,
never runs a case ``ductile run`` would refuse, and stops, resumes and reports cleanly.

Each test is a scenario of a red team's report: the sweep directory's marker (a user's folder,
``.``, a user's ``cases/``), path names, the plan of every case before any runs (a step of
1e-30 s, toughness 0, --max-steps), a real Ctrl-C (SIGINT to the process
group, as a terminal sends it) and ``--resume`` from the case's checkpoint, results collected
again on resume, atomic tables, and ``sweep plot`` on log axes, damaged tables and folders.

The scenes are the tiny bar of ``bar_pull`` (83 elements at h = 0.1), so a case takes a
fraction of a second unless a test makes it long on purpose.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from ductile.cli import main  # noqa: E402
from ductile.errors import CommandError, SweepError  # noqa: E402
from ductile.output.ownership import MARKER  # noqa: E402
from ductile.sweep import load_sweep, parse_sweep  # noqa: E402
from ductile.sweep.directory import SWEEP_MARKER, SweepDirectory  # noqa: E402
from ductile.sweep.driver import run_serial  # noqa: E402
from ductile.sweep.plot import column_unit, plot_table  # noqa: E402
from ductile.sweep.table import read_table, write_table  # noqa: E402
from helpers import TINY_SWEEP_HEAD  # noqa: E402

TINY = TINY_SWEEP_HEAD + """\
"mesh.box.h" = 0.1

[grid]
"time.duration" = [2e-4, 4e-4]

[results]
collect = ["steps", "simulated_time"]
"""


def _write(d: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    p = d / name
    p.write_text(text)
    return p


def _cli(*argv: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """``ductile ...`` in a fresh process (a regression that hangs fails on the timeout, never blocks)."""
    return subprocess.run([sys.executable, "-m", "ductile", *argv], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def _one_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    return lines[-1]


# ---- D2, D3, D4: the sweep directory is the sweep's own ------------------------------------------
def test_refuses_a_folder_it_did_not_create(tmp_path, capsys):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "results.csv").write_text("my,own\n1,2\n")
    (user / "sweep.toml").write_text("# my notes\n")
    spec = load_sweep(_write(tmp_path))
    before = {p.name: p.read_bytes() for p in user.iterdir()}
    with pytest.raises(CommandError, match=rf"{SWEEP_MARKER}.*refusing"):
        run_serial(spec, user)
    assert main(["sweep", str(_write(tmp_path)), "-o", str(user), "--quiet"]) == 2
    assert {p.name: p.read_bytes() for p in user.iterdir()} == before  # nothing replaced, nothing added
    assert "was not created by `ductile sweep`" in capsys.readouterr().err


def test_refuses_the_current_and_home_folder(tmp_path, monkeypatch):
    spec = load_sweep(_write(tmp_path))
    monkeypatch.chdir(tmp_path)
    for target in (".", str(tmp_path), str(Path.home())):
        with pytest.raises(CommandError, match="refusing to write a sweep"):
            run_serial(spec, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_resume_refuses_a_users_cases_folder(tmp_path):
    user = tmp_path / "mine"
    (user / "cases" / "0000").mkdir(parents=True)
    (user / "cases" / "0000" / "data.txt").write_text("precious\n")
    spec = load_sweep(_write(tmp_path))
    with pytest.raises(CommandError, match="not a sweep directory"):
        run_serial(spec, user, resume=True)
    assert (user / "cases" / "0000" / "data.txt").read_text() == "precious\n"
    # a sweep directory whose cases/ gained a folder the sweep never wrote: refused too
    ours = tmp_path / "ours"
    run_serial(spec, ours)
    (ours / "cases" / "0007").mkdir()
    (ours / "cases" / "0007" / "x.npz").write_bytes(b"keep")
    with pytest.raises(CommandError, match="holds 0007/, which this sweep did not write"):
        run_serial(spec, ours, resume=True)
    assert (ours / "cases" / "0007" / "x.npz").read_bytes() == b"keep"


def test_resume_never_deletes_a_file_in_a_case_folder_it_did_not_write(tmp_path):
    spec = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    run_serial(spec, out)
    case = out / "cases" / "0001"
    (case / "summary.json").unlink()  # the case must run again
    (case / "notes.txt").write_text("mine\n")
    res = run_serial(spec, out, resume=True)
    assert (res.ran, res.resumed) == (1, 1)
    row = res.rows[1]
    assert row["status"] == "error" and "notes.txt, which no run wrote" in row["error"]
    assert (case / "notes.txt").read_text() == "mine\n"


def test_resume_after_a_kill_before_the_case_marker(tmp_path):
    """SIGKILL between a case's folder and its run's marker (the fault-injection study found it):
    the folder holds only the run's temporary marker; --resume runs the case instead of refusing it."""
    spec = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    run_serial(spec, out)
    case = out / "cases" / "0001"
    for f in case.iterdir():
        f.unlink()
    (case / f".tmp1234abcd-999-{MARKER}").write_text('{"format": 1')
    res = run_serial(spec, out, resume=True)
    assert (res.ran, res.resumed, res.failed) == (1, 1, 0)
    assert [p.name for p in case.iterdir() if p.name.startswith(".tmp")] == []


@pytest.mark.parametrize("name, damage", [("state.npz", "cut"), ("state.npz", "changed"), ("summary.json", "cut")])
def test_resume_does_not_keep_a_case_whose_output_was_damaged(tmp_path, name, damage):
    """A finished case whose state.npz was cut or changed since its run wrote it (the sweep
    fault-injection study found it kept as complete, its damaged file listed as a result), or
    whose summary.json was cut (the case's error said only JSONDecodeError).
    --resume no longer keeps it: the case is an error naming the file, which is left as it is
    (a file that is not what the run wrote may be the user's: the run directory's rule); once it
    is moved away the next --resume runs the case, and the state is the first sweep's, array for
    array (same code, same inputs)."""
    spec = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    run_serial(spec, out)
    state, hit = out / "cases" / "0001" / "state.npz", out / "cases" / "0001" / name
    with np.load(state) as z:
        before = {k: z[k].copy() for k in z.files}
    data = hit.read_bytes()
    damaged = data[: len(data) // 2] if damage == "cut" else data[:-1] + bytes([data[-1] ^ 1])
    hit.write_bytes(damaged)
    res = run_serial(spec, out, resume=True)
    assert (res.ran, res.resumed, res.failed) == (1, 1, 1), res.rows
    assert f"{name} (its size or hash is not what the run wrote)" in res.rows[1]["error"], res.rows[1]
    assert hit.read_bytes() == damaged
    hit.unlink()
    res = run_serial(spec, out, resume=True)
    assert (res.ran, res.resumed, res.failed) == (1, 1, 0), res.rows
    with np.load(state) as z:
        assert sorted(z.files) == sorted(before) and all(np.array_equal(z[k], before[k]) for k in z.files)


@pytest.mark.parametrize("name", ["../../x", "/tmp/abs", "..", "a\\b"])
def test_sweep_name_is_not_a_path(tmp_path, name):
    p = _write(tmp_path, TINY.replace('name = "tiny"', f"name = {json.dumps(name)}"))
    with pytest.raises(SweepError) as e:
        load_sweep(p)
    # the scene-name rule, at the line of the key
    assert "tiny.toml:2: 'sweep.name': must be a plain file name" in str(e.value)
    assert "sweeps/<name>" in str(e.value)


# ---- H1: every case planned and refused like `ductile run`, before any runs -------------------
def test_sweep_refuses_cases_run_would_refuse_before_any_runs(tmp_path):
    """A step of 1e-30 s and a toughness of 1e-9 N each run forever; the sweep refuses them first (on Dask).

    (A toughness of 0 is refused earlier still, where the sweep file is read: see the next test.)
    """
    text = TINY.replace('[grid]\n"time.duration" = [2e-4, 4e-4]', '''[zip]
"time.dt" = ["auto", 1e-30, "auto"]
"material.toughness" = [50.0, 50.0, 1e-9]
"fracture.enabled" = [false, false, true]''')
    p = _write(tmp_path, text)
    r = _cli("sweep", str(p), "-o", str(tmp_path / "out"), "--workers", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert "case 0001 (time.dt = 1e-30, material.toughness = 50.0, fracture.enabled = False)" in line
    assert "over --max-steps 2000000: the step is set by the given time step 1e-30 s" in line
    assert "1 more cases refused (0002)" in line and line.endswith("no case ran")
    assert not (tmp_path / "out").exists()  # nothing was created: the retry is not blocked


def test_sweep_refuses_a_zero_toughness_where_the_file_is_read(tmp_path):
    text = TINY.replace('[grid]\n"time.duration" = [2e-4, 4e-4]', '''[zip]
"material.toughness" = [50.0, 0.0]
"fracture.enabled" = [true, true]''')
    r = _cli("sweep", str(_write(tmp_path, text)), "-o", str(tmp_path / "out"), "--quiet", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert "tiny.toml:" in line and "toughness 0" in line and "give a positive toughness" in line
    assert not (tmp_path / "out").exists()


def test_sweep_max_steps_is_run_max_steps(tmp_path):
    """The same --max-steps as `ductile run`: 2e-4 and 4e-4 s at the stable step (~1.06e-4 s) are 2 and 4 steps.

    In this process (the serial driver plans with the same code as the Dask one); the
    independent expectation is the step count the runs then take.
    """
    spec = load_sweep(_write(tmp_path))
    with pytest.raises(CommandError, match=r"case 0001 \(time.duration = 0.0004\): the run needs 4 steps .* over "
                                           r"--max-steps 3: the step is set by the elastic \(CFL\) bound"):
        run_serial(spec, tmp_path / "out", max_steps=3)
    assert not (tmp_path / "out").exists()
    said: list[str] = []
    res = run_serial(spec, tmp_path / "out", max_steps=4, log=said.append)
    assert "planned 6 steps in 2 cases (largest: case 0001, 4 steps" in said[0]
    assert [row["steps"] for row in res.rows] == [2, 4]  # the plan was the run


def test_failed_start_does_not_block_the_retry(tmp_path):
    """A sweep directory whose marker lists no case yet (a sweep that stopped before its first) is reused."""
    spec = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    sd = SweepDirectory.prepare(out, spec.name)
    sd.put("sweep.toml", lambda p: p.write_text(spec.text))
    sd.release()  # the process that stopped is gone (the kernel would free its lock)
    res = run_serial(spec, out)
    assert res.ran == 2 and res.failed == 0
    # and once it holds cases, a new sweep without --resume is refused, the folder unchanged
    with pytest.raises(FileExistsError, match="--resume"):
        run_serial(spec, out)


def test_a_sweep_killed_before_its_marker_does_not_block(tmp_path):
    """Killed between creating its folder and renaming its marker into place: a lock file and a
    temporary marker are all it left. Both a new sweep and --resume start it; a user's file
    beside them still makes the folder foreign."""
    spec = load_sweep(_write(tmp_path))
    for resume in (False, True):
        out = tmp_path / f"out{resume}"
        out.mkdir()
        (out / ".ductile-lock").write_text("4242\n")  # the dead holder's (no process holds its flock)
        (out / ".tmpsweep0123abcd-4242-.ductile-sweep").write_text("{")
        res = run_serial(spec, out, resume=resume)
        assert res.ran == 2 and res.failed == 0
        assert not [p.name for p in out.iterdir() if p.name.startswith(".tmp")]
    user = tmp_path / "user"
    user.mkdir()
    (user / ".ductile-lock").write_text("1\n")
    (user / "data.csv").write_text("1\n")
    with pytest.raises(CommandError, match="was not created by `ductile sweep`"):
        run_serial(spec, user)


# ---- H5: a huge grid is counted, bounded and validated with progress -----------------------------
def _grid(n: int) -> str:
    return TINY.replace('"time.duration" = [2e-4, 4e-4]',
                        f'"time.duration" = {[1e-4 * (i + 1) for i in range(n)]}\n'
                        f'"material.toughness" = {[float(i + 1) for i in range(n)]}')


def test_huge_grid_is_counted_first_and_refused(tmp_path):
    big = _grid(1000)
    seen: list[str] = []
    t0 = time.perf_counter()
    with pytest.raises(SweepError, match=r"1,000,000 cases \(1000 x 1000\), over --max-cases 100,000"):
        parse_sweep(big, "big.toml", log=seen.append)
    assert time.perf_counter() - t0 < 2.0  # refused before a single case is expanded (that takes minutes)
    assert seen == ["sweep tiny: 1000000 cases (1000 x 1000)"]
    r = _cli("sweep", str(_write(tmp_path, big)), "--max-cases", "10", "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("sweep tiny: 1000000 cases")
    assert "over --max-cases 10: split it, or pass --max-cases 0" in _one_line(r.stderr)
    # below the bound every case is validated, one at a time, in the order of the product
    with pytest.raises(SweepError, match="case 0 = -1.0"):
        parse_sweep(_grid(3).replace('"time.duration" = [0.0001', '"time.duration" = [-1.0'), "g.toml")
    spec = parse_sweep(_grid(3), max_cases=9)
    first = spec.cases[:4]
    assert [(c.overrides["time.duration"], c.overrides["material.toughness"]) for c in first] == \
        [(1e-4, 1.0), (1e-4, 2.0), (1e-4, 3.0), (2e-4, 1.0)]
    assert len(spec.cases) == 9 and spec.cases[4].scene().data["time"]["duration"] == 2e-4


# ---- W6: --resume collects every column again ----------------------------------------------------
def test_resume_fills_a_collect_key_added_later(tmp_path):
    out = tmp_path / "out"
    run_serial(load_sweep(_write(tmp_path)), out)
    more = load_sweep(_write(tmp_path, TINY.replace('collect = ["steps", "simulated_time"]',
                                                    'collect = ["steps", "simulated_time", "dt", '
                                                    '"energies.final.kinetic"]')))
    res = run_serial(more, out, resume=True)
    assert (res.ran, res.resumed) == (0, 2)
    for row in read_table(out):
        s = json.loads((out / row["run_dir"] / "summary.json").read_text())
        assert row["dt"] == s["dt"] and row["energies.final.kinetic"] == s["energies"]["final"]["kinetic"]
        assert row["resumed"] is True


# ---- Ctrl-C, and --resume from the interrupted case's checkpoint ----------------------------------
LONG = TINY.replace('"time.frames" = 1', '"time.frames" = 20').replace(
    '"time.duration" = [2e-4, 4e-4]', '"time.duration" = [0.05, 2e-4]')


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory) -> tuple[Path, list[dict]]:
    """The LONG sweep run once, never interrupted, one case after another in this process."""
    d = tmp_path_factory.mktemp("long")
    res = run_serial(load_sweep(_write(d, LONG)), d / "ref")
    assert res.failed == 0
    return d / "ref", res.rows


def _same_run(case: Path, ref_case: Path) -> None:
    """Same final state (positions, velocities) as the uninterrupted run, to 1e-12 relative.

    Not bitwise: Dask's workers run numpy with one BLAS thread, this process with the default,
    and a threaded reduction may sum in another order (a few ulps, ~1e-15 relative).
    """
    a, b = np.load(case / "state.npz"), np.load(ref_case / "state.npz")
    for k in ("x", "v"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12 * float(np.abs(b[k]).max()))
    assert int(a["step"]) == int(b["step"])


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 60) -> None:
    t0 = time.monotonic()
    while not path.is_file() and proc.poll() is None and time.monotonic() - t0 < timeout:
        time.sleep(0.05)
    assert path.is_file(), proc.communicate(timeout=30)


def test_ctrl_c_stops_cleanly_and_resume_continues_from_the_checkpoint(tmp_path, long_reference):
    """SIGINT to the whole process group (what a terminal's Ctrl-C sends) during the long case 0.

    Then: exit 130 with one line naming --resume, no traceback and no worker warnings; the table
    holds only finished cases. --resume continues case 0 from its checkpoint: the run
    directory's run id, given by the first run, is kept (a fresh run would have a new one), and
    the result is the uninterrupted run's.
    """
    p = _write(tmp_path, LONG)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ductile", "sweep", str(p), "-o", str(out), "--workers", "1",
                             "--quiet"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    _wait_for(out / "cases" / "0000" / "checkpoint.npz", proc)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "WARNING" not in err, err
    assert f"`ductile sweep {p} -o {out} --resume` continues" in err
    rows = read_table(out) if (out / "results.jsonl").exists() else []
    assert all(r["status"] == "ok" for r in rows) and 0 not in [r["case"] for r in rows]
    run_id = json.loads((out / "cases" / "0000" / MARKER).read_text())["run_id"]

    res = run_serial(load_sweep(p), out, resume=True)  # the same run_case as on Dask, without a second cluster
    assert res.failed == 0 and res.ran + res.resumed == 2
    case = out / "cases" / "0000"
    assert json.loads((case / MARKER).read_text())["run_id"] == run_id  # continued, not started again
    ref, ref_rows = long_reference
    assert [r["steps"] for r in read_table(out)] == [r["steps"] for r in ref_rows]
    _same_run(case, ref / "cases" / "0000")


def test_sigterm_stops_the_driver_and_its_workers(tmp_path):
    """SIGTERM to the driver alone (a batch system's stop): the same clean stop as Ctrl-C, exit 143
    with the --resume line, and no worker process is left running the case on its own (it would
    race a --resume)."""
    import psutil

    p = _write(tmp_path, LONG)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ductile", "sweep", str(p), "-o", str(out), "--workers", "1",
                             "--quiet"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(out / "cases" / "0000" / "checkpoint.npz", proc)
    children = psutil.Process(proc.pid).children(recursive=True)
    assert children
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and f"-o {out} --resume` continues" in err
    gone, alive = psutil.wait_procs(children, timeout=20)
    assert not alive, alive


def test_second_writer_is_refused_and_a_killed_sweep_resumes(tmp_path, long_reference, capsys):
    """Two processes: a serial sweep, killed with SIGKILL while its case 0 runs, and a second sweep.

    While the first lives the second is refused at once, naming the first's pid, and changes
    nothing; once it is dead (the kernel frees the lock) --resume continues case 0 from its
    checkpoint to the uninterrupted run's result.
    """
    p = _write(tmp_path, LONG)
    out = tmp_path / "out"
    code = (f"from ductile.sweep import load_sweep; from ductile.sweep.driver import run_serial; "
            f"run_serial(load_sweep({str(p)!r}), {str(out)!r})")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(out / "cases" / "0000" / "checkpoint.npz", proc)
        before = json.loads((out / ".ductile-sweep").read_text())
        assert main(["sweep", str(p), "-o", str(out), "--resume", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"is being written by another ductile sweep (pid {proc.pid}" in err
        assert json.loads((out / ".ductile-sweep").read_text()) == before
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    run_id = json.loads((out / "cases" / "0000" / MARKER).read_text())["run_id"]
    res = run_serial(load_sweep(p), out, resume=True)
    assert (res.ran, res.resumed, res.failed) == (2, 0, 0)
    assert json.loads((out / "cases" / "0000" / MARKER).read_text())["run_id"] == run_id
    ref, ref_rows = long_reference
    assert [r["steps"] for r in res.rows] == [r["steps"] for r in ref_rows]
    _same_run(out / "cases" / "0000", ref / "cases" / "0000")
    assert not (out / ".ductile-lock").exists()  # released at the end


# ---- tables -------------------------------------------------------------------------------------
def test_tables_are_written_atomically_under_unique_names(tmp_path, monkeypatch):
    rows = [{"case": 0, "a": 1.0}, {"case": 1, "a": 2.0}]
    write_table(tmp_path, rows)
    before = {n: (tmp_path / n).read_bytes() for n in ("results.jsonl", "results.csv")}

    class Unprintable(float):
        def __str__(self) -> str:
            raise RuntimeError("disk full")  # stands for any failure while the CSV is produced

    with pytest.raises(RuntimeError):
        write_table(tmp_path, [{"case": 0, "a": Unprintable(3.0)}])
    assert {n: (tmp_path / n).read_bytes() for n in before} == before  # neither file half-written
    renamed: list[tuple[str, str]] = []
    real = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (renamed.append((Path(a).name, Path(b).name)), real(a, b))[1])
    write_table(tmp_path, rows)
    assert sorted(b for _, b in renamed) == ["results.csv", "results.jsonl"]
    assert all(str(os.getpid()) in a for a, _ in renamed)  # two sweeps never share a temporary name


# ---- sweep plot --------------------------------------------------------------------------------
def _table(d: Path, pts: list[tuple[float, float]]) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    write_table(d, [{"case": i, "mesh.box.h": x, "crack_area": y, "status": "ok"} for i, (x, y) in enumerate(pts)])
    return d


def test_log_plot_says_what_it_left_out(tmp_path, capsys):
    # y = 3 x^2 on four points and one zero: the slope of the four is 2 (to rounding, 1e-12)
    d = _table(tmp_path / "t", [(0.1, 0.03), (0.2, 0.12), (0.4, 0.48), (0.8, 1.92), (1.6, 0.0)])
    notes: list[str] = []
    _, slopes = plot_table(d, "mesh.box.h", "crack_area", logx=True, logy=True, report=notes.append)
    assert slopes["all cases"] == pytest.approx(2.0, rel=1e-12)
    assert notes == ["all cases: left out 1 of 5 points with mesh.box.h <= 0 or crack_area <= 0 (a log axis "
                     "cannot show them); the fitted slope uses the other 4"]
    assert main(["sweep", "plot", str(d), "--x", "mesh.box.h", "--y", "crack_area", "--logx", "--logy"]) == 0
    assert "left out 1 of 5 points" in capsys.readouterr().out
    only_zero = _table(tmp_path / "z", [(0.1, 0.0), (0.2, -1.0)])
    assert main(["sweep", "plot", str(only_zero), "--x", "mesh.box.h", "--y", "crack_area", "--logy"]) == 2
    assert "2 points are zero or negative" in capsys.readouterr().err


def test_axis_units():
    assert (column_unit("mesh.box.h"), column_unit("time.duration"), column_unit("crack_area")) == ("m", "s", "m^2")
    assert (column_unit("energies.final.kinetic"), column_unit("case_wall_time"),
            column_unit("material.toughness")) == ("J", "s", "N")
    assert column_unit("fracture.snap") == "-" and column_unit("steps") == "-"


def test_plot_output_folder_and_name(tmp_path, capsys):
    d = _table(tmp_path / "t", [(0.1, 1.0), (0.2, 2.0)])
    dest = tmp_path / "figs"
    dest.mkdir()
    assert main(["sweep", "plot", str(d), "--x", "mesh.box.h", "--y", "crack_area", "-o", str(dest)]) == 0
    want = dest / "plot_crack_area_vs_mesh.box.h.png"
    assert want.is_file() and f"wrote {want}" in capsys.readouterr().out
    assert main(["sweep", "plot", str(d), "--x", "mesh.box.h", "--y", "crack_area", "-o",
                 str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig.png").is_file() and f"wrote {tmp_path / 'fig.png'}" in capsys.readouterr().out


@pytest.mark.parametrize("line", ["[1, 2]", "3", '"text"', '{"no_case": 1}', "{not json"])
def test_plot_on_a_damaged_table_is_one_line(tmp_path, capsys, line):
    d = _table(tmp_path / "t", [(0.1, 1.0), (0.2, 2.0)])
    with open(d / "results.jsonl", "a") as fh:
        fh.write(line + "\n")
    assert main(["sweep", "plot", str(d), "--x", "mesh.box.h", "--y", "crack_area"]) == 2
    err = capsys.readouterr().err
    assert "results.jsonl:3: " in err and "--resume" in err and len(err.strip().splitlines()) == 1
