"""``ductile sweep``: the Dask driver against running the cases one by one, an external
scheduler, --resume, a failing case, validation and the plot's fitted slope.

The scenes are tiny (the 0.4 x 0.1 x 0.1 m bar of ``bar_pull`` at h = 0.1 / 0.07, a few
steps, no VTU or pictures) so each sweep takes seconds; the cost is Dask's start-up.
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from ductile.cli import main  # noqa: E402
from ductile.errors import SimulationError, StepTooLargeWarning  # noqa: E402
from ductile.output.rundir import run_scene  # noqa: E402
from ductile.sweep import SweepError, load_sweep, parse_sweep  # noqa: E402
from ductile.sweep.driver import run_serial, run_sweep  # noqa: E402
from ductile.sweep.plot import plot_table  # noqa: E402
from ductile.sweep.table import read_table  # noqa: E402
from helpers import TINY_SWEEP_HEAD  # noqa: E402

SWEEP = TINY_SWEEP_HEAD + """\

[grid]
"mesh.box.h" = [0.1, 0.07]
"time.integrator" = ["euler", "verlet"]

[zip]
"time.duration" = [2e-4, 4e-4]
"bc[1].value" = [[0.25, 0.0, 0.0], [0.5, 0.0, 0.0]]

[results]
collect = ["steps", "simulated_time", "energies.final.kinetic", "energies.final.elastic"]
derived = ["energy_balance", "fragments", "wall_time"]
"""
N_CASES = 8  # 2 h x 2 integrators x 2 zipped rows

# Columns that differ between two runs of the same case by nature (timings, where it ran).
VOLATILE = {"wall_time", "case_wall_time", "host", "worker", "resumed"}


def _write(tmp_path: Path, text: str = SWEEP, name: str = "tiny.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _same_table(a: list[dict], b: list[dict]) -> None:
    """Equal tables up to the volatile columns; floats to 1e-12 relative.

    Not bitwise: Dask's worker processes run numpy with one BLAS thread
    (distributed sets OMP_NUM_THREADS=1), the test process with the default,
    and a threaded reduction may sum in another order (a few ulps, ~1e-15
    relative); 1e-12 is far below any change a different case would make
    (the cases differ by 2x in duration or in element size).
    """
    assert [r["case"] for r in a] == [r["case"] for r in b]
    for ra, rb in zip(a, b):
        keys = (set(ra) | set(rb)) - VOLATILE
        for k in sorted(keys):
            va, vb = ra.get(k), rb.get(k)
            if isinstance(va, float) and isinstance(vb, float):
                assert va == pytest.approx(vb, rel=1e-12, abs=1e-300), (ra["case"], k)
            else:
                assert va == vb, (ra["case"], k, va, vb)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, list[dict]]:
    """The sweep run one case after another in this process."""
    d = tmp_path_factory.mktemp("serial")
    res = run_serial(load_sweep(_write(d)), d / "out")
    assert res.ran == N_CASES and res.failed == 0
    return d / "out", res.rows


def test_local_cluster_equals_serial(tmp_path, reference):
    spec = load_sweep(_write(tmp_path))
    res = run_sweep(spec, tmp_path / "out", workers=2, progress=False, log=lambda m: None)
    assert res.workers == 2 and res.ran == N_CASES and res.failed == 0
    rows = read_table(tmp_path / "out")
    _same_table(rows, reference[1])
    assert all(r["worker"].startswith("tcp://") for r in rows)  # ran on the cluster's workers
    # every case wrote its own run directory with the summary its row came from
    for r in rows:
        s = json.loads((tmp_path / "out" / r["run_dir"] / "summary.json").read_text())
        assert s["steps"] == r["steps"] and s["sweep"]["scene_hash"] == r["scene_hash"]
    # the zipped durations are exact frame times: simulated_time = time.duration
    assert all(r["simulated_time"] == pytest.approx(r["time.duration"], rel=1e-12) for r in rows)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, procs: list, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for p in procs:
            if p.poll() is not None:
                raise RuntimeError(f"{p.args} exited with {p.returncode}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return
        except OSError:
            time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout} s")


def test_external_scheduler(tmp_path, reference, capsys):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                                       "--port", str(port), "--no-dashboard"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        _wait_port(port, procs)
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", addr, "--host", "127.0.0.1",
                                       "--nworkers", "2", "--nthreads", "1", "--no-dashboard"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        code = main(["sweep", str(_write(tmp_path)), "-o", str(tmp_path / "out"), "--scheduler", addr, "--quiet"])
        assert code == 0
        out = capsys.readouterr().out
        assert f"{N_CASES} cases ({N_CASES} run, 0 resumed, 0 failed)" in out
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    rows = read_table(tmp_path / "out")
    _same_table(rows, reference[1])
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)


def test_resume_runs_only_missing_cases(tmp_path, reference):
    spec = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    run_serial(spec, out)
    cases = out / "cases"
    # a sweep stopped part-way: three cases never finished (their run directories hold no
    # summary.json), and one finished under another scene (its recorded hash differs)
    for c in ("0001", "0004", "0006"):
        (cases / c / "summary.json").unlink()
    s = json.loads((cases / "0002" / "summary.json").read_text())
    s["sweep"]["scene_hash"] = "0" * 64
    # written as the case's run writes its files (a summary of another scene): a file edited by hand
    # is not the run's any more, and the run directory's rules keep it from being cleared
    from ductile.output.ownership import Ownership

    Ownership.open(cases / "0002").put("summary.json", lambda p: p.write_text(json.dumps(s)))
    (out / "results.jsonl").unlink()
    before = {c.name: (c / "summary.json").stat().st_mtime_ns for c in cases.iterdir() if (c / "summary.json").exists()}
    time.sleep(0.01)
    with pytest.raises(FileExistsError, match="--resume"):
        run_sweep(spec, out, workers=2, progress=False, log=lambda m: None)
    res = run_sweep(spec, out, workers=2, progress=False, resume=True, log=lambda m: None)
    assert (res.ran, res.resumed) == (4, N_CASES - 4)
    rewritten = sorted(c.name for c in cases.iterdir()
                       if (c / "summary.json").stat().st_mtime_ns != before.get(c.name))
    assert rewritten == ["0001", "0002", "0004", "0006"]
    rows = read_table(out)
    _same_table(rows, reference[1])
    assert [r["case"] for r in rows if not r["resumed"]] == [1, 2, 4, 6]
    # a second --resume finds every case complete and runs none
    again = run_sweep(spec, out, workers=2, progress=False, resume=True, log=lambda m: None)
    assert (again.ran, again.resumed) == (0, N_CASES)


FAILING = SWEEP.replace('''[zip]
"time.duration" = [2e-4, 4e-4]
"bc[1].value" = [[0.25, 0.0, 0.0], [0.5, 0.0, 0.0]]''', '''[zip]
# the last row: a step 300x the stable bound (~1.6e-4 s) makes the bar explode
"time.duration" = [2e-4, 4e-4, 0.2]
"time.dt" = ["auto", "auto", 0.05]''')


def test_failing_case_is_recorded_and_others_finish(tmp_path, capsys):
    p = _write(tmp_path, FAILING)
    code = main(["sweep", str(p), "-o", str(tmp_path / "out"), "--workers", "2", "--quiet"])
    assert code == 3
    assert "failed" in capsys.readouterr().err
    rows = read_table(tmp_path / "out")
    assert len(rows) == 12
    bad = [r for r in rows if r["status"] != "ok"]
    assert [r["time.dt"] for r in bad] == [0.05] * 4
    for r in bad:
        assert r["status"] == "failed" and r["exit_status"] == 3
        assert "step" in r["error"] and r["steps"] is None
    assert all(r["steps"] >= 2 and r["error"] is None for r in rows if r["status"] == "ok")
    # the same scene run on its own fails the same way (ductile run would exit 3)
    spec = load_sweep(p)
    with pytest.raises(SimulationError), pytest.warns(StepTooLargeWarning):
        run_scene(spec.cases[bad[0]["case"]].scene(), tmp_path / "alone", force=True)


@pytest.mark.parametrize("edit, where", [
    (('"mesh.box.h" = [0.1, 0.07]', '"mesh.box.h" = [0.1, -1.0]'), 'tiny.toml:12: \'grid."mesh.box.h"\': case 4'),
    (('"time.frames" = 1', '"time.framez" = 1'), "tiny.toml:8: 'set.\"time.framez\"'"),
    (('derived = [', 'derived = ["bogus", '), "tiny.toml:21: 'results.derived': unknown derived quantity"),
    (("[zip]", "[zipp]"), "tiny.toml:15: 'zipp': unknown table"),
    (('"bc[1].value"', '"bc[5].value"'), "tiny.toml:17: 'zip.\"bc[5].value\"'"),
    (('"bc[1].value" = [[0.25, 0.0, 0.0], [0.5, 0.0, 0.0]]', '"bc[1].value" = [[0.25, 0.0, 0.0]]'),
     "tiny.toml:17: 'zip.\"bc[1].value\"': lists in [zip] must have one length, got [1, 2]"),
    (('collect = ["steps", ', 'collect = ["time.integrator", "steps", '), "appears twice in the table"),
])
def test_validation_names_file_line_key(tmp_path, edit, where):
    p = _write(tmp_path, SWEEP.replace(*edit))
    with pytest.raises(SweepError) as e:
        load_sweep(p)
    assert where in str(e.value)
    assert main(["sweep", str(p), "-o", str(tmp_path / "out")]) == 2


def test_unknown_summary_key_is_a_case_error(tmp_path):
    p = _write(tmp_path, SWEEP.replace('collect = ["steps", ', 'collect = ["energies.final.kinetc", "steps", '))
    res = run_serial(load_sweep(p), tmp_path / "out")
    assert res.failed == N_CASES
    assert "no key 'kinetc' under energies.final" in res.rows[0]["error"]


def test_expansion_grid_times_zip():
    spec = parse_sweep(SWEEP)
    cases = spec.cases
    got = [(c.overrides["mesh.box.h"], c.overrides["time.integrator"], c.overrides["time.duration"])
           for c in cases]
    want = [(h, i, d) for h in (0.1, 0.07) for i in ("euler", "verlet") for d in (2e-4, 4e-4)]
    assert got == want
    # the override reaches the resolved scene, and the hash tells the cases apart
    assert spec.cases[5].scene().data["mesh"]["box"]["h"] == 0.07
    assert spec.cases[5].scene().data["bc"][1]["value"] == [0.5, 0.0, 0.0]
    assert len({c.scene_hash for c in cases}) == N_CASES
    assert parse_sweep(SWEEP).cases[3].scene_hash == spec.cases[3].scene_hash
    # and in another process (--resume compares hashes across runs: nothing address-like may enter)
    code = "import sys; from ductile.sweep import parse_sweep; print(parse_sweep(sys.stdin.read()).cases[3].scene_hash)"
    r = subprocess.run([sys.executable, "-c", code], input=SWEEP, capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == spec.cases[3].scene_hash, r.stderr


def test_plot_fitted_slope(reference, tmp_path, capsys):
    d, _ = reference
    # simulated_time equals time.duration, so the log-log slope is 1; 1e-9 allows the
    # 1e-12 rounding of the frame times through the least-squares fit
    path, slopes = plot_table(d, "time.duration", "simulated_time", hue="time.integrator", logx=True, logy=True,
                              output=tmp_path / "p.png")
    assert path.is_file() and set(slopes) == {"time.integrator = euler", "time.integrator = verlet"}
    assert all(abs(k - 1.0) < 1e-9 for k in slopes.values())
    assert main(["sweep", "plot", str(d), "--x", "time.duration", "--y", "simulated_time", "--logx", "--logy",
                 "-o", str(tmp_path / "q.png")]) == 0
    assert "fitted slope" in capsys.readouterr().out
    assert main(["sweep", "plot", str(d), "--x", "nope", "--y", "steps"]) == 2


def test_committed_sweep_files_validate():
    root = Path(__file__).resolve().parent.parent / "verification" / "sweeps"
    mc = load_sweep(root / "mesh_convergence.toml")
    pe = load_sweep(root / "pareto_elastic.toml")
    assert [c.overrides["mesh.box.h"] for c in mc.cases] == [0.035, 0.025, 0.018, 0.013]
    assert len(pe.cases) == 3 * 3 * 2
    # the quarter period they stop at: 1 / (4 f0), f0 = sqrt(2 mu / rho) / (4 L) of the vibrating bar
    d = mc.cases[0].scene().data
    f0 = math.sqrt(2 * d["material_object"].mu / d["material_object"].density) / (4 * d["mesh"]["box"]["size"][0])
    assert d["time"]["duration"] == pytest.approx(1 / (4 * f0), rel=1e-15)


@pytest.mark.parametrize("argv, msg", [
    (["sweep", "plot", "somewhere"], "usage: ductile sweep plot"),
    (["sweep", "x.toml", "--x", "a"], "--x belong to `ductile sweep plot"),
    (["sweep", "plot", "d", "--x", "a", "--y", "b", "--resume"], "--resume belong to running a sweep"),
    (["sweep", "x.toml", "--workers", "0"], "--workers must be >= 1"),
])
def test_command_line_misuse_is_one_line(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1
