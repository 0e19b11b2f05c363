"""``ductile run`` (simulate a scene into a run directory) and ``ductile scenes``."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from ..errors import CommandError
from ..plan import DEFAULT_MAX_STEPS, plan_run
from ..scene import DEFAULT_SCENE

__all__ = ["DEFAULT_MAX_STEPS", "plan_run", "register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``run`` and ``scenes`` subcommands."""
    p = sub.add_parser("run", help="simulate a scene and write a run directory",
                       description="Simulate a scene file or a built-in scene (see `ductile scenes`) and write "
                                   "VTU frames, run.pvd, state.npz, summary.json, energy.png and pictures. "
                                   "Ctrl-C (SIGINT) or SIGTERM ends the run cleanly with a checkpoint; "
                                   "`ductile run --resume RUN_DIR` continues it.")
    p.add_argument("scene", nargs="?", default=DEFAULT_SCENE,
                   help=f"built-in scene name or .toml file (default: {DEFAULT_SCENE})")
    p.add_argument("-o", "--output", metavar="RUN_DIR", help="run directory (default: runs/<scene name>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, print only the run directory "
                                                        "(and warnings)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing run directory (only the files a run wrote are removed)")
    p.add_argument("--resume", metavar="RUN_DIR",
                   help="continue an interrupted or killed run from its last checkpoint (no scene argument)")
    p.add_argument("--force", action="store_true",
                   help="run a --dt / scene dt far above the stable bound (refused otherwise)")
    p.add_argument("--duration", type=float, help="simulated time [s] (default: the scene's)")
    p.add_argument("--frames", type=int, help="number of output frames (default: the scene's)")
    p.add_argument("--dt", type=float, help="time step [s] (default: the scene's, usually the stable bound)")
    p.add_argument("--integrator", choices=("euler", "verlet"), help="time integrator (default: the scene's)")
    p.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse a run planned at more than N time steps, naming the bound that made the step "
                        f"small (default: {DEFAULT_MAX_STEPS:,}; 0: no limit)")
    p.add_argument("--backend", choices=("numpy", "numba"),
                   help="force evaluation (default: the scene's, else numpy; numba needs the [fast] extra)")
    p.set_defaults(func=_run)
    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=_scenes)


def _start(args: argparse.Namespace) -> tuple[object, dict, Path]:
    from ..errors import CommandError
    from ..output.rundir import resume_run, run_scene
    from ..scene import load_scene

    if args.resume is not None:
        if not args.resume.strip():
            raise CommandError("--resume needs the run directory to continue (got an empty path): "
                               "give the folder `ductile run` wrote, e.g. --resume runs/bar_break")
        given = [o for o, v in (("a scene", args.scene != DEFAULT_SCENE), ("-o", args.output),
                                ("--overwrite", args.overwrite), ("--dt", args.dt is not None),
                                ("--integrator", args.integrator), ("--duration", args.duration is not None),
                                ("--frames", args.frames is not None)) if v]
        if given:
            raise CommandError(f"--resume continues the run as it was started: {given[0]} cannot be given with it")
        sim, summary = resume_run(args.resume, progress=not args.quiet, backend=args.backend)
        return sim, summary, Path(args.resume)
    sc = load_scene(args.scene)
    out = Path(args.output) if args.output else Path("runs") / sc.name
    over = {}
    if args.dt is not None:
        over["dt"] = args.dt
    if args.integrator:
        over["integrator"] = args.integrator
    if args.backend:
        over["backend"] = args.backend
    sim, summary = run_scene(sc, out, overwrite=args.overwrite, progress=not args.quiet, force=args.force,
                             duration=args.duration, frames=args.frames,
                             before_run=lambda s_, d: plan_run(s_, d, args.max_steps, quiet=args.quiet,
                                                               frames=args.frames), **over)
    return sim, summary, out


def _target(args: argparse.Namespace) -> Path | None:
    """The run directory the arguments name (None when it comes from a scene that failed to load)."""
    if args.resume is not None or args.output:
        return Path(args.resume if args.resume is not None else args.output)
    try:
        from ..scene import load_scene

        return Path("runs") / load_scene(args.scene).name
    except (ValueError, OSError):
        return None


def _run(args: argparse.Namespace) -> int:
    from ..errors import RunInterrupted
    from ..simulation import SimulationError, StepTooLargeWarning

    out = Path(args.resume or args.output or "runs")
    with warnings.catch_warnings():
        # a step above the stable bound is said even with --quiet
        warnings.simplefilter("always", StepTooLargeWarning)
        warnings.showwarning = lambda msg, *a, **k: print(f"ductile run: warning: {msg}", file=sys.stderr)
        try:
            sim, summary, out = _start(args)
        except SimulationError as e:
            where = _target(args)
            print(f"ductile run: error: {e}" + (f" (partial outputs in {where})" if where and where.exists() else ""),
                  file=sys.stderr)
            return 3
        except RunInterrupted as e:  # a stop request before the first step: nothing was written
            where = _target(args)
            print(f"ductile run: {e} before the run started; "
                  + (f"{where} is as it was" if args.resume is not None else "nothing was written"), file=sys.stderr)
            return 128 + e.signum
        except OSError as e:
            raise _disk_error(e, _target(args)) from None
        except KeyboardInterrupt:  # before the run's own handling (reading, meshing) or a second Ctrl-C
            where = _target(args)
            print("ductile run: interrupted" + (f"; the last checkpoint in {where} can be resumed"
                                                if where and (where / "checkpoint.npz").is_file() else ""),
                  file=sys.stderr)
            return 130
    if summary["status"] == "interrupted":
        print(f"ductile run: {summary['error']} at t = {summary['simulated_time']:.4g} s (step {summary['steps']}); "
              f"outputs so far and a checkpoint in {out}; continue with `ductile run --resume {out}`",
              file=sys.stderr)
        return 128 + int(summary.get("signal", 2))
    if args.quiet:
        print(out)
    else:
        _report(sim, summary, out)
    return 0


def _disk_error(e: OSError, where: Path | None) -> Exception:
    """A full disk (or quota) said as such: the file, and that ``--resume`` continues after freeing space."""
    import errno

    if e.errno not in (errno.ENOSPC, errno.EDQUOT):
        return e
    resumable = where is not None and (where / "checkpoint.npz").is_file()
    return CommandError(f"{e.filename or where}: no space left on the device ({e.strerror})"
                        + (f"; the last checkpoint is kept: free some space, then `ductile run --resume {where}`"
                           if resumable else "; free some space and run again"))


def _report(sim, summary: dict, out: Path) -> None:
    e0, e1 = summary["energies"]["initial"], summary["energies"]["final"]
    how = (f"{sim.bounds['limiting']} bound" if sim.user_dt is None
           else f"given; stable bound {sim.stable_dt:.3g} s")
    print(f"{sim.name}: {summary['steps']} steps of {summary['dt']:.3g} s ({how}), "
          f"t = {summary['simulated_time']:.4g} s, wall {summary['wall_time']:.1f} s "
          f"({summary['steps_per_second'] or 0:.0f} steps/s), {sim.state.n_elements} elements, "
          f"{sum(1 for e in summary['events'] if e.get('status') == 'split')} fracture events")
    print(f"energy [J]: kinetic {e1['kinetic']:.4g}, elastic {e1['elastic']:.4g}, "
          f"balance {e1['balance']:.3g} (initial total {e0['kinetic'] + e0['elastic']:.4g})")
    files = sorted(p.name for p in Path(out).iterdir() if p.is_file() and not p.name.startswith("."))
    print(f"wrote {out}/ ({summary['frames']} VTU frames under frames/, {', '.join(files)})")


def _scenes(args: argparse.Namespace) -> int:
    from ..scene import builtin_scenes

    sc = builtin_scenes()
    w = max(map(len, sc)) if sc else 0
    for name, desc in sc.items():
        mark = " (default)" if name == DEFAULT_SCENE else ""
        print(f"{name:<{w}}  {desc}{mark}")
    return 0
