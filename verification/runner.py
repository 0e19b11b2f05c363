"""Run verification cases, print the pass/fail table, write results and figures."""

from __future__ import annotations

import argparse
import gc
import json
import platform
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .registry import Case, Context, Outcome, select
from ductile.io import to_jsonable

__all__ = ["run_cases", "main", "add_arguments", "run_from_args"]




def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    try:
        return f"{float(v):.3g}"
    except (TypeError, ValueError):
        return str(v)


def run_case(c: Case, ctx: Context) -> dict[str, Any]:
    """Run one case; never raises (an exception is a failure with its message)."""
    t0 = time.perf_counter()
    error = None
    try:
        out = c.run(ctx)
        if not isinstance(out, Outcome):
            raise TypeError(f"case returned {type(out).__name__}, not Outcome")
    except Exception as e:  # a crashing case fails, with its message
        error = f"{type(e).__name__}: {e}"
        out = Outcome(measured={}, details={"traceback": traceback.format_exc()})
    wall = time.perf_counter() - t0
    checks = []
    for chk in c.checks:
        v = out.measured.get(chk.name)
        checks.append({"name": chk.name, "op": chk.op, "tolerance": chk.tolerance, "reason": chk.reason,
                       "measured": v, "passed": chk.passes(v) if v is not None else False})
    extra = set(out.measured) - {chk.name for chk in c.checks}
    if extra:
        error = (error + "; " if error else "") + f"undeclared measured values {sorted(extra)}"
    passed = error is None and all(k["passed"] for k in checks)
    return {"case": c.name, "title": c.title, "quick_member": c.quick, "quick_run": ctx.quick,
            "passed": passed, "error": error, "wall_time_s": wall, "checks": checks,
            "details": out.details, "_figure": out.figure}


def run_cases(cases: Sequence[Case], quick: bool = False, out_dir: str | Path = "paper",
              progress: bool = True, stream=sys.stdout) -> list[dict[str, Any]]:
    """Run cases in order, write ``<out>/results/<case>.json`` and ``<out>/figures/<case>.png``.

    Returns
    -------
    list of dict
        One result per case (as written to JSON).
    """
    out_dir = Path(out_dir)
    (out_dir / "results").mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    machine = {"python": platform.python_version(), "numpy": np.__version__,
               "processor": platform.processor() or platform.machine(), "system": platform.platform()}
    results = []
    bar = None
    if progress:
        from ductile.progress import progress_bar

        bar = progress_bar(len(cases), "verify", "case", file=sys.stderr)
    # the case modules, sympy and scikit-fem leave ~50,000 long-lived objects that every collection of the
    # cyclic garbage collector would walk again; a remeshing run allocates many small containers (crack-speed
    # strip, h = 12 mm: 52.1 s CPU with them tracked, 45.4 s frozen, measured side by side)
    gc.freeze()
    with tempfile.TemporaryDirectory(prefix="ductile-verify-") as tmp:
        ctx = Context(quick=quick, workdir=Path(tmp), progress=progress)
        for c in cases:
            if bar is not None:
                bar.set_postfix_str(c.name)
            r = run_case(c, ctx)
            fig = r.pop("_figure")
            if fig is not None:
                fig.savefig(out_dir / "figures" / f"{c.name}.png", dpi=120, bbox_inches="tight")
                plt.close(fig)
                r["figure"] = f"figures/{c.name}.png"
            r["machine"] = machine
            (out_dir / "results" / f"{c.name}.json").write_text(json.dumps(to_jsonable(r), indent=2) + "\n")
            results.append(r)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    print_table(results, stream)
    write_summary(out_dir)
    return results


def write_summary(out_dir: str | Path) -> Path:
    """``<out>/results/summary.md``: one Markdown table over every result file present.

    Built from the JSON files on disk (not only this run's), so a partial run
    (``--only``) updates its rows and keeps the others; each row says whether
    it came from a quick or a full run.
    """
    out_dir = Path(out_dir)
    rows = ["| case | check | measured | bound | result | run | time [s] |", "|---|---|---|---|---|---|---|"]
    for p in sorted((out_dir / "results").glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if "checks" not in r:
            continue
        for i, k in enumerate(r["checks"]):
            rows.append(f"| {r['case'] if i == 0 else ''} | {k['name']} | {_fmt(k['measured'])} | "
                        f"{k['op']} {_fmt(k['tolerance'])} | {'pass' if k['passed'] else 'FAIL'} | "
                        f"{('quick' if r.get('quick_run') else 'full') if i == 0 else ''} | "
                        f"{format(r['wall_time_s'], '.1f') if i == 0 else ''} |")
    path = out_dir / "results" / "summary.md"
    path.write_text("# Verification results\n\nGenerated by `ductile verify` from `results/*.json`; "
                    "do not edit by hand.\n\n" + "\n".join(rows) + "\n")
    return path


def print_table(results: Sequence[dict[str, Any]], stream=sys.stdout) -> None:
    """The pass/fail table: one row per check with measured figure and tolerance."""
    rows = [("case", "check", "measured", "bound", "result", "time")]
    for r in results:
        for i, k in enumerate(r["checks"]):
            rows.append((r["case"] if i == 0 else "", k["name"], _fmt(k["measured"]),
                         f"{k['op']} {_fmt(k['tolerance'])}", "pass" if k["passed"] else "FAIL",
                         f"{r['wall_time_s']:.1f}s" if i == 0 else ""))
        if r["error"]:
            rows.append(("", "error", r["error"][:70], "", "FAIL", ""))
    w = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for j, row in enumerate(rows):
        print("  ".join(s.ljust(w[i]) for i, s in enumerate(row)).rstrip(), file=stream)
        if j == 0:
            print("  ".join("-" * x for x in w), file=stream)
    n_fail = sum(not r["passed"] for r in results)
    print(f"\n{len(results) - n_fail}/{len(results)} cases passed", file=stream)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by ``ductile verify`` and ``python -m verification``."""
    p.add_argument("--quick", action="store_true", help="run only the quick (CI) subset")
    p.add_argument("--only", nargs="+", metavar="NAME", help="run only these cases")
    p.add_argument("--list", action="store_true", help="list the cases with their tolerances and exit")
    p.add_argument("--out", default="paper", help="directory for results/ and figures/ (default: paper)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--backend", choices=("numpy", "numba"), default=None,
                   help="force evaluation of every simulation (default numpy; numba needs the [fast] extra)")


def run_from_args(args: argparse.Namespace) -> int:
    """Run what the parsed options ask for; exit status 1 if any case fails."""
    if getattr(args, "backend", None):
        from ductile.backends import set_default_backend

        set_default_backend(args.backend)
    cases = select(args.only, quick=args.quick)
    if args.list:
        for c in cases:
            print(f"{c.name}{'  [quick]' if c.quick else ''}: {c.title}")
            for k in c.checks:
                print(f"    {k.name} {k.op} {k.tolerance:g}: {k.reason}")
        return 0
    results = run_cases(cases, quick=args.quick, out_dir=args.out, progress=not args.no_progress)
    return 0 if all(r["passed"] for r in results) else 1


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m verification``."""
    p = argparse.ArgumentParser(prog="python -m verification", description="ductile verification suite")
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run_from_args(args)
    except KeyError as e:
        print(f"verification: error: {e.args[0]}", file=sys.stderr)
        return 2
