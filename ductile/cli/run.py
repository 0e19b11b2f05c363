"""``ductile run`` (simulate a scene into a run directory) and ``ductile scenes``."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path

from ..errors import CommandError
from ..scene import DEFAULT_SCENE

#: Default of ``ductile run --max-steps``: at the ~1000 steps/s of a
#: thousand-element mesh this is about half an hour; the built-in scenes plan
#: at most a few ten thousand steps.
DEFAULT_MAX_STEPS = 2_000_000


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
                             before_run=lambda s_, d: plan_run(s_, d, args.max_steps, quiet=args.quiet), **over)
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


def plan_run(sim, duration: float, max_steps: int, quiet: bool = False) -> dict:
    """Print the planned number of steps and a wall-time estimate; refuse runs over ``max_steps``.

    The plan is ``ceil(duration / dt)`` steps of the initial step (fracture
    may lower the step later, so it is a lower bound for fracture runs); the
    stepping time is that many times the measured cost of one step (see
    :func:`_step_cost`); writing frames comes on top.

    Parameters
    ----------
    sim : ductile.simulation.Simulation
        Built, not yet run.
    duration : float
        Simulated time to run [s].
    max_steps : int
        Refuse above this many steps (``0``: no limit).
    quiet : bool
        Do not print the plan.

    Returns
    -------
    dict
        ``steps``, ``dt``, ``limiting`` and ``wall_time_estimate`` [s].

    Raises
    ------
    CommandError
        More than ``max_steps`` steps (the message names the bound that made
        the step small and its inputs), or fracture with zero toughness
        (every tensile node cracks at every step: no step count can be planned).
    """
    if max_steps < 0:
        raise CommandError(f"--max-steps must be >= 0 (0: no limit), got {max_steps}")
    if not (math.isfinite(duration) and duration > 0):
        raise CommandError(f"the duration must be a positive number of seconds, got {duration}")
    m = sim.material
    if max_steps and sim.model is not None and m.toughness == 0:
        raise CommandError("fracture with toughness 0: every node under any tension cracks at every step, so "
                           "the element count grows and the stable step shrinks without bound; give a positive "
                           "toughness (or --max-steps 0 to run anyway)")
    steps = max(1, math.ceil(duration / sim.dt * (1 - 1e-12)))
    wall = steps * _step_cost(sim)
    info = {"steps": steps, "dt": sim.dt, "limiting": _why_small(sim), "wall_time_estimate": wall}
    if max_steps and steps > max_steps:
        raise CommandError(f"the run needs {steps:.3g} steps of {sim.dt:.3g} s for {duration:.4g} s "
                           f"(estimated stepping time {_duration(wall)}), over --max-steps {max_steps}: "
                           f"the step is set by {info['limiting']}")
    if not quiet:
        print(f"{sim.name}: planned {steps} steps of {sim.dt:.3g} s, estimated stepping time {_duration(wall)}"
              + (" (more if fracture refines the mesh)" if sim.model is not None else ""), file=sys.stderr)
    return info


def _step_cost(sim, trial_steps: int = 5) -> float:
    """Wall time of one step [s]: the median of a few trial steps taken on a copy of ``sim``.

    The simulation itself is not advanced. When a trial step fails (the run
    would fail at once, which the run itself reports), the cost of one
    element evaluation stands in.
    """
    import copy
    import time

    from ..errors import DuctileError

    times: list[float] = []
    try:
        trial = copy.deepcopy(sim)
        trial.hooks = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for _ in range(trial_steps):
                t0 = time.perf_counter()
                trial.step(1, record_every=1)
                times.append(time.perf_counter() - t0)
    except (DuctileError, ValueError, FloatingPointError):
        t0 = time.perf_counter()
        sim.evaluate(split=sim.model is not None)
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def _why_small(sim) -> str:
    """The bound that set the step, with the inputs it came from (one phrase)."""
    m, b = sim.material, getattr(sim, "bounds", None) or {}
    if sim.user_dt is not None:
        return f"the given time step {sim.user_dt:.3g} s"
    kind = b.get("limiting", "element")
    if kind == "contact":
        k = max((ob.stiffness for ob in sim.obstacles), default=float("nan"))
        return f"the contact bound (penalty stiffness {k:.3g} Pa/m of the stiffest obstacle)"
    g, e = b.get("g"), b.get("limiting_element", -1)
    where = "the mesh"
    viscous = False
    if isinstance(g, float) and g > 0:
        where = f"element {e} (gradient measure {g:.3g} 1/m^2, size about {1 / math.sqrt(g):.3g} m)"
        # docs/method.md §10.5: the viscous term limits when its rate nu g exceeds the elastic
        # frequency c sqrt(g) of the same element
        nu = (m.phi + 2 * m.psi) / m.density if (sim.viscosity and m.viscous) else 0.0
        viscous = nu * g > m.wave_speed * math.sqrt(g)
    if viscous:
        return (f"the viscous bound (density {m.density:.3g} kg/m^3, phi {m.phi:.3g} Pa s, psi {m.psi:.3g} Pa s, "
                f"{where})")
    return (f"the elastic (CFL) bound: wave speed {m.wave_speed:.3g} m/s from lambda + 2 mu = "
            f"{m.lam + 2 * m.mu:.3g} Pa and density {m.density:.3g} kg/m^3, {where}")


def _duration(seconds: float) -> str:
    """A wall time in the largest fitting unit (s, min, h, days, years)."""
    for unit, size in (("years", 3.15576e7), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def _scenes(args: argparse.Namespace) -> int:
    from ..scene import builtin_scenes

    sc = builtin_scenes()
    w = max(map(len, sc)) if sc else 0
    for name, desc in sc.items():
        mark = " (default)" if name == DEFAULT_SCENE else ""
        print(f"{name:<{w}}  {desc}{mark}")
    return 0
