"""The Dask driver of a sweep: submit every case, follow them, write the table.

By default a :class:`distributed.LocalCluster` sized to the machine runs
the cases (worker processes with one thread each: a case is numpy-bound and
holds the GIL between numpy calls, so threads would serialise it);
``scheduler="tcp://HOST:PORT"`` submits the same tasks to a running
cluster instead. Every worker writes its case's run directory under the
sweep directory itself, so workers on other machines need the sweep
directory on shared storage at the same path.

Layout of a sweep directory::

    SWEEP_DIR/
      sweep.toml            the sweep file as run
      cases/NNNN/           the run directory of case NNNN (``ductile run`` layout) and case.json (its row)
      results.jsonl         one row per case (ductile.sweep.table)
      results.csv
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .case import CASES_DIR, completed_row, run_case
from .spec import SweepSpec
from .table import TABLE_JSONL, write_table

__all__ = ["SweepResult", "run_sweep", "run_serial", "prepare_sweep_dir", "column_order"]


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    rows : list of dict
        The table, by case.
    ran : int
        Cases run now.
    resumed : int
        Cases taken from a previous run (``--resume``).
    failed : int
        Cases whose status is not ``ok``.
    wall_time : float
        Wall time of the run phase [s] (cluster start excluded).
    dashboard : str or None
    workers : int
    """

    rows: list = field(default_factory=list)
    ran: int = 0
    resumed: int = 0
    failed: int = 0
    wall_time: float = 0.0
    dashboard: str | None = None
    workers: int = 0


def column_order(spec: SweepSpec) -> list[str]:
    """Table columns: case, parameters, results, then the sweep's bookkeeping."""
    return ["case", *spec.parameters, *spec.results, "case_wall_time", "status", "exit_status", "error", "host",
            "worker", "resumed", "scene_hash", "run_dir"]


def prepare_sweep_dir(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool = False) -> Path:
    """Create the sweep directory and store the sweep file in it.

    Raises
    ------
    FileExistsError
        When it already holds a sweep and ``resume`` is false.
    """
    d = Path(sweep_dir).resolve()
    if d.exists() and not d.is_dir():
        raise FileExistsError(f"sweep directory {d} exists and is a file")
    if not resume and ((d / TABLE_JSONL).exists() or (d / CASES_DIR).exists()):
        raise FileExistsError(f"sweep directory {sweep_dir} already holds a sweep; pass --resume to complete it "
                              f"or choose another with -o")
    d.mkdir(parents=True, exist_ok=True)
    (d / CASES_DIR).mkdir(exist_ok=True)
    (d / "sweep.toml").write_text(spec.text)
    return d


def run_serial(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool = False) -> SweepResult:
    """Run every case one by one in this process (the reference the Dask driver is checked against)."""
    d = prepare_sweep_dir(spec, sweep_dir, resume)
    res = SweepResult(workers=1)
    t0 = time.perf_counter()
    cases = spec.cases
    for c in cases:
        row = completed_row(c, str(d)) if resume else None
        if row is None:
            row = run_case(c, str(d), spec.collect, spec.derived)
            res.ran += 1
        else:
            res.resumed += 1
        res.rows.append(row)
    res.wall_time = time.perf_counter() - t0
    res.failed = sum(r["status"] != "ok" for r in res.rows)
    write_table(d, res.rows, column_order(spec))
    return res


def _client(scheduler: str | None, workers: int | None):
    """A connected client and the cluster it owns (None for an external scheduler)."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        client.wait_for_workers(1, timeout=120)
        return client, None
    n = workers or os.cpu_count() or 1
    # a free port: other sweeps or notebooks on the machine may hold Dask's default 8787
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    return Client(cluster), cluster


def _running(client, nthreads: int) -> int:
    """Cases being processed by the workers now (at most one per worker thread)."""
    try:
        return min(nthreads, sum(len(v) for v in client.processing().values()))
    except Exception:  # noqa: BLE001 - progress display only
        return 0


def run_sweep(spec: SweepSpec, sweep_dir: str | os.PathLike, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              log: Callable[[str], None] | None = None, client=None) -> SweepResult:
    """Run a sweep on Dask and write its table.

    Parameters
    ----------
    spec : SweepSpec
    sweep_dir : path
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:PORT``); default: a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default: the machine's cores).
    resume : bool
        Keep the cases already completed with the same scene hash; run the others.
    progress : bool
        tqdm bar over the cases (done / failed / running, ETA) on stderr.
    log : callable, optional
        Receives one-line messages (default: print to stderr).
    client : distributed.Client, optional
        Use this client (e.g. of a ``dask-jobqueue`` cluster) instead of
        ``scheduler``/``workers``; it is left open.

    Returns
    -------
    SweepResult
    """
    log = log or (lambda m: print(m, file=sys.stderr))
    d = prepare_sweep_dir(spec, sweep_dir, resume)
    cols = column_order(spec)
    rows = {}
    todo = []
    cases = spec.cases
    for c in cases:
        row = completed_row(c, str(d)) if resume else None
        if row is None:
            todo.append(c)
        else:
            rows[c.index] = row
    res = SweepResult(resumed=len(rows))
    if not todo:
        res.rows = [rows[i] for i in sorted(rows)]
        write_table(d, res.rows, cols)
        log(f"sweep {spec.name}: all {len(spec.cases)} cases already complete in {d}")
        return res
    own = client is None
    client, cluster = _client(scheduler, workers) if own else (client, None)
    try:
        info = client.scheduler_info()
        res.workers = len(info.get("workers", {}))
        nthreads = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or 1
        res.dashboard = client.dashboard_link if "dashboard" in info.get("services", {}) else None
        where = (scheduler or (None if own else client.scheduler.address)
                 or f"a LocalCluster of {res.workers} worker processes, 1 thread each")
        log(f"sweep {spec.name}: {len(todo)} cases to run ({res.resumed} already complete) on {where}")
        pages = "" if importlib.util.find_spec("bokeh") else " (its pages need bokeh: pip install bokeh)"
        log(f"dask dashboard: {res.dashboard}{pages}" if res.dashboard else "dask dashboard: not available")
        t0 = time.perf_counter()
        run_id = uuid.uuid4().hex[:8]  # keys unique per run: a shared client may hold an earlier sweep's
        futs = {client.submit(run_case, c, str(d), spec.collect, spec.derived, pure=False,
                              key=f"ductile-case-{c.case_id}-{run_id}"): c for c in todo}
        _follow(client, futs, rows, res, nthreads, d, cols, progress)
        res.wall_time = time.perf_counter() - t0
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()
    res.rows = [rows[i] for i in sorted(rows)]
    res.failed = sum(r["status"] != "ok" for r in res.rows)
    write_table(d, res.rows, cols)
    return res


def _follow(client, futs: dict, rows: dict, res: SweepResult, nthreads: int, d: Path, cols: list,
            progress: bool) -> None:
    """Collect finished cases as they come, updating the progress bar and the table."""
    from distributed import wait
    from ..progress import progress_bar

    pending = set(futs)
    bar = progress_bar(len(futs), "sweep", "case", file=sys.stderr, disable=not progress)
    failed = 0
    try:
        while pending:
            try:
                done, _ = wait(list(pending), timeout=0.5, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for f in done:
                pending.discard(f)
                c = futs[f]
                if f.status == "finished":
                    row = f.result()
                else:  # the worker died or the task could not run: record it, go on
                    err = f.exception()
                    row = {k: None for k in cols}
                    row.update(c.overrides, case=c.index, status="error", exit_status=2,
                               error=f"{type(err).__name__}: {err}", resumed=False, scene_hash=c.scene_hash,
                               run_dir=f"{CASES_DIR}/{c.case_id}")
                rows[c.index] = row
                res.ran += 1
                failed += row["status"] != "ok"
                bar.update(1)
            if done:
                write_table(d, list(rows.values()), cols)  # a stopped sweep keeps what finished
            bar.set_postfix_str(f"done {res.ran - failed}, failed {failed}, "
                                f"running {_running(client, nthreads) if pending else 0}")
    finally:
        bar.close()
