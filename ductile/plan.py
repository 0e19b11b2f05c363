"""Planning a run before it starts: the step count, a wall-time estimate and the refusals.

``ductile run`` and ``ductile sweep`` (for every case, before any case
runs) call :func:`plan_run` with the built simulation; a run planned at
more than ``max_steps`` steps, or one that cannot be planned (fracture with
zero toughness), is refused with a message naming the bound that made the
step small.

The plan counts the frames: each of the ``frames`` frame intervals is split
into whole sub-steps no longer than the step (``Simulation.run``), so a run
takes ``frames * ceil(duration / frames / dt)`` steps, at least one per
frame however short the interval.
"""

from __future__ import annotations

import math
import sys
import warnings

from .errors import CommandError

__all__ = ["DEFAULT_MAX_STEPS", "plan_run", "planned_steps", "format_duration"]

#: Default of ``--max-steps``: at the ~1000 steps/s of a thousand-element mesh
#: this is about half an hour; the built-in scenes plan at most a few ten
#: thousand steps.
DEFAULT_MAX_STEPS = 2_000_000


def planned_steps(duration: float, dt: float, frames: int) -> int:
    """Steps of a run of ``duration`` seconds at step ``dt`` with ``frames`` frames.

    The same sub-step rule as ``Simulation.run`` (``ceil`` with the same
    1e-12 slack), frame interval by frame interval: ``frames`` times the
    sub-steps of one interval, at least one each.

    Parameters
    ----------
    duration : float
        Simulated time [s], positive.
    dt : float
        Step [s], positive.
    frames : int
        Output frames after the initial one, at least 1.

    Returns
    -------
    int
    """
    per_frame = max(1, math.ceil(duration / frames / dt * (1 - 1e-12)))
    return int(frames) * per_frame


def plan_run(sim, duration: float, max_steps: int, quiet: bool = False, frames: int | None = None) -> dict:
    """Print the planned number of steps and a wall-time estimate; refuse runs over ``max_steps``.

    The plan is :func:`planned_steps` of the initial step with the run's
    frames (fracture may lower the step later, so it is a lower bound for
    fracture runs); the stepping time is that many times the measured cost
    of one step (see :func:`_step_cost`); writing frames comes on top.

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
    frames : int, optional
        Output frames of the run (default: the simulation's ``frames``).

    Returns
    -------
    dict
        ``steps``, ``frames``, ``dt``, ``limiting`` and ``wall_time_estimate`` [s].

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
    frames = int(sim.frames if frames is None else frames)
    steps = planned_steps(duration, sim.dt, frames)
    by_step = max(1, math.ceil(duration / sim.dt * (1 - 1e-12)))
    if max_steps and by_step <= max_steps < steps:  # the frames, not the step, make it long
        raise CommandError(f"the run needs {steps:.3g} steps: {frames} frames of at least one step each "
                           f"(the step {sim.dt:.3g} s alone needs {by_step:.3g} for {duration:.4g} s), over "
                           f"--max-steps {max_steps}: give fewer frames (time.frames or --frames)")
    wall = steps * _step_cost(sim)
    info = {"steps": steps, "frames": frames, "dt": sim.dt, "limiting": _why_small(sim), "wall_time_estimate": wall}
    if max_steps and steps > max_steps:
        raise CommandError(f"the run needs {steps:.3g} steps of {sim.dt:.3g} s for {duration:.4g} s "
                           f"(estimated stepping time {format_duration(wall)}), over --max-steps {max_steps}: "
                           f"the step is set by {info['limiting']}")
    if not quiet:
        print(f"{sim.name}: planned {steps} steps of {sim.dt:.3g} s in {frames} frames, estimated stepping time "
              f"{format_duration(wall)}" + (" (more if fracture refines the mesh)" if sim.model is not None else ""),
              file=sys.stderr)
    return info


def _step_cost(sim, trial_steps: int = 5) -> float:
    """Wall time of one step [s]: the median of a few trial steps taken on a copy of ``sim``.

    The simulation itself is not advanced. When a trial step fails (the run
    would fail at once, which the run itself reports), the cost of one
    element evaluation stands in.
    """
    import copy
    import time

    from .errors import DuctileError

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
        sim.evaluate()  # with the split where the fracture model reads it, as a step does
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


def format_duration(seconds: float) -> str:
    """A wall time in the largest fitting unit (s, min, h, days, years)."""
    for unit, size in (("years", 3.15576e7), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


