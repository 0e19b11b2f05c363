"""The Python API: a :class:`Simulation` of one body, built in code or from a scene.

A study is a few lines::

    from ductile.scene import build_simulation
    sim = build_simulation("vibrating_bar")          # built-in name or a .toml path
    sim.run()                                         # or sim.step(100)
    sim.state.x, sim.state.v, sim.energy()            # arrays and energies back

or in code::

    from ductile import preset
    from ductile.simulation import Simulation
    from ductile.io import read_mesh
    from ductile.loads import Fixed, PrescribedVelocity, Group
    sim = Simulation(read_mesh("meshes/bar.msh"), preset("demo_brittle"),
                     conditions=[Fixed(Group("xmin")),
                                 PrescribedVelocity(Group("xmax"), value=(0.1, 0, 0))])
    sim.run(duration=0.05, frames=5)

A simulation composes a few parts: the kinematic conditions
(:class:`ductile.constraints.Constraints`), the time step and its history
(:class:`ductile.stepcontrol.StepControl`), and the step system the
integrators take (:class:`ductile.system.BodySystem`: the force function,
masses and constraint application). Each step (a step function of
:data:`ductile.integrate.STEPPERS`, called with the system and the state)
evaluates the element forces once (only with the physics switched on), adds
loads and contact, checks that nothing is NaN and no element is inverted
(:class:`SimulationError` names step, time and element), lets the fracture
model split the mesh (when on), and advances; the simulation books the
step's energies, keeps the run's schedule and frames, and saves and
restores it all (:mod:`ductile.checkpoint`).

Energy bookkeeping (:meth:`Simulation.energy`): kinetic, elastic, the
dissipated energy of viscosity, plasticity and mass damping, the work of
external loads, of contact and of kinematic constraints (reactions), and the
kinetic-energy change caused by fracture (lumped masses change when the mesh
is split). ``balance`` is ``KE + W + dissipated - work - fracture - E0`` and
stays near zero (an O(dt) quadrature error of the bookkeeping, not a
conservation law of the scheme).

Hooks: callables in ``sim.hooks`` are called as ``hook(sim, kind, info)``
with ``kind`` one of ``"step"``, ``"frame"``, ``"fracture"``, ``"dt"``.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any, Callable, Sequence

import numpy as np

from .errors import InputError, SimulationError, StepTooLargeWarning
from .energy import ENERGY_TERMS, EnergyLedger
from .checkpoint import RunPlan
from .constraints import Constraints, attach_conditions
from .contact import HalfSpace, Sphere
from .integrate import STEPPERS, Forces
from .loads import BodyForce, Condition, Gravity, Traction
from .material import Material
from .mesh import TetMesh
from .backends import check_backend, default_backend
from .params import FractureParams, PhysicsParams, TimeParams
from .physics import ElementState
from .runloop import FrameLoop
from .state import State
from .stepcontrol import StepControl
from .system import BodySystem

__all__ = ["Simulation", "SimulationError", "StepTooLargeWarning", "ENERGY_TERMS"]


def _part(part: str, name: str, doc: str) -> property:
    """An attribute of the simulation that is attribute ``name`` of its part ``part`` (read and set)."""
    return property(lambda self: getattr(getattr(self, part), name),
                    lambda self, value: setattr(getattr(self, part), name, value), doc=doc)


# Simulation is about 285 lines, over the ~250 rule: some 80 of them are the docstrings of its public
# constructor and run() and 22 the one-line attributes of its parts; the logic lives in the parts.
class Simulation:
    """One deformable body, its conditions, obstacles and time stepping.

    The defaults and ranges of the physics switches and time parameters are
    those of :class:`ductile.params.PhysicsParams` and
    :class:`ductile.params.TimeParams` (the scene's ``[physics]`` and
    ``[time]`` tables); a bad value raises :class:`ductile.errors.ParamError`.

    Parameters
    ----------
    mesh : TetMesh
    material : Material
    conditions : sequence of loads.Condition
        Fixed / prescribed-velocity / prescribed-displacement sets, initial
        velocities and tractions.
    obstacles : sequence of contact.HalfSpace or contact.Sphere
    body_forces : sequence of loads.BodyForce
    gravity : 3-vector or None
    damping : float
        Mass-proportional damping ``alpha`` [1/s].
    viscosity, plasticity : bool or None
        Physics switches (None: on when the material has it).
    contact : bool
        Compute obstacle contact (off: obstacles are ignored).
    fracture : FractureParams, dict or None
        Fracture parameters (:class:`ductile.params.FractureParams`, or a
        dict of its fields); None or ``enabled`` false is off.
    integrator : {"euler", "verlet"}
    dt : float or None
        Time step; None uses the stable bound (re-evaluated when the mesh
        changes and at every frame). A larger user step warns.
    safety : float
        Courant factor of the stable bound.
    duration : float
        Default simulated time of :meth:`run` [s].
    frames : int
        Default number of output frames of :meth:`run` (plus the initial one).
    name : str
    scene : dict, optional
        The scene this was built from (recorded in outputs).
    backend : {"numpy", "numba"}, optional
        Default: :func:`ductile.physics.default_backend`. Force evaluation: the numpy reference path or the compiled path of
        :mod:`ductile.backends.numba_driver` (needs the ``[fast]`` extra; same results to
        rounding).
    """

    def __init__(self, mesh: TetMesh, material: Material, *, conditions: Sequence[Condition] = (),
                 obstacles: Sequence[HalfSpace | Sphere] = (), body_forces: Sequence[BodyForce] = (),
                 gravity: Sequence[float] | None = PhysicsParams.gravity,
                 damping: float = PhysicsParams.damping, viscosity: bool | None = PhysicsParams.viscosity,
                 plasticity: bool | None = PhysicsParams.plasticity, contact: bool = PhysicsParams.contact,
                 fracture: FractureParams | dict | None = None, integrator: str = TimeParams.integrator,
                 dt: float | None = TimeParams.dt, safety: float = TimeParams.safety,
                 duration: float = TimeParams.duration, frames: int = TimeParams.frames,
                 name: str = "custom", scene: dict | None = None,
                 backend: str | None = PhysicsParams.backend) -> None:
        self.time = TimeParams(duration=duration, dt=dt, safety=safety, integrator=integrator, frames=frames)
        PhysicsParams(gravity=gravity, damping=damping)  # the same checks as a scene's [physics]
        if isinstance(fracture, FractureParams):
            fracture = fracture.as_dict()
        self.backend = check_backend(backend or default_backend())
        self.name = name
        self.scene = scene
        self.integrator, self.duration, self.frames = self.time.integrator, self.time.duration, self.time.frames
        viscous = material.viscous if viscosity is None else bool(viscosity and material.viscous)
        plastic = material.plastic if plasticity is None else bool(plasticity)
        self.contact = bool(contact) and len(obstacles) > 0
        # 'enabled' is the switch, not a FractureModel parameter (which refuses unknown keys)
        self.fracture_params = ({k: v for k, v in fracture.items() if k != "enabled"}
                                if fracture and fracture.get("enabled", True) else None)
        state = State(mesh, material.density)
        self.conditions = list(conditions)
        self.tractions = [c for c in self.conditions if isinstance(c, Traction)]
        self.loads: list = list(body_forces) + self.tractions
        if gravity is not None:
            self.loads.append(Gravity(gravity))
        attach_conditions(self.conditions, state)
        self.hooks: list[Callable[["Simulation", str, dict], Any]] = []
        self.history: list[dict] = []
        warned = _switch_warnings(material, viscosity, plasticity, self.fracture_params)
        self.ledger = EnergyLedger(cohesive=bool((self.fracture_params or {}).get("cohesive", False)))
        #: the time step in use, the bound and their history (:class:`ductile.stepcontrol.StepControl`)
        self.control = StepControl(self.time.dt, self.time.safety, warned, self.notify)
        #: the forces, masses and constraints the integrators take (:class:`ductile.system.BodySystem`)
        self.system = BodySystem(state, material, self.backend, viscosity=viscous, plasticity=plastic,
                                 damping=float(damping), loads=self.loads,
                                 obstacles=list(obstacles) if self.contact else [],
                                 model=_fracture_model(state, material, self.fracture_params), ledger=self.ledger,
                                 constraints=Constraints(self.conditions), control=self.control,
                                 notify=self.notify)
        self.wall_time = 0.0  # [s] in run(), over every leg of a resumed run (up to its last checkpoint)
        self._leg_start: float | None = None
        self.plan: RunPlan | None = None
        self.refresh()
        self.h = self.dt
        f = self.system.observe()
        self.system.check(f.es, self.state.t)  # type: ignore[arg-type]
        self.ledger.E0 = self.state.kinetic_energy() + f.elastic_energy + _stored(f)

    # ---- the parts' state, as attributes of the simulation (read and set) ---------------------------
    material = _part("system", "material", "The :class:`~ductile.material.Material` (replacing it takes effect "
                     "at the next evaluation).")
    damping = _part("system", "damping", "Mass-proportional damping ``alpha`` [1/s].")
    viscosity = _part("system", "viscosity", "Whether the viscous stress is computed.")
    plasticity = _part("system", "plasticity", "Whether the plastic strain is updated.")
    state = _part("system", "state", "The body's :class:`~ductile.state.State` (a restore replaces it).")
    model = _part("system", "model", "The fracture model (:class:`ductile.fracture.model.FractureModel`) or None.")
    cohesive = _part("system", "cohesive", "The cohesive crack faces (docs/method.md §18) or None.")
    obstacles = _part("system", "obstacles", "The obstacles in contact (empty with contact off).")
    events = _part("system", "events", "The fracture events so far (dicts).")
    max_penetration = _part("system", "max_penetration", "Deepest obstacle penetration of the last step [m].")
    inv_mass = _part("system", "inv_mass", "Inverse lumped masses (n,).")
    area = _part("system", "area", "Boundary-face area vectors (contact on; else None).")
    cached_forces = _part("system", "cached", "The end-of-step forces velocity Verlet reuses, or None.")
    dt = _part("control", "dt", "The time step in use [s].")
    h = _part("control", "h", "The step being taken [s] (a frame's sub-step).")
    stable_dt = _part("control", "stable_dt", "The last stable bound [s].")
    bounds = _part("control", "bounds", "The terms of the last stable bound.")
    user_dt = _part("control", "user_dt", "The user's step [s], None for the stable bound.")
    safety = _part("control", "safety", "The Courant factor of the bound.")
    dt_history = _part("control", "history", "One record per change of the step.")
    warnings = _part("control", "warnings", "Warnings of this simulation (switches, a too-large step).")

    @property
    def kinematic(self) -> list:
        """The kinematic conditions (:class:`ductile.constraints.Constraints`)."""
        return self.system.constraints.kinematic

    # ---- derived, mesh-dependent data -------------------------------------------
    def refresh(self, reason: str = "start") -> None:
        """Re-derive everything that depends on the mesh (masses, areas, constraints, the step): after the
        state or the fracture model was replaced (:func:`ductile.checkpoint.restore` calls it)."""
        self.system.refresh(reason)

    def update_dt(self, reason: str = "frame") -> float:
        """Re-evaluate the stable bound and choose the step (returns it)."""
        return self.system.update_dt(reason)

    def notify(self, kind: str, info: dict) -> None:
        """Call every hook as ``hook(sim, kind, info)`` (``kind``: ``"step"``, ``"frame"``, ``"fracture"``, ``"dt"``)."""
        for h in self.hooks:
            h(self, kind, info)

    # ---- forces ---------------------------------------------------------------------
    def evaluate(self, *, plastic_update: bool = False, split: bool | None = None) -> ElementState:
        """Element evaluation at the current state (no side effects); ``split`` as in
        :meth:`ductile.system.BodySystem.evaluate` (by default when the fracture model reads it)."""
        return self.system.evaluate(plastic_update, split)

    def check_state(self, es: ElementState | None = None) -> None:
        """Check the current state as every step is checked: finite positions and velocities,
        finite deformation gradients and forces, no inverted element (raises :class:`SimulationError`)."""
        self.system.check_state(es)

    def energy_row(self, f: Forces) -> dict:
        """The energy-history row of the current state from its evaluation ``f`` (:meth:`energy`'s terms)."""
        coh = (f.cohesive.elastic, f.cohesive.contact) if f.cohesive is not None else (0.0, 0.0)
        return self.ledger.row(self.state.step, self.state.t, self.state.kinetic_energy(), f.elastic_energy, coh,
                               self.system.remesh_change())

    def energy(self) -> dict:
        """Energy terms at the current state [J] (see :data:`ENERGY_TERMS`)."""
        return self.energy_row(self.system.observe())

    # ---- stepping -----------------------------------------------------------------------
    def step(self, n: int = 1, dt: float | None = None, record_every: int = 0) -> None:
        """Advance ``n`` steps (of ``dt``, default the current step)."""
        for _ in range(n):
            self._one_step(self.dt if dt is None else dt, record=record_every > 0 and
                           self.state.step % record_every == 0)

    def _one_step(self, dt: float, record: bool = False) -> None:
        self.h = dt
        s = self.state
        t = s.t
        self.system.constraints.begin_step(s, t)
        r = STEPPERS[self.integrator](self.system, s, t, dt)
        self.h = r.dt
        if record and not r.record_after:  # the step's start, before the state moves on
            self.history.append(self.energy_row(r.forces))
        for ob, p in zip(self.obstacles, r.impulses):
            ob.impulse = ob.impulse + p
        c = self.system.constraints
        self.ledger.book(r, s.mass, c.mask if c.acting else None, self.damping, self.contact)
        s.x, s.v = r.x, r.v
        s.t = t + r.dt
        s.step += 1
        if r.record_after and record:
            self.history.append(self.energy_row(r.forces))
        if self.hooks:
            self.notify("step", {"step": s.step, "t": s.t})

    # ---- runs ----------------------------------------------------------------------------
    def run(self, duration: float | None = None, frames: int | None = None, writer=None,
            progress: bool = False, record_every: int | None = None, plan: "RunPlan | None" = None,
            between_steps: Callable[["Simulation", "RunPlan"], Any] | None = None) -> "Simulation":
        """Simulate ``duration`` seconds with ``frames`` output frames.

        Frames land exactly at ``k duration / frames``: each frame interval
        is split into equal sub-steps no longer than the current step.

        Parameters
        ----------
        duration : float, optional
            Default: the scene's duration.
        frames : int, optional
            Default: the scene's frame count.
        writer : ductile.output.rundir.RunDirectory, optional
            Receives every frame (``writer.frame(sim)``).
        progress : bool
            Show a tqdm progress bar (steps/s and simulated time) on stderr; when
            stderr is not a terminal, a plain line every tenth of the run or 30 s
            (:func:`ductile.progress.progress_bar`).
        record_every : int, optional
            Energy history sampling in steps (default: about 400 rows per run).
        plan : RunPlan, optional
            Continue this schedule (from :func:`ductile.checkpoint.restore`)
            instead of starting one; frame 0 is then not written again.
        between_steps : callable, optional
            ``between_steps(sim, plan)`` after every step and frame, where the
            schedule can be saved and the run resumed identically (checkpoints,
            interruption); it may raise to stop the run.
        """
        fresh = plan is None
        if plan is None:
            run = TimeParams(duration=self.duration if duration is None else duration,
                             frames=self.frames if frames is None else frames)
            est = max(1, int(math.ceil(run.duration / self.dt)))
            plan = RunPlan(self.state.t, run.duration, run.frames, record_every or max(1, est // 400))
        self.plan = plan
        loop = FrameLoop(self, plan, writer, progress)
        wall0 = self._leg_start = time.perf_counter()
        try:
            loop.go(fresh, between_steps)
        finally:
            self.wall_time += time.perf_counter() - wall0
            self._leg_start = None
            loop.close()
        return self

    def elapsed_wall_time(self) -> float:
        """Wall time [s] spent in :meth:`run` so far, the leg under way included (checkpoints save it)."""
        start = getattr(self, "_leg_start", None)
        return self.wall_time + (time.perf_counter() - start if start is not None else 0.0)

    # ---- saving and continuing ---------------------------------------------------------------
    def save(self, path) -> None:
        """Write the state and the bookkeeping to ``.npz`` (``state.npz`` of a run; :mod:`ductile.checkpoint`)."""
        from .checkpoint import save

        save(self, path)

    def restore(self, path) -> "Simulation":
        """Continue from a saved ``state.npz`` of the same scene (:func:`ductile.checkpoint.restore`)."""
        from .checkpoint import restore

        restore(self, path)
        return self

    # ---- convenience -------------------------------------------------------------------------
    def impulses(self) -> dict[str, list[float]]:
        """Impulse each obstacle delivered to the body so far [N s]."""
        return {ob.name: np.asarray(ob.impulse).tolist() for ob in self.obstacles}

    def energy_arrays(self) -> dict[str, np.ndarray]:
        """The energy history as arrays (``t``, ``step`` and every term)."""
        keys = ("t", "step") + self.ledger.terms
        return {k: np.array([r[k] for r in self.history]) for k in keys}

    def parameters(self) -> dict:
        """The parameters actually used (for ``summary.json``)."""
        return {
            "integrator": self.integrator, "backend": self.backend, "dt": self.dt, "dt_user": self.user_dt, "stable_dt": self.stable_dt,
            "safety": self.safety, "bounds": self.bounds, "damping": self.damping,
            "physics": {"viscosity": self.viscosity, "plasticity": self.plasticity, "contact": self.contact,
                        "fracture": self.fracture_params is not None,
                        "gravity": any(isinstance(ld, Gravity) for ld in self.loads)},
            "fracture": self.fracture_params, "material": self.material.to_json(),
            "obstacles": [ob.describe(self.state.t) for ob in self.obstacles],
            "mesh": {"nodes": self.state.n_nodes, "elements": self.state.n_elements},
        }


def _stored(f: Forces) -> float:
    """The stored cohesive and contact energy of an evaluation [J] (0 without cohesive faces)."""
    return 0.0 if f.cohesive is None else f.cohesive.elastic + f.cohesive.contact


def _switch_warnings(material: Material, viscosity: bool | None, plasticity: bool | None,
                     fracture_params: dict | None) -> list[str]:
    """Warn about physics switches that do nothing (a scene refuses these); returns the warnings."""
    out: list[str] = []
    switches = PhysicsParams(viscosity=viscosity, plasticity=plasticity, fracture=fracture_params is not None)
    criterion = (fracture_params or {}).get("criterion", "force")
    for key, reason in switches.switches_that_do_nothing(material, criterion):
        out.append(f"physics switch '{key}' {reason}")
        warnings.warn(out[-1], stacklevel=3)
    return out


def _fracture_model(state: State, material: Material, fracture_params: dict | None) -> Any:
    """The fracture model of ``fracture_params`` on ``state`` (None when fracture is off)."""
    if fracture_params is None:
        return None
    try:
        from .fracture import model as fracture_model
    except ImportError:
        raise InputError("fracture is not available in this build (ductile.fracture.model is missing)") from None
    return fracture_model.FractureModel(state, material, dict(fracture_params))
