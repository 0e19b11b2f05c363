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

import contextlib
import importlib.util
import logging
import os
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

from ..errors import CommandError, SweepInterrupted
from ..output.lock import DirectoryLock
from ..plan import DEFAULT_MAX_STEPS, format_duration
from .case import CASES_DIR, completed_row, plan_case, run_case
from .directory import SweepDirectory, check_sweep_target
from .spec import SweepSpec
from .table import write_table

__all__ = ["SweepResult", "SweepInterrupted", "run_sweep", "run_serial", "prepare_sweep_dir", "column_order",
           "plan_cases"]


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
    """Create (or, with ``resume``, reopen) the sweep directory and store the sweep file in it.

    See :mod:`ductile.sweep.directory` for what is refused.

    Raises
    ------
    DirectoryExistsError
        When it already holds a sweep and ``resume`` is false.
    CommandError
        A folder that ``ductile sweep`` did not create.
    """
    sd = _open(spec, sweep_dir, resume, [], None)
    sd.release()
    return sd.path


@contextlib.contextmanager
def _locked(sweep_dir: str | os.PathLike, resume: bool) -> Iterator[DirectoryLock | None]:
    """Refuse early what may not be written (nothing changed); lock an existing folder for the block.

    A folder that does not exist yet is locked when it is created (:meth:`SweepDirectory.prepare`).
    """
    check_sweep_target(sweep_dir, resume)
    p = Path(sweep_dir)
    lock = DirectoryLock(p, "sweep").acquire() if p.is_dir() else None
    try:
        yield lock
    finally:
        if lock is not None:
            lock.release()


def _open(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool, todo: list,
          lock: DirectoryLock | None) -> SweepDirectory:
    """The prepared, locked sweep directory with ``sweep.toml`` written and the case folders of ``todo`` owned.

    A failure on the way removes what it wrote (no case has started yet).
    """
    sd = SweepDirectory.prepare(sweep_dir, spec.name, resume, lock=lock)
    try:
        sd.put("sweep.toml", lambda p: p.write_text(spec.text))
        sd.own(f"{CASES_DIR}/", *[f"{CASES_DIR}/{c.case_id}/" for c in todo])
        (sd.path / CASES_DIR).mkdir(exist_ok=True)
    except BaseException:
        sd.discard()
        raise
    return sd


def _split(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool) -> tuple[dict, list]:
    """Rows of the cases already complete (``resume``; results collected again) and the cases to run."""
    rows, todo = {}, []
    d = str(Path(sweep_dir).absolute())
    cases = spec.cases
    for c in cases:
        row = completed_row(c, d, spec.collect, spec.derived) if resume else None
        if row is None:
            todo.append(c)
        else:
            rows[c.index] = row
    return rows, todo


def plan_cases(spec: SweepSpec, plans: list[dict], workers: int, log: Callable[[str], None]) -> None:
    """Refuse the sweep when ``ductile run`` would refuse any case; else log the total plan and estimate.

    Parameters
    ----------
    spec : SweepSpec
    plans : list of dict
        :func:`ductile.sweep.case.plan_case` of every case to run.
    workers : int
        Cases run at once (for the wall-time estimate).
    log : callable

    Raises
    ------
    CommandError
        Naming the first refused case, its overrides and the reason, and how many more were refused.
    """
    refused = sorted((p for p in plans if p["refused"]), key=lambda p: p["case"])
    if refused:
        c = spec.cases[refused[0]["case"]]
        ov = ", ".join(f"{k} = {v!r}" for k, v in c.overrides.items())
        ids = ", ".join(f"{p['case']:04d}" for p in refused[1:6]) + (", ..." if len(refused) > 6 else "")
        more = f"; {len(refused) - 1} more cases refused ({ids})" if len(refused) > 1 else ""
        raise CommandError(f"sweep {spec.name}: case {c.case_id}" + (f" ({ov})" if ov else "")
                           + f": {refused[0]['refused']}{more}; no case ran")
    ok = [p for p in plans if p.get("steps")]
    if not ok:
        return
    big = max(ok, key=lambda p: p["steps"])
    total = sum(p["wall_time_estimate"] for p in ok)
    log(f"sweep {spec.name}: planned {sum(p['steps'] for p in ok):,} steps in {len(ok)} cases (largest: case "
        f"{big['case']:04d}, {big['steps']:,} steps of {big['dt']:.3g} s), estimated stepping time "
        f"{format_duration(total)} in all, about {format_duration(total / max(1, workers))} on {workers} workers")


def _record_table(sd: SweepDirectory, rows: dict, cols: list) -> None:
    write_table(sd.path, list(rows.values()), cols, put=sd.put)


def run_serial(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool = False, *,
               max_steps: int = DEFAULT_MAX_STEPS, log: Callable[[str], None] | None = None) -> SweepResult:
    """Run every case one by one in this process (the reference the Dask driver is checked against).

    The same rules as :func:`run_sweep`: every case planned and checked
    first (``max_steps``; ``0`` skips the planning), the sweep directory's
    rules and lock, a table that holds the cases finished so far when interrupted.
    """
    log = log or (lambda m: None)
    with _locked(sweep_dir, resume) as lock:
        rows, todo = _split(spec, sweep_dir, resume)
        res = SweepResult(workers=1, resumed=len(rows))
        try:
            if max_steps and todo:
                plan_cases(spec, [plan_case(c, max_steps) for c in todo], 1, log)
        except KeyboardInterrupt:
            raise SweepInterrupted(None, 0, len(spec.cases)) from None
        sd = _open(spec, sweep_dir, resume, todo, lock)
        try:
            _serial(spec, sd, todo, rows, res)
        finally:
            sd.release()
    return res


def _serial(spec: SweepSpec, sd: SweepDirectory, todo: list, rows: dict, res: SweepResult) -> None:
    cols = column_order(spec)
    t0 = time.perf_counter()
    try:
        for c in todo:
            rows[c.index] = run_case(c, str(sd.path), spec.collect, spec.derived)
            res.ran += 1
    except KeyboardInterrupt:
        _record_table(sd, rows, cols)
        raise SweepInterrupted(sd.path, len(rows), len(spec.cases)) from None
    res.wall_time = time.perf_counter() - t0
    res.rows = [rows[i] for i in sorted(rows)]
    res.failed = sum(r["status"] != "ok" for r in res.rows)
    _record_table(sd, rows, cols)


def _client(scheduler: str | None, workers: int | None):
    """A connected client and the cluster it owns (None for an external scheduler)."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        client.wait_for_workers(1, timeout=120)
        return client, None
    n = workers or os.cpu_count() or 1
    # a free port: other sweeps or notebooks on the machine may hold Dask's default 8787
    # silence_logs: the workers' own warnings (a task cancelled by Ctrl-C, a worker killed on closing) would
    # interleave with the sweep's messages; a case's failure is in its row, a dead worker's too
    with _workers_ignore_sigint():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes that ignore SIGINT: a terminal's Ctrl-C reaches the whole process group.

    The driver alone handles Ctrl-C (it writes the table and closes the cluster, which stops the
    workers); a worker that took it would print its KeyboardInterrupt traceback. An ignored
    disposition is inherited by the processes started meanwhile (and Python keeps it); the
    driver's own handler is back afterwards. Main thread only (elsewhere signals cannot be set).
    A Ctrl-C while the cluster starts is lost (the next one stops the sweep).
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _running(client, nthreads: int) -> int:
    """Cases being processed by the workers now (at most one per worker thread)."""
    try:
        return min(nthreads, sum(len(v) for v in client.processing().values()))
    except Exception:  # noqa: BLE001 - progress display only
        return 0


def run_sweep(spec: SweepSpec, sweep_dir: str | os.PathLike, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              log: Callable[[str], None] | None = None, client=None,
              max_steps: int = DEFAULT_MAX_STEPS) -> SweepResult:
    """Run a sweep on Dask and write its table.

    Order of work: the sweep directory is checked (nothing changed yet),
    every case to run is planned on the cluster and refused as ``ductile
    run`` would refuse it (:func:`plan_cases`), and only then is the
    directory created and are the cases submitted. SIGINT (Ctrl-C) stops
    the sweep: the table is written with the cases finished so far and
    :class:`SweepInterrupted` raised; ``resume=True`` then continues, the
    interrupted cases from their checkpoints.

    Parameters
    ----------
    spec : SweepSpec
    sweep_dir : path
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:PORT``); default: a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default: the machine's cores).
    resume : bool
        Keep the cases already completed with the same scene hash (their
        results collected again from their summaries); run the others.
    progress : bool
        tqdm bar over the cases (done / failed / running, ETA) on stderr.
    log : callable, optional
        Receives one-line messages (default: print to stderr).
    client : distributed.Client, optional
        Use this client (e.g. of a ``dask-jobqueue`` cluster) instead of
        ``scheduler``/``workers``; it is left open.
    max_steps : int
        ``--max-steps`` of every case (``0``: no limit, and no planning).

    Returns
    -------
    SweepResult

    Raises
    ------
    CommandError
        A case ``ductile run`` would refuse, or a folder the sweep may not write.
    SweepInterrupted
        SIGINT or SIGTERM.
    """
    log = log or (lambda m: print(m, file=sys.stderr))
    with _locked(sweep_dir, resume) as lock, _term_as_interrupt() as got:
        rows, todo = _split(spec, sweep_dir, resume)
        res = SweepResult(resumed=len(rows))
        if not todo:
            done = _open(spec, sweep_dir, resume, todo, lock)
            res.rows = [rows[i] for i in sorted(rows)]
            _record_table(done, rows, column_order(spec))
            done.release()
            log(f"sweep {spec.name}: all {len(spec.cases)} cases already complete in {done.path}")
            return res
        try:
            _distributed(spec, sweep_dir, resume, todo, rows, res, lock, scheduler, workers, progress, log, client,
                         max_steps)
        except SweepInterrupted as e:
            e.signum = got[0] if got else e.signum
            raise
    return res


@contextlib.contextmanager
def _term_as_interrupt() -> Iterator[list[int]]:
    """SIGTERM stops the sweep as Ctrl-C does: table written, cluster closed (main thread only).

    Yields the list that receives the signal number once SIGTERM came.
    """
    import signal
    import threading

    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return

    def on_term(signum, frame):
        got.append(signum)
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_term)
    try:
        yield got
    finally:
        signal.signal(signal.SIGTERM, old)


def _distributed(spec: SweepSpec, sweep_dir: str | os.PathLike, resume: bool, todo: list, rows: dict,
                 res: SweepResult, lock: DirectoryLock | None, scheduler: str | None, workers: int | None,
                 progress: bool, log: Callable[[str], None], client, max_steps: int) -> None:
    """Plan, then run the cases of ``todo`` on the cluster (see :func:`run_sweep`)."""
    cols = column_order(spec)
    own = client is None
    sd: SweepDirectory | None = None
    try:
        client, cluster = _client(scheduler, workers) if own else (client, None)
    except KeyboardInterrupt:
        raise SweepInterrupted(None, 0, len(spec.cases)) from None
    try:
        nthreads = _describe(client, res, scheduler, own, spec, todo, log)
        run_id = uuid.uuid4().hex[:8]  # keys unique per run: a shared client may hold an earlier sweep's
        if max_steps:
            plans = client.gather(client.map(plan_case, todo, max_steps=max_steps, pure=False,
                                             key=[f"ductile-plan-{c.case_id}-{run_id}" for c in todo]))
            plan_cases(spec, plans, nthreads, log)
        sd = _open(spec, sweep_dir, resume, todo, lock)
        t0 = time.perf_counter()
        futs = {client.submit(run_case, c, str(sd.path), spec.collect, spec.derived, pure=False,
                              key=f"ductile-case-{c.case_id}-{run_id}"): c for c in todo}
        _follow(client, futs, rows, res, nthreads, sd, cols, progress)
        res.wall_time = time.perf_counter() - t0
        res.rows = [rows[i] for i in sorted(rows)]
        res.failed = sum(r["status"] != "ok" for r in res.rows)
        _record_table(sd, rows, cols)
    except KeyboardInterrupt:
        if sd is not None:
            _record_table(sd, rows, cols)
        raise SweepInterrupted(sd.path if sd is not None else None, len(rows), len(spec.cases)) from None
    finally:
        _close(client if own else None, cluster)
        if sd is not None:
            sd.release()


def _describe(client, res: SweepResult, scheduler: str | None, own: bool, spec: SweepSpec, todo: list,
              log: Callable[[str], None]) -> int:
    """Fill the cluster's part of ``res``, log where the cases run; returns the worker threads."""
    info = client.scheduler_info()
    res.workers = len(info.get("workers", {}))
    nthreads = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or 1
    res.dashboard = client.dashboard_link if "dashboard" in info.get("services", {}) else None
    where = (scheduler or (None if own else client.scheduler.address)
             or f"a LocalCluster of {res.workers} worker processes, 1 thread each")
    log(f"sweep {spec.name}: {len(todo)} cases to run ({res.resumed} already complete) on {where}")
    pages = "" if importlib.util.find_spec("bokeh") else " (its pages need bokeh: pip install bokeh)"
    log(f"dask dashboard: {res.dashboard}{pages}" if res.dashboard else "dask dashboard: not available")
    return nthreads


def _close(client, cluster) -> None:
    """Close what the sweep started; a second Ctrl-C while closing does not leave a traceback."""
    try:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    except KeyboardInterrupt:
        pass


def _follow(client, futs: dict, rows: dict, res: SweepResult, nthreads: int, sd: SweepDirectory, cols: list,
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
                _record_table(sd, rows, cols)  # a stopped sweep keeps what finished
            bar.set_postfix_str(f"done {res.ran - failed}, failed {failed}, "
                                f"running {_running(client, nthreads) if pending else 0}")
    finally:
        bar.close()
