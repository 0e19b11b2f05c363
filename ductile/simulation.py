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

Each step (a step function of :data:`ductile.integrate.STEPPERS`) evaluates the element forces once (:func:`ductile.physics.evaluate`,
only with the physics switched on), adds loads and contact, checks that
nothing is NaN and no element is inverted (:class:`SimulationError` names
step, time and element), lets the fracture model split the mesh (when on),
and advances with the chosen integrator (:mod:`ductile.integrate`).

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

from .errors import ConditionConflictError, InputError, NonFiniteError, SimulationError, StepTooLargeWarning
from . import element as el
from .contact import HalfSpace, Sphere, area_vectors, contact_forces, contact_time_step
from . import energy as en
from .energy import ENERGY_TERMS, EnergyLedger
from .checkpoint import RunPlan
from .integrate import STEPPERS, inversion_cause, stable_time_step
from .integrate import Forces as _Forces
from .loads import BodyForce, Condition, Fixed, Gravity, InitialVelocity, Traction
from .material import Material
from .mesh import TetMesh, boundary_faces
from .backends import check_backend, default_backend, get_backend
from .params import FractureParams, PhysicsParams, TimeParams
from .kernels.geometry import det3
from .physics import ElementState
from .state import State

__all__ = ["Simulation", "SimulationError", "StepTooLargeWarning", "ENERGY_TERMS"]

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
        self._backend = get_backend(self.backend)
        self.material = material
        self.name = name
        self.scene = scene
        self.integrator = self.time.integrator
        self.user_dt = self.time.dt
        self.safety = self.time.safety
        self.duration = self.time.duration
        self.frames = self.time.frames
        self.damping = float(damping)
        self.viscosity = material.viscous if viscosity is None else bool(viscosity and material.viscous)
        self.plasticity = material.plastic if plasticity is None else bool(plasticity)
        self.contact = bool(contact) and len(obstacles) > 0
        self.obstacles = list(obstacles) if self.contact else []
        # 'enabled' is the switch, not a FractureModel parameter (which refuses unknown keys)
        self.fracture_params = ({k: v for k, v in fracture.items() if k != "enabled"}
                                if fracture and fracture.get("enabled", True) else None)
        self.state = State(mesh, material.density)
        self.conditions = list(conditions)
        self.kinematic = [c for c in self.conditions if getattr(c, "kinematic", False)]
        self._step_kinematic = list(self.kinematic)
        self.tractions = [c for c in self.conditions if isinstance(c, Traction)]
        self.loads: list = list(body_forces) + self.tractions
        if gravity is not None:
            self.loads.append(Gravity(gravity))
        for i, c in enumerate(self.conditions):
            c.attach(self.state, f"bc{i}" + (f":{c.name}" if c.name else ""))
        _refuse_conflicts(self.conditions, self.state)
        for c in self.conditions:
            if isinstance(c, InitialVelocity):
                c.apply(self.state)
        self.hooks: list[Callable[["Simulation", str, dict], Any]] = []
        self.events: list[dict] = []
        self.history: list[dict] = []
        self.dt_history: list[dict] = []
        self.warnings: list[str] = []
        switches = PhysicsParams(viscosity=viscosity, plasticity=plasticity,
                                 fracture=self.fracture_params is not None)
        criterion = (self.fracture_params or {}).get("criterion", "force")
        for key, reason in switches.switches_that_do_nothing(material, criterion):  # the scene refuses these
            self.warnings.append(f"physics switch '{key}' {reason}")
            warnings.warn(self.warnings[-1], stacklevel=2)
        self.ledger = EnergyLedger(cohesive=bool((self.fracture_params or {}).get("cohesive", False)))
        self._cached: _Forces | None = None
        self._work: tuple[dict, dict] = ({}, {})
        self._mesh_key: tuple[int, int] | None = None
        self.model = None
        if self.fracture_params is not None:
            try:
                from .fracture import model as _fracture
            except ImportError:
                raise InputError("fracture is not available in this build (ductile.fracture.model is missing)") from None
            params = {k: v for k, v in self.fracture_params.items() if k != "enabled"}
            self.model = _fracture.FractureModel(self.state, material, params)
        #: the cohesive crack faces (docs/method.md §18), None unless ``[fracture] cohesive = true``
        self.cohesive = self.model.cohesive if self.model is not None else None
        self.wall_time = 0.0  # [s] in run(), over every leg of a resumed run (up to its last checkpoint)
        self._leg_start: float | None = None
        self.plan: RunPlan | None = None
        self.max_penetration = 0.0
        self._refresh()
        self.h = self.dt
        f = self._forces_no_side_effects()
        self._check(f.es, self.state.t)  # type: ignore[arg-type]
        self.ledger.E0 = self.state.kinetic_energy() + f.elastic_energy + _stored(f)

    # ---- derived, mesh-dependent data -------------------------------------------
    def _refresh(self, reason: str = "start") -> None:
        """Re-derive everything that depends on the mesh: masses, areas, dt."""
        s = self.state
        self._mesh_key = (s.n_nodes, s.n_elements)
        self._scatter = self._make_scatter()
        if np.any(s.mass <= 0):
            bad = np.flatnonzero(s.mass <= 0)
            raise SimulationError(f"node {int(bad[0])} has no mass ({bad.size} nodes)", None, s.step, s.t)
        self.inv_mass = 1.0 / s.mass
        if self.contact:
            self._bfaces = boundary_faces(s.tets)
            self.area = area_vectors(s.x, self._bfaces)
        else:
            self.area = None  # type: ignore[assignment]
        for c in self.kinematic:
            c.nodes(s)
        self._constraint_arrays()
        self.update_dt(reason)

    def _make_scatter(self):
        """The element-to-node sum of this mesh (built once per mesh)."""
        s = self.state
        return self._backend.node_sum(s.tets, s.n_nodes)

    def _constraint_arrays(self, t: float | None = None) -> None:
        n = self.state.n_nodes
        t = self.state.t if t is None else t
        self._cmask = np.zeros((n, 3), dtype=bool)
        self._cmask_key = (n, tuple(c.active(t) for c in self.kinematic))
        for c in self.kinematic:
            if c.active(t):
                self._cmask[np.ix_(c.nodes(self.state), np.flatnonzero(_comp(c)))] = True

    def _active_kinematic(self, t: float) -> list:
        """Kinematic conditions acting in the step that starts at ``t`` (``until`` releases)."""
        act = [c for c in self.kinematic if c.active(t)]
        if self._cmask_key != (self.state.n_nodes, tuple(c.active(t) for c in self.kinematic)):
            self._constraint_arrays(t)
        return act

    def update_dt(self, reason: str = "frame") -> float:
        """Re-evaluate the stable bound and choose the step (returns it)."""
        cdt = contact_time_step(self.obstacles, self.area, self.state.mass) if self.contact else math.inf
        s = self.state
        eps_p = s.plastic_strain if self.plasticity else None
        terms = self._backend.step_terms(s.x, s.tets, s.B, self.material, eps_p, viscosity=self.viscosity)
        springs = None
        if self.cohesive is not None and self.cohesive.n_points:  # the penalty springs' 2 K_i / m_i, §18.6
            springs = 2.0 * self.cohesive.node_stiffness(s.n_nodes) / s.mass
        bound, info = stable_time_step(None, self.material, B=s.B, tets=s.tets, vol=s.vol, plastic_strain=eps_p,
                                       viscosity=self.viscosity, contact_dt=cdt, safety=self.safety, terms=terms,
                                       node_omega2=springs)
        self.bounds = info
        self.stable_dt = bound
        if self.user_dt is not None:
            self.dt = self.user_dt
            if self.user_dt > bound and not getattr(self, "_warned", False):
                msg = (f"time step {self.user_dt:.3g} s exceeds the stable bound {bound:.3g} s "
                       f"({info['limiting']}, h_min = {info['h_min']:.3g} m) by a factor "
                       f"{self.user_dt / bound:.2f}")
                warnings.warn(msg, StepTooLargeWarning, stacklevel=3)
                self.warnings.append(msg)
                self._warned = True
        else:
            self.dt = bound
        rec = {"step": self.state.step, "t": self.state.t, "dt": self.dt, "reason": reason, **info}
        if not self.dt_history or self.dt_history[-1]["dt"] != self.dt:
            self.dt_history.append(rec)
            self._call("dt", rec)
        return self.dt

    def _call(self, kind: str, info: dict) -> None:
        for h in self.hooks:
            h(self, kind, info)

    # ---- forces ---------------------------------------------------------------------
    def evaluate(self, *, plastic_update: bool = False, split: bool | None = None) -> ElementState:
        """Element evaluation at the current state (no side effects)."""
        return self._evaluate(plastic_update, split)

    def _evaluate(self, plastic_update: bool = False, split: bool | None = None,
                  out: dict | None = None) -> ElementState:
        """:meth:`evaluate`, optionally into the workspace ``out`` (the step's two alternate)."""
        s = self.state
        split = (self.model is not None) if split is None else split
        eps_p = s.plastic_strain if self.plasticity else None
        return self._backend.evaluate_mesh(s.B, s.vol, s.x, s.v, s.tets, self.material, eps_p,
                                           viscosity=self.viscosity, plasticity=self.plasticity and plastic_update,
                                           split=split, out=out)

    def _check(self, es: ElementState, t: float) -> None:
        s = self.state
        if es.unhealthy == 0:  # counted by the evaluation (either backend); else the check below names the element
            return
        for name, a in (("deformation gradient", es.F), ("element forces", es.forces)):
            bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1)
            if bad.any():
                e = int(np.flatnonzero(bad)[0])
                raise SimulationError(f"non-finite {name} in element {e} at step {s.step} (t = {t:.6g} s; "
                                      f"{int(bad.sum())} elements affected): the time step "
                                      f"{self.h:.3g} s is probably unstable (bound {self.stable_dt:.3g} s)",
                                      e, s.step, t)
        J = _det3(es.F)
        if np.any(J <= 0):
            e = int(np.argmin(J))
            h = getattr(self, "h", self.dt)
            # one step back: every scheme here drifts x = x_before + h v with the v now stored
            cause = inversion_cause(s.x[s.tets[e]] - h * s.v[s.tets[e]], s.B[e], self.material, h)
            raise SimulationError(f"element {e} inverted (det F = {J[e]:.3g}) at step {s.step} (t = {t:.6g} s; "
                                  f"{int((J <= 0).sum())} elements inverted): St. Venant-Kirchhoff cannot "
                                  f"continue; cause: {cause}; time step {h:.3g} s, bound {self.stable_dt:.3g} s",
                                  e, s.step, t)

    def check_state(self, es: ElementState | None = None) -> None:
        """Check the current state as every step is checked: finite positions and velocities,
        finite deformation gradients and forces, no inverted element (raises :class:`SimulationError`)."""
        s = self.state
        for name, a in (("position", s.x), ("velocity", s.v)):
            bad = ~np.isfinite(a).all(axis=1)
            if bad.any():
                n = int(np.flatnonzero(bad)[0])
                raise SimulationError(f"non-finite {name} of node {n} at step {s.step} (t = {s.t:.6g} s; "
                                      f"{int(bad.sum())} nodes affected)", None, s.step, s.t)
        self._check(self.evaluate(plastic_update=False, split=False) if es is None else es, s.t)

    def _evaluate_checked(self, t: float, plastic_update: bool = False, out: dict | None = None) -> ElementState:
        """:meth:`evaluate` then :meth:`_check`: a value beyond float64 becomes a SimulationError.

        numpy's floating-point warnings are silenced here because the check
        that follows finds every non-finite result and names its element; an
        eigen-solver that cannot converge on such values ends the run the same
        way, naming the element with the largest deformation gradient.
        """
        s = self.state
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            try:
                es = (self.evaluate(plastic_update=plastic_update) if out is None
                      else self._evaluate(plastic_update=plastic_update, out=out))
            except np.linalg.LinAlgError as e:
                F = el.deformation_gradient(s.element_points("x"), s.B)
                k, big = _largest_entry(F)
                raise SimulationError(f"element evaluation failed at step {s.step} (t = {t:.6g} s): {e}; element "
                                      f"{k} has the largest deformation gradient entry ({big[k]:.3g}): the stresses "
                                      f"left the float64 range (time step {self.h:.3g} s, bound "
                                      f"{self.stable_dt:.3g} s)", k, s.step, t) from None
            self._check(es, t)
        return es

    def _model_step(self, es: ElementState, t: float) -> list[dict]:
        """The fracture model's step; a non-finite value it finds ends the run naming step and time."""
        s = self.state
        try:
            return self.model.step(s, es, step=s.step, t=t, scatter_op=self._scatter) or []  # type: ignore[union-attr]
        except NonFiniteError as e:
            if isinstance(e, SimulationError):
                raise
            raise SimulationError(f"{e} at step {s.step} (t = {t:.6g} s)", e.element, s.step, t) from None

    def _forces(self, t: float, fracture: bool = False) -> _Forces:
        s = self.state
        old_p = s.plastic_strain.copy() if self.plasticity else None
        # the step's element arrays live in one of two workspaces, used in turn: the
        # previous step's forces (kept by the verlet integrator) are never overwritten
        self._slot = 1 - getattr(self, "_slot", 0)
        es = self._evaluate_checked(t, plastic_update=True, out=self._work[self._slot])
        if self.plasticity:
            self._acc["plastic_dissipation"] += en.plastic_dissipation(es.strain, old_p, es.elastic_strain,  # type: ignore[arg-type]
                                                                       s.vol, self.material)
            s.plastic_strain = es.plastic_strain
        if fracture and self.model is not None:
            ke0 = s.kinetic_energy()
            key = (s.n_nodes, s.n_elements)
            events = self._model_step(es, t)
            self.events.extend(dict(ev) for ev in events)
            if (s.n_nodes, s.n_elements) != key:
                self._acc["fracture_kinetic_change"] += s.kinetic_energy() - ke0
                self._cached = None
                self._refresh("fracture")
                self._call("fracture", {"step": s.step, "t": t, "events": events})
                es = self._evaluate_checked(t)  # forces on the split mesh (eps_p already updated)
        fint = self._scatter(es.forces)
        coh = None
        if self.cohesive is not None:
            coh = self.cohesive.evaluate(s.x, update=True)
            fint = fint + coh.forces
            self._acc["cohesive_dissipation"] += coh.dissipation
            self._acc["cohesive_remesh_change"] = self.cohesive.transfer_change
        fext = np.zeros_like(fint)
        for ld in self.loads:
            fext += ld.force(s, t)
        if self.contact:
            self.area = area_vectors(s.x, self._bfaces)
            fc, per, depth = contact_forces(self.obstacles, s.x, s.v, self.area, s.mass, t, self.dt)
            self.max_penetration = depth
        else:
            fc, per = np.zeros_like(fint), []
        total = fint + fext + fc
        if not np.isfinite(total).all():
            n = int(np.flatnonzero(~np.isfinite(total).all(axis=1))[0])
            raise SimulationError(f"non-finite force on node {n} at step {s.step} (t = {t:.6g} s)", None, s.step, t)
        P = self._viscous_power(es, t)
        return _Forces(total, fext, fc, per, es, s.vol, self.material, P, coh)

    def _viscous_power(self, es: ElementState, t: float) -> float:
        """The step's viscous power for the ledger; one beyond float64 (squared strain rates overflow
        before the forces do) ends the run naming the element with the largest strain rate."""
        s = self.state
        P = es.viscous_power  # summed by the evaluation (either backend)
        if math.isfinite(P):
            return P
        assert es.strain_rate is not None  # a finite power without viscosity is 0
        e, nu = _largest_entry(es.strain_rate)
        raise SimulationError(f"viscous power beyond float64 at step {s.step} (t = {t:.6g} s): element {e} has the "
                              f"largest strain rate entry ({nu[e]:.3g} 1/s); time step {self.h:.3g} s, bound "
                              f"{self.stable_dt:.3g} s", e, s.step, t)

    # ---- stepping -----------------------------------------------------------------------
    def _apply_velocity_constraints(self, v: np.ndarray, t_vel: float) -> None:
        for c in self._step_kinematic:
            if c.drives_position:  # type: ignore[attr-defined]
                continue
            idx, comp = c.nodes(self.state), np.flatnonzero(_comp(c))
            v[np.ix_(idx, comp)] = c.velocity(t_vel)[comp]  # type: ignore[attr-defined]

    def _apply_displacement_constraints(self, x_old: np.ndarray, x_new: np.ndarray, v: np.ndarray,
                                        t_new: float, dt: float) -> None:
        X = self.state.rest
        for c in self._step_kinematic:
            if not c.drives_position:  # type: ignore[attr-defined]
                continue
            idx, comp = c.nodes(self.state), np.flatnonzero(_comp(c))
            target = X[np.ix_(idx, comp)] + c.node_displacement(X[idx], t_new)[:, comp]  # type: ignore[attr-defined]
            x_new[np.ix_(idx, comp)] = target
            v[np.ix_(idx, comp)] = (target - x_old[np.ix_(idx, comp)]) / dt

    def _apply_displacement_velocities(self, v: np.ndarray, t: float) -> None:
        """Set the velocity of position-driven components to the prescribed rate at ``t``."""
        X = self.state.rest
        for c in self._step_kinematic:
            if c.drives_position:  # type: ignore[attr-defined]
                idx, comp = c.nodes(self.state), np.flatnonzero(_comp(c))
                v[np.ix_(idx, comp)] = c.node_velocity(X[idx], t)[:, comp]  # type: ignore[attr-defined]

    @property
    def _acc(self) -> dict:
        """The accumulated energy terms (the ledger's totals)."""
        return self.ledger.acc

    @property
    def _E0(self) -> float:
        return self.ledger.E0

    def _record(self, f: _Forces) -> dict:
        coh = (f.cohesive.elastic, f.cohesive.contact) if f.cohesive is not None else (0.0, 0.0)
        return self.ledger.row(self.state.step, self.state.t, self.state.kinetic_energy(), f.elastic_energy, coh)

    def energy(self) -> dict:
        """Energy terms at the current state [J] (see :data:`ENERGY_TERMS`)."""
        return self._record(self._forces_no_side_effects())

    def _forces_no_side_effects(self) -> _Forces:
        es = self.evaluate(plastic_update=False, split=False)
        coh = self.cohesive.evaluate(self.state.x) if self.cohesive is not None else None
        return _Forces(None, None, None, [], es, self.state.vol, self.material, 0.0, coh)

    def step(self, n: int = 1, dt: float | None = None, record_every: int = 0) -> None:
        """Advance ``n`` steps (of ``dt``, default the current step)."""
        for _ in range(n):
            self._one_step(self.dt if dt is None else dt, record=record_every > 0 and
                           self.state.step % record_every == 0)

    def _one_step(self, dt: float, record: bool = False) -> None:
        self.h = dt
        s = self.state
        t = s.t
        self._step_kinematic = self._active_kinematic(t)
        r = STEPPERS[self.integrator](self, dt, record)
        self._book(r)
        s.x, s.v = r.x, r.v
        s.t = t + r.dt
        s.step += 1
        if r.record_after and record:
            self.history.append(self._record(r.forces))
        if self.hooks:
            self._call("step", {"step": s.step, "t": s.t})

    def _book(self, r) -> None:
        """Add one step's quadratures (:mod:`ductile.energy`) to the ledger."""
        s, acc, dt = self.state, self._acc, r.dt
        acc["external_work"] += en.external_work(r.external, r.x - r.x0)
        if self.contact:  # mean velocity, as for constraints: stiff penalty impulses
            acc["contact_work"] += en.contact_work(r.contact, r.v0, r.v, dt)
        if self._step_kinematic:
            acc["constraint_work"] += en.constraint_work(s.mass, r.v0, r.v, r.force, dt, self._cmask)
        if self.damping:
            mask = self._cmask if self._step_kinematic else None
            acc["damping_dissipation"] += en.damping_dissipation(self.damping, dt, s.mass, r.v, mask)
        acc["viscous_dissipation"] += dt * r.forces.viscous_power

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
        bar = None
        if progress:
            from .progress import progress_bar

            left = plan.t_start + plan.duration - self.state.t
            bar = progress_bar(max(1, int(math.ceil(left / self.dt))), self.name, "step")
        wall0 = self._leg_start = time.perf_counter()
        try:
            if fresh:
                if writer is not None:
                    writer.frame(self)
                self._call("frame", {"frame": 0, "t": self.state.t})
            while plan.frame <= plan.frames:
                self._advance(plan, writer, bar)
                if between_steps is not None:
                    between_steps(self, plan)
        finally:
            self.wall_time += time.perf_counter() - wall0
            self._leg_start = None
            if bar is not None:
                bar.close()
        return self

    def elapsed_wall_time(self) -> float:
        """Wall time [s] spent in :meth:`run` so far, the leg under way included (checkpoints save it)."""
        start = getattr(self, "_leg_start", None)
        return self.wall_time + (time.perf_counter() - start if start is not None else 0.0)

    def _advance(self, plan: "RunPlan", writer, bar) -> None:
        """One step of the schedule, or the output of the frame it reached."""
        t_target = plan.target()
        if plan.done >= plan.n:  # plan the sub-steps to the next frame
            remaining = t_target - self.state.t
            if remaining <= 1e-12 * max(plan.duration, 1e-300):
                return self._frame(plan, writer)
            plan.n = int(math.ceil(remaining / self.dt * (1 - 1e-12)))
            plan.h = remaining / plan.n
            plan.done = 0
        key = self._mesh_key
        self._one_step(plan.h, record=self.state.step % plan.every == 0)
        plan.done += 1
        if bar is not None:
            bar.update(1)
            if self.state.step % 50 == 0:
                bar.set_postfix_str(f"t={self.state.t:.4g}s", refresh=False)
        if self._mesh_key != key:  # mesh changed: dt re-evaluated, re-plan the frame
            plan.done = plan.n
            if bar is not None:  # the step changed: re-estimate the total
                left = plan.t_start + plan.duration - self.state.t
                bar.total = bar.n + max(0, int(math.ceil(left / self.dt)))
        elif plan.done == plan.n and abs(self.state.t - t_target) <= 1e-9 * plan.duration:
            self._frame(plan, writer)

    def _frame(self, plan: "RunPlan", writer) -> None:
        """Close the frame interval: exact frame time, energy row, step update, output."""
        self.state.t = plan.target()  # remove the rounding of the sub-step sum
        f = self._forces_no_side_effects()
        self.check_state(f.es)  # every frame, the final state included, is checked like a step
        self.history.append(self._record(f))
        if self.user_dt is None:
            self.update_dt("frame")
        if writer is not None:
            writer.frame(self)
        self._call("frame", {"frame": plan.frame, "t": self.state.t})
        plan.frame += 1
        plan.n = plan.done = 0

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


def _stored(f: _Forces) -> float:
    """The stored cohesive and contact energy of an evaluation [J] (0 without cohesive faces)."""
    return 0.0 if f.cohesive is None else f.cohesive.elastic + f.cohesive.contact


def _refuse_conflicts(conditions: Sequence[Condition], state: State) -> None:
    """Refuse two kinematic conditions that prescribe the same component of one node.

    The later one would silently win. Two :class:`~ductile.loads.Fixed`
    conditions prescribe the same (zero velocity) and may overlap; a
    condition released at ``until <= 0`` never acts.
    """
    kin = [(i, c) for i, c in enumerate(conditions) if getattr(c, "kinematic", False) and c.active(0.0)]
    for a, (i, ci) in enumerate(kin):
        for j, cj in kin[a + 1:]:
            if isinstance(ci, Fixed) and isinstance(cj, Fixed):
                continue
            comp = np.flatnonzero(_comp(ci) & _comp(cj))
            both = np.intersect1d(ci.nodes(state), cj.nodes(state))
            if comp.size and both.size:
                label = [f"condition {k} ({type(c).__name__}{' ' + repr(c.name) if c.name else ''})"
                         for k, c in ((i, ci), (j, cj))]
                raise ConditionConflictError(
                    f"{label[0]} and {label[1]} both prescribe component {'xyz'[comp[0]]} of node "
                    f"{int(both[0])} ({both.size} nodes shared): give each node component one kinematic "
                    f"condition", i, j)


def _comp(c: Condition) -> np.ndarray:
    from .loads import components_mask

    return components_mask(getattr(c, "components", None))


def _largest_entry(a: np.ndarray) -> tuple[int, np.ndarray]:
    """The element whose ``a[e]`` has the largest absolute entry (a non-finite entry counts as
    largest), and every element's largest absolute entry: whom an error message names."""
    big = np.abs(a).reshape(len(a), -1).max(axis=1)
    return int(np.argmax(np.where(np.isfinite(big), big, np.inf))), big


def _det3(F: np.ndarray) -> np.ndarray:
    """Determinants of a stack of 3x3 matrices by cofactors (:func:`ductile.kernels.geometry.det3`)."""
    return np.asarray(det3(np.moveaxis(F, 0, -1)))
