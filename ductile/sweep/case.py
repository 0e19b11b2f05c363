"""Running one case of a sweep into its own run directory, and reading its results.

:func:`run_case` is what a Dask worker executes (and what a serial loop
calls): it builds the case's scene, runs it with :func:`ductile.output.rundir.run_scene`
into ``SWEEP_DIR/cases/NNNN/`` (the layout of ``ductile run``), and returns
one table row. It never raises for a failing case: the row carries
``status`` (``ok``; ``failed`` when the simulation stopped on a NaN or an
inverted element; ``error`` for anything else), ``exit_status`` (0, 3, 2 as
``ductile run`` would exit) and the error message. The case's row is also
written beside its run as ``case.json`` (what ``--resume`` reads back).
"""

from __future__ import annotations

import dataclasses
import json
import math
import socket
import time
import warnings
from pathlib import Path
from typing import Any

from ..errors import UnknownNameError
from .spec import Case, parse_key, scene_hash, scene_toml

__all__ = ["run_case", "plan_case", "collect", "derived", "completed_row", "CASES_DIR"]

#: Folder of the case run directories inside a sweep directory.
CASES_DIR = "cases"


def _get(d: Any, key: str) -> Any:
    """Value of a dotted path in a summary; ``None`` below a null; KeyError for a missing key."""
    node = d
    walked: list = []
    for p in parse_key(key):
        if node is None:
            return None
        if isinstance(p, int):
            if not isinstance(node, list) or p >= len(node):
                raise UnknownNameError(f"summary.json has no {'.'.join(map(str, walked)) or 'top-level'}[{p}] "
                               f"(results.collect {key!r})")
        elif not isinstance(node, dict) or p not in node:
            here = ", ".join(sorted(node)) if isinstance(node, dict) else type(node).__name__
            raise UnknownNameError(f"summary.json has no key {p!r} under {'.'.join(map(str, walked)) or 'the top level'} "
                           f"(results.collect {key!r}; keys there: {here})")
        node = node[p]
        walked.append(p)
    return node


def collect(summary: dict, keys: list[str]) -> dict[str, Any]:
    """The ``results.collect`` values of a summary (dotted paths).

    Raises
    ------
    UnknownNameError
        When a path names a key the summary does not have.
    """
    return {k: _get(summary, k) for k in keys}


def derived(summary: dict, names: list[str]) -> dict[str, Any]:
    """The derived quantities (see :data:`ductile.sweep.spec.DERIVED`) of a summary."""
    fr = summary.get("fracture")
    out: dict[str, Any] = {}
    for n in names:
        if n == "fragments":
            out[n] = fr["fragments"] if fr else None
        elif n == "crack_area":
            out[n] = fr["crack"]["area"] if fr else None
        elif n == "first_fracture_time":
            ts = [e["time"] for e in summary.get("events", [])
                  if e.get("kind") == "fracture" and e.get("status") == "split"]
            out[n] = min(ts) if ts else None
        elif n == "energy_balance":
            e = summary.get("energies") or {}
            a, b = e.get("initial"), e.get("final")
            out[n] = b["balance"] - a["balance"] if a and b else None
        elif n == "wall_time":
            out[n] = summary.get("wall_time")
    return out


def _where() -> tuple[str, str]:
    """Host name and worker address (``in-process`` outside Dask)."""
    try:
        from distributed import get_worker

        w = get_worker().address
    except (ImportError, ValueError):
        w = "in-process"
    return socket.gethostname(), w


def _clean(x: Any) -> Any:
    """NaN and infinities as None (JSON has no NaN)."""
    return None if isinstance(x, float) and not math.isfinite(x) else x


def _results(summary: dict | None, collect_keys: list[str], derived_names: list[str], status: str, code: int,
             error: str | None) -> tuple[dict, str, int, str | None]:
    """The result columns of a summary, and the status once collecting them is done (a missing key is an error)."""
    results: dict[str, Any] = {k: None for k in collect_keys + derived_names}
    if summary is not None and status == "ok":
        try:
            results.update(collect(summary, collect_keys))
        except KeyError as e:
            status, code, error = "error", 2, e.args[0]
        results.update(derived(summary, derived_names))
    return {k: _clean(v) for k, v in results.items()}, status, code, error


def _row(case: Case, results: dict, wall: float | None, status: str, code: int, error: str | None,
         host: str | None, worker: str | None, resumed: bool) -> dict:
    return {"case": case.index, **case.overrides, **results, "case_wall_time": wall, "status": status,
            "exit_status": code, "error": error, "host": host, "worker": worker, "resumed": resumed,
            "scene_hash": case.scene_hash, "run_dir": f"{CASES_DIR}/{case.case_id}"}


def _resumable(out: Path, case: Case) -> bool:
    """Whether ``out`` holds an interrupted run of this very case that ``resume_run`` can continue.

    Its marker records the scene text the case ran (a sweep run records it, see :func:`run_case`); the
    scene rebuilt from that text must have this case's hash, with no other overrides or schedule.
    """
    from ..errors import DuctileError
    from ..output.ownership import Ownership
    from ..scene import parse_scene

    if not (out / "checkpoint.npz").is_file():
        return False
    try:
        owner = Ownership.open(out)
        info = owner.info.get("run") or {}
        if "checkpoint.npz" not in owner.manifest or info.get("overrides") or info.get("duration") is not None \
                or info.get("frames") is not None or not info.get("scene_text"):
            return False
        sc = parse_scene(info["scene_text"], info["scene_source"], Path(info["base"]) if info.get("base") else None)
    except (DuctileError, KeyError, TypeError, OSError):
        return False
    return scene_hash(sc) == case.scene_hash


def _unstarted(out: Path) -> None:
    """Remove what a run killed before its marker was in place left in the case folder (its temporary marker).

    Only when the folder has no run marker and holds nothing else: the sweep owns the case folder,
    and such a file can only be the case's own run's; anything else is left for the run's refusal.
    """
    from ..output.lock import LOCK_NAME
    from ..output.ownership import MARKER

    if not out.is_dir() or out.is_symlink() or (out / MARKER).exists():
        return
    entries = list(out.iterdir())
    mine = [e for e in entries if e.is_file() and not e.is_symlink()
            and (e.name == LOCK_NAME or (e.name.startswith(".tmp") and e.name.endswith(f"-{MARKER}")))]
    if len(mine) == len(entries):
        for e in mine:
            e.unlink()


def _execute(case: Case, out: Path) -> tuple[dict | None, bool]:
    """Run the case into ``out`` (continued from its checkpoint when it can be): its summary, and whether resumed.

    Raises what the run raises; KeyboardInterrupt when a signal interrupted it (the checkpoint stays).
    """
    from ..errors import CommandError
    from ..output.rundir import resume_run, run_scene

    summary = None
    resumed = False
    _unstarted(out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # recorded in summary.json's "warnings"
        if _resumable(out, case):
            try:
                _, summary = resume_run(out)
                resumed = True
            except (OSError, ValueError, EOFError, KeyError, CommandError):  # unreadable: run it from the start
                summary = None
        if summary is None:
            sc = case.scene()
            text = scene_toml(case.raw)
            if text is not None:  # recorded in the run's marker: what --resume rebuilds the case from
                sc = dataclasses.replace(sc, text=text)
            # force: a step the sweep sets is the knob under study; a case that blows up is recorded as
            # failed (status 3) instead of being refused before it starts. overwrite: the sweep owns the
            # case folder; only what that case's run wrote is removed (its manifest), anything else refuses
            _, summary = run_scene(sc, out, overwrite=True, force=True)
    if summary.get("status") == "interrupted":
        raise KeyboardInterrupt
    return summary, resumed


def _record(case: Case, out: Path, row: dict, summary: dict | None) -> None:
    """Stamp the case into its ``summary.json`` and write ``case.json``, both owned by the case's run directory."""
    from ..output.ownership import MARKER, Ownership

    out.mkdir(parents=True, exist_ok=True)
    owner = Ownership.open(out) if (out / MARKER).is_file() else Ownership(out)
    if summary is not None and (out / "summary.json").is_file():
        # stamp the case into its summary: --resume compares this scene hash
        summary["sweep"] = {"case": case.index, "scene_hash": case.scene_hash, "overrides": case.overrides}
        text = json.dumps(summary, indent=2) + "\n"
        owner.put("summary.json", lambda p: p.write_text(text))
    rtext = json.dumps(row, indent=1) + "\n"
    owner.put("case.json", lambda p: p.write_text(rtext))


def run_case(case: Case, sweep_dir: str, collect_keys: list[str], derived_names: list[str]) -> dict:
    """Run one case into ``sweep_dir/cases/<case_id>`` and return its table row (never raises for the case).

    A folder that holds an interrupted run of this case (same scene hash, a
    checkpoint) is continued from its checkpoint; any other earlier run of
    the case is replaced (only the files that run wrote are removed).

    Parameters
    ----------
    case : Case
    sweep_dir : str
        The sweep directory (shared storage when workers run on other machines).
    collect_keys, derived_names : list of str
        ``[results]`` of the sweep file.

    Returns
    -------
    dict
        ``case``, the overrides, the results, ``case_wall_time``, ``status``,
        ``exit_status``, ``error``, ``host``, ``worker``, ``resumed``,
        ``scene_hash``, ``run_dir`` (relative to the sweep directory).

    Raises
    ------
    KeyboardInterrupt
        When SIGINT or SIGTERM interrupted the case's run (in the main
        thread: a serial sweep); its checkpoint stays for ``--resume``.
    """
    from ..errors import SimulationError

    host, worker = _where()
    out = Path(sweep_dir) / CASES_DIR / case.case_id
    t0 = time.perf_counter()
    status, code, error, summary = "ok", 0, None, None
    try:
        summary, _ = _execute(case, out)
    except SimulationError as e:
        status, code, error = "failed", 3, str(e)
    except Exception as e:  # noqa: BLE001 - any error of one case is recorded, the others go on
        status, code, error = "error", 2, f"{type(e).__name__}: {e}"
    if (out / "summary.json").is_file():
        try:
            summary = json.loads((out / "summary.json").read_text())
        except ValueError:  # a damaged summary the run refused to replace: the error above names it
            pass
    results, status, code, error = _results(summary, collect_keys, derived_names, status, code, error)
    row = _row(case, results, time.perf_counter() - t0, status, code, error, host, worker, False)
    _record(case, out, row, summary)
    return row


def plan_case(case: Case, max_steps: int) -> dict:
    """The plan of one case (what ``ductile run`` plans and refuses, see :func:`ductile.plan.plan_run`).

    Never raises: the result is the plan (``steps``, ``frames``, ``dt``,
    ``limiting``, ``wall_time_estimate``) with ``case``, plus ``refused``
    (the message of a refusal of ``ductile run``, else None) and
    ``error`` (a case that cannot even be built: the run records it).
    """
    from ..errors import CommandError, InputError
    from ..output.rundir import check_fracture, check_step
    from ..plan import plan_run
    from ..scene import build_simulation

    out: dict[str, Any] = {"case": case.index, "refused": None, "error": None}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = build_simulation(case.scene())
            check_step(sim, force=True)  # the sweep runs its steps forced (see run_case)
            try:  # a threshold that would crack node after node and never end: refused as by ductile run
                check_fracture(sim)
            except InputError as e:
                raise CommandError(str(e)) from None
            out.update(plan_run(sim, sim.duration, max_steps, quiet=True))
    except CommandError as e:
        out["refused"] = str(e)
    except Exception as e:  # noqa: BLE001 - the run of the case fails the same way and records it
        out["error"] = f"{type(e).__name__}: {e}"
    return out


def completed_row(case: Case, sweep_dir: str, collect_keys: list[str] | None = None,
                  derived_names: list[str] | None = None) -> dict | None:
    """The row of a case already completed with the same scene hash, else None (``--resume``).

    Completed means ``summary.json`` says ``status = "ok"`` and records
    this case's effective scene hash (``sweep.scene_hash``, stamped by
    :func:`run_case`), and every file it lists is the one the run wrote
    (size and SHA-256 of the run directory's manifest): a deleted, cut or
    changed output makes the case run again. With ``collect_keys`` / ``derived_names`` (the
    sweep file's ``[results]`` now) every result column is computed again
    from ``summary.json``, so a key added to ``collect`` is filled for the
    kept cases too; the bookkeeping (wall time, host, worker) is the stored row's.
    """
    d = Path(sweep_dir) / CASES_DIR / case.case_id
    try:
        summary = json.loads((d / "summary.json").read_text())
        row = json.loads((d / "case.json").read_text())
    except (OSError, ValueError):
        return None
    if not (isinstance(summary, dict) and isinstance(row, dict)):
        return None
    if summary.get("status") != "ok" or (summary.get("sweep") or {}).get("scene_hash") != case.scene_hash:
        return None
    if row.get("status") != "ok" or row.get("scene_hash") != case.scene_hash:
        return None
    if not _intact(d, summary):
        return None
    if collect_keys is None and derived_names is None:
        return {**row, "resumed": True}
    results, status, code, error = _results(summary, collect_keys or [], derived_names or [], "ok", 0, None)
    return _row(case, results, row.get("case_wall_time"), status, code, error, row.get("host"), row.get("worker"),
                True)


def _intact(out: Path, summary: dict) -> bool:
    """Whether every file ``summary.json`` lists in ``out`` is the one its run wrote (its manifest's size and hash)."""
    from ..errors import DuctileError
    from ..output.ownership import Ownership

    files = summary.get("files")
    if not isinstance(files, list):
        return False
    try:
        return not Ownership.open(out).verify(files)
    except (DuctileError, OSError, ValueError, TypeError):
        return False
