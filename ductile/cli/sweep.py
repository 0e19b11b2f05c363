"""``ductile sweep`` (run a sweep file on Dask) and ``ductile sweep plot`` (plot its table)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import CommandError
from ..plan import DEFAULT_MAX_STEPS
from ..sweep.spec import DEFAULT_MAX_CASES

USAGE = ("ductile sweep SWEEP.toml [-o SWEEP_DIR] [--scheduler ADDRESS] [--workers N] [--resume] [--max-steps N] "
         "[--max-cases N]\n"
         "       ductile sweep plot SWEEP_DIR --x KEY --y KEY [--hue KEY] [--logx] [--logy] [-o PNG]")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand (``sweep plot`` is its second form)."""
    p = sub.add_parser(
        "sweep", help="run a parameter sweep of a scene on Dask, or plot its results", usage=USAGE,
        description="Run every case of a sweep file (a base scene, a grid and/or zip of overrides, the results "
                    "to collect) on a local Dask cluster or a running scheduler; each case writes its own run "
                    "directory under SWEEP_DIR/cases/ and one row of SWEEP_DIR/results.jsonl and results.csv. "
                    "`ductile sweep plot SWEEP_DIR` draws one column against another. Exit status: 0 when every "
                    "case ran, 3 when some case failed (it is in the table with its error), 2 on bad input or a "
                    "case `ductile run` would refuse (checked for every case before any runs), 130 on Ctrl-C "
                    "and 143 on SIGTERM (--resume continues).")
    p.add_argument("target", metavar="SWEEP.toml", help="sweep file (or `plot`, then SWEEP_DIR)")
    p.add_argument("sweep_dir", nargs="?", metavar="SWEEP_DIR", help=argparse.SUPPRESS)
    p.add_argument("-o", "--output", metavar="SWEEP_DIR",
                   help="sweep directory (default: sweeps/<sweep name>; only a folder the sweep created, or an "
                        "empty one); with plot: the PNG, or a folder to write it into")
    run = p.add_argument_group("running a sweep")
    run.add_argument("--scheduler", metavar="ADDRESS", help="submit to a running Dask scheduler (tcp://HOST:PORT) "
                     "instead of starting a local cluster; workers need SWEEP_DIR on shared storage")
    run.add_argument("--workers", type=int, metavar="N", help="worker processes of the local cluster "
                     "(default: the machine's cores)")
    run.add_argument("--resume", action="store_true", help="keep cases whose run directory holds a completed "
                     "summary.json with the same effective scene hash (their results collected again); run the "
                     "others, an interrupted case from its checkpoint")
    run.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS, metavar="N",
                     help=f"refuse the sweep when any case is planned at more than N time steps, as `ductile run "
                          f"--max-steps` (default: {DEFAULT_MAX_STEPS:,}; 0: no limit and no planning)")
    run.add_argument("--max-cases", type=int, default=DEFAULT_MAX_CASES, metavar="N",
                     help=f"refuse a sweep file of more than N cases before expanding them (default: "
                          f"{DEFAULT_MAX_CASES:,}; 0: no limit)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    pl = p.add_argument_group("ductile sweep plot SWEEP_DIR")
    pl.add_argument("--x", metavar="KEY", help="column on the x axis (a parameter or a result)")
    pl.add_argument("--y", metavar="KEY", help="column on the y axis")
    pl.add_argument("--hue", metavar="KEY", help="column that colours the points (one group per value)")
    pl.add_argument("--logx", action="store_true", help="logarithmic x axis")
    pl.add_argument("--logy", action="store_true", help="logarithmic y axis (with --logx: fitted slope)")
    p.set_defaults(func=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    plot_opts = [o for o, v in (("--x", args.x), ("--y", args.y), ("--hue", args.hue), ("--logx", args.logx),
                                ("--logy", args.logy)) if v]
    if args.target == "plot":
        run_opts = [o for o, v in (("--scheduler", args.scheduler), ("--workers", args.workers),
                                   ("--resume", args.resume), ("--max-steps", args.max_steps != DEFAULT_MAX_STEPS),
                                   ("--max-cases", args.max_cases != DEFAULT_MAX_CASES)) if v]
        if run_opts:
            raise CommandError(f"{', '.join(run_opts)} belong to running a sweep, not to plot")
        if not args.sweep_dir or not args.x or not args.y:
            raise CommandError("usage: ductile sweep plot SWEEP_DIR --x KEY --y KEY [--hue KEY] [--logx --logy]")
        return _plot(args)
    if args.sweep_dir:
        raise CommandError(f"unexpected argument {args.sweep_dir!r} (usage: {USAGE.splitlines()[0]})")
    if plot_opts:
        raise CommandError(f"{', '.join(plot_opts)} belong to `ductile sweep plot SWEEP_DIR`")
    if args.workers is not None and args.workers < 1:
        raise CommandError(f"--workers must be >= 1, got {args.workers}")
    for opt, v in (("--max-steps", args.max_steps), ("--max-cases", args.max_cases)):
        if v < 0:
            raise CommandError(f"{opt} must be >= 0 (0: no limit), got {v}")
    if args.workers is not None and args.scheduler:
        raise CommandError("--workers sizes the local cluster; with --scheduler the cluster has its own workers")
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    from ..sweep import load_sweep

    def log(m: str) -> None:
        print(m, file=sys.stderr)

    try:
        from ..sweep.driver import SweepInterrupted, run_sweep
        import distributed  # noqa: F401
    except ImportError:
        raise CommandError("needs dask.distributed: pip install 'ductile-fracture[sweep]' "
                           "(or pip install -e '.[sweep]' in a checkout)") from None
    try:
        spec = load_sweep(args.target, max_cases=args.max_cases, progress=not args.quiet, log=log)
        out = Path(args.output) if args.output else Path("sweeps") / spec.name
        res = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                        progress=not args.quiet, max_steps=args.max_steps, log=log)
    except (SweepInterrupted, KeyboardInterrupt) as e:
        if isinstance(e, SweepInterrupted) and e.path is not None:
            print(f"ductile sweep: interrupted: {e.done} of {e.total} cases are in {e.path}/results.jsonl; "
                  f"`ductile sweep {args.target} -o {e.path} --resume` continues (interrupted cases from their "
                  f"checkpoints)", file=sys.stderr)
        else:
            print("ductile sweep: interrupted before any case ran; nothing was written", file=sys.stderr)
        return 128 + getattr(e, "signum", 2)
    print(f"sweep {spec.name}: {len(res.rows)} cases ({res.ran} run, {res.resumed} resumed, {res.failed} failed) "
          f"in {res.wall_time:.1f} s on {res.workers} workers")
    for r in [r for r in res.rows if r["status"] != "ok"][:5]:
        print(f"  case {r['case']:04d} {r['status']}: {r['error']}", file=sys.stderr)
    print(f"wrote {out}/results.jsonl, {out}/results.csv and {len(res.rows)} run directories under {out}/cases/")
    return 3 if res.failed else 0


def _plot(args: argparse.Namespace) -> int:
    from ..sweep.plot import plot_table

    path, slopes = plot_table(args.sweep_dir, args.x, args.y, args.hue, args.logx, args.logy, args.output,
                              report=print)
    for label, k in slopes.items():
        print(f"{label}: fitted slope d log({args.y}) / d log({args.x}) = {k:.4g}")
    print(f"wrote {path}")
    return 0
