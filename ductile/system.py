"""The step system of one body: its forces, masses and constraints, as the integrators take them.

:class:`BodySystem` is the :class:`ductile.integrate.StepSystem` of a
:class:`~ductile.simulation.Simulation`. Its force function
(:meth:`BodySystem.step_forces`, bound to ``forces``) evaluates the elements
once (with the plastic update, docs/method.md §8.3), checks that nothing is
non-finite and no element is inverted (a :class:`~ductile.errors.SimulationError`
names step, time and element), lets the fracture model split the mesh (§5,
then everything mesh-dependent is re-derived: :meth:`BodySystem.refresh`),
and adds the cohesive crack faces (§18), loads and contact. It books the
dissipation it computes (plasticity, cohesive history) and the kinetic-energy
change of a split into the energy ledger; the integrators' quadratures are
booked by the simulation.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from . import element as el
from . import energy as en
from .backends import get_backend
from .constraints import Constraints
from .contact import HalfSpace, Sphere, area_vectors, contact_forces, contact_time_step
from .energy import EnergyLedger
from .errors import NonFiniteError, SimulationError
from .integrate import Forces, inversion_cause, stable_time_step
from .kernels.geometry import det3
from .material import Material
from .mesh import boundary_faces
from .physics import ElementState
from .state import State
from .stepcontrol import StepControl

__all__ = ["BodySystem"]


class BodySystem:
    """Forces, masses and constraints of one body (a :class:`ductile.integrate.StepSystem`).

    Parameters are the simulation's parts: its ``state``, ``material``, backend name, physics switches,
    ``loads`` (body forces, tractions, gravity), ``obstacles`` (contact on when given), fracture
    ``model`` (or None), energy ``ledger``, ``constraints``, step ``control`` and ``notify(kind, info)``
    (the simulation's hooks).

    Attributes
    ----------
    forces : callable
        ``forces(t, fracture=False) -> Forces``, the force function the integrators call
        (:meth:`step_forces`; a tool may wrap it, as the trace oracle does).
    inv_mass : (n,) array
        Inverse lumped masses.
    cached : Forces or None
        The end-of-step forces velocity Verlet reuses (None: evaluate anew).
    area : (faces, 3) array or None
        Area vectors of the boundary faces (contact on).
    events : list of dict
        The fracture events so far.
    max_penetration : float
        The deepest obstacle penetration of the last evaluation [m].
    """

    def __init__(self, state: State, material: Material, backend: str, *, viscosity: bool, plasticity: bool,
                 damping: float, loads: list, obstacles: list[HalfSpace | Sphere], model: Any,
                 ledger: EnergyLedger, constraints: Constraints, control: StepControl,
                 notify: Callable[[str, dict], None]) -> None:
        self.state = state
        self.material = material
        self.backend = get_backend(backend)
        self.viscosity, self.plasticity, self.damping = viscosity, plasticity, damping
        self.loads = loads
        self.obstacles = obstacles
        self.contact = len(self.obstacles) > 0
        self.model = model
        #: the cohesive crack faces (docs/method.md §18), None unless ``[fracture] cohesive = true``
        self.cohesive = model.cohesive if model is not None else None
        self.ledger, self.constraints, self.control, self.notify = ledger, constraints, control, notify
        self.forces: Callable[..., Any] = self.step_forces
        self.cached: Forces | None = None
        self.events: list[dict] = []
        self.max_penetration = 0.0
        self.inv_mass = np.ones(0)
        self.area: Any = None  # (faces, 3) array with contact on
        self._work: tuple[dict, dict] = ({}, {})
        self._slot = 0
        self._mesh_key = (-1, -1)

    # ---- mesh-dependent data ------------------------------------------------------------------
    @property
    def mesh_key(self) -> tuple[int, int]:
        """``(nodes, elements)`` of the mesh the derived data belong to (changes when it splits)."""
        return self._mesh_key

    @property
    def dt(self) -> float:
        """The step in use [s] (:class:`~ductile.stepcontrol.StepControl`)."""
        return self.control.dt

    def refresh(self, reason: str = "start") -> None:
        """Re-derive everything that depends on the mesh: node sums, masses, areas, constraints, the step."""
        s = self.state
        self._mesh_key = (s.n_nodes, s.n_elements)
        self._scatter = self.backend.node_sum(s.tets, s.n_nodes)
        if np.any(s.mass <= 0):
            bad = np.flatnonzero(s.mass <= 0)
            raise SimulationError(f"node {int(bad[0])} has no mass ({bad.size} nodes)", None, s.step, s.t)
        self.inv_mass = 1.0 / s.mass
        if self.contact:
            self._bfaces = boundary_faces(s.tets)
            self.area = area_vectors(s.x, self._bfaces)
        else:
            self.area = None
        self.constraints.refresh(s)
        self.update_dt(reason)

    def update_dt(self, reason: str = "frame") -> float:
        """Re-evaluate the stable bound (docs/method.md §10) and choose the step (returns it)."""
        cdt = contact_time_step(self.obstacles, self.area, self.state.mass) if self.contact else math.inf
        s = self.state
        eps_p = s.plastic_strain if self.plasticity else None
        terms = self.backend.step_terms(s.x, s.tets, s.B, self.material, eps_p, viscosity=self.viscosity)
        springs = None
        if self.cohesive is not None and self.cohesive.n_points:  # the penalty springs' 2 K_i / m_i, §18.6
            springs = 2.0 * self.cohesive.node_stiffness(s.n_nodes) / s.mass
        bound, info = stable_time_step(None, self.material, B=s.B, tets=s.tets, vol=s.vol, plastic_strain=eps_p,
                                       viscosity=self.viscosity, contact_dt=cdt, safety=self.control.safety,
                                       terms=terms, node_omega2=springs)
        return self.control.choose(bound, info, s.step, s.t, reason)

    # ---- evaluation and its checks -------------------------------------------------------------
    def evaluate(self, plastic_update: bool = False, split: bool | None = None,
                 out: dict | None = None) -> ElementState:
        """Element evaluation at the current state (no side effects), optionally into the workspace ``out``.

        ``split`` (tensile and compressive parts of stress and forces): by default when the fracture
        model reads them (:attr:`ductile.fracture.model.FractureModel.needs_split_forces`).
        """
        s = self.state
        split = (self.model is not None and self.model.needs_split_forces) if split is None else split
        eps_p = s.plastic_strain if self.plasticity else None
        return self.backend.evaluate_mesh(s.B, s.vol, s.x, s.v, s.tets, self.material, eps_p,
                                          viscosity=self.viscosity, plasticity=self.plasticity and plastic_update,
                                          split=split, out=out)

    def check(self, es: ElementState, t: float) -> None:
        """Refuse non-finite deformation gradients or forces and inverted elements (:class:`SimulationError`)."""
        if es.unhealthy == 0:  # counted by the evaluation (either backend); else the check below names the element
            return
        s, c = self.state, self.control
        for name, a in (("deformation gradient", es.F), ("element forces", es.forces)):
            bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1)
            if bad.any():
                e = int(np.flatnonzero(bad)[0])
                raise SimulationError(f"non-finite {name} in element {e} at step {s.step} (t = {t:.6g} s; "
                                      f"{int(bad.sum())} elements affected): the time step "
                                      f"{c.h:.3g} s is probably unstable (bound {c.stable_dt:.3g} s)",
                                      e, s.step, t)
        J = np.asarray(det3(np.moveaxis(es.F, 0, -1)))
        if np.any(J <= 0):
            e = int(np.argmin(J))
            h = c.h
            # one step back: every scheme here drifts x = x_before + h v with the v now stored
            cause = inversion_cause(s.x[s.tets[e]] - h * s.v[s.tets[e]], s.B[e], self.material, h)
            raise SimulationError(f"element {e} inverted (det F = {J[e]:.3g}) at step {s.step} (t = {t:.6g} s; "
                                  f"{int((J <= 0).sum())} elements inverted): St. Venant-Kirchhoff cannot "
                                  f"continue; cause: {cause}; time step {h:.3g} s, bound {c.stable_dt:.3g} s",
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
        self.check(self.evaluate(plastic_update=False, split=False) if es is None else es, s.t)

    def evaluate_checked(self, t: float, plastic_update: bool = False, out: dict | None = None) -> ElementState:
        """:meth:`evaluate` then :meth:`check`: a value beyond float64 becomes a SimulationError.

        numpy's floating-point warnings are silenced here because the check
        that follows finds every non-finite result and names its element; an
        eigen-solver that cannot converge on such values ends the run the same
        way, naming the element with the largest deformation gradient.
        """
        s, c = self.state, self.control
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            try:
                es = self.evaluate(plastic_update=plastic_update, out=out)
            except np.linalg.LinAlgError as e:
                F = el.deformation_gradient(s.element_points("x"), s.B)
                k, big = largest_entry(F)
                raise SimulationError(f"element evaluation failed at step {s.step} (t = {t:.6g} s): {e}; element "
                                      f"{k} has the largest deformation gradient entry ({big[k]:.3g}): the stresses "
                                      f"left the float64 range (time step {c.h:.3g} s, bound "
                                      f"{c.stable_dt:.3g} s)", k, s.step, t) from None
            self.check(es, t)
        return es

    def viscous_power(self, es: ElementState, t: float) -> float:
        """The step's viscous power for the ledger; one beyond float64 (squared strain rates overflow
        before the forces do) ends the run naming the element with the largest strain rate."""
        P = es.viscous_power  # summed by the evaluation (either backend)
        if math.isfinite(P):
            return P
        assert es.strain_rate is not None  # a finite power without viscosity is 0
        s, c = self.state, self.control
        e, nu = largest_entry(es.strain_rate)
        raise SimulationError(f"viscous power beyond float64 at step {s.step} (t = {t:.6g} s): element {e} has the "
                              f"largest strain rate entry ({nu[e]:.3g} 1/s); time step {c.h:.3g} s, bound "
                              f"{c.stable_dt:.3g} s", e, s.step, t)

    # ---- the force function --------------------------------------------------------------------
    def _model_step(self, es: ElementState, t: float) -> list[dict]:
        """The fracture model's step; a non-finite value it finds ends the run naming step and time."""
        s = self.state
        try:
            return self.model.step(s, es, step=s.step, t=t, scatter_op=self._scatter) or []
        except NonFiniteError as e:
            if isinstance(e, SimulationError):
                raise
            raise SimulationError(f"{e} at step {s.step} (t = {t:.6g} s)", e.element, s.step, t) from None

    def _element_forces(self, t: float, fracture: bool) -> ElementState:
        """The step's element evaluation (plastic update booked), after the fracture it causes."""
        s, acc = self.state, self.ledger.acc
        old_p = s.plastic_strain.copy() if self.plasticity else None
        # the step's element arrays live in one of two workspaces, used in turn: the
        # previous step's forces (kept by the verlet integrator) are never overwritten
        self._slot = 1 - self._slot
        es = self.evaluate_checked(t, plastic_update=True, out=self._work[self._slot])
        if self.plasticity:
            acc["plastic_dissipation"] += en.plastic_dissipation(es.strain, old_p, es.elastic_strain,  # type: ignore[arg-type]
                                                                 s.vol, self.material)
            s.plastic_strain = es.plastic_strain
        if fracture and self.model is not None:
            ke0 = s.kinetic_energy()
            key = (s.n_nodes, s.n_elements)
            events = self._model_step(es, t)
            self.events.extend(dict(ev) for ev in events)
            if (s.n_nodes, s.n_elements) != key:
                acc["fracture_kinetic_change"] += s.kinetic_energy() - ke0
                self.cached = None
                self.refresh("fracture")
                self.notify("fracture", {"step": s.step, "t": t, "events": events})
                es = self.evaluate_checked(t)  # forces on the split mesh (eps_p already updated)
        return es

    def step_forces(self, t: float, fracture: bool = False) -> Forces:
        """The forces of a step at the current state and time ``t`` (with ``fracture``, the mesh may split)."""
        s = self.state
        es = self._element_forces(t, fracture)
        fint = self._scatter(es.forces)
        coh = None
        if self.cohesive is not None:
            coh = self.cohesive.evaluate(s.x, update=True)
            fint = fint + coh.forces
            self.ledger.acc["cohesive_dissipation"] += coh.dissipation
        fext = np.zeros_like(fint)
        for ld in self.loads:
            fext += ld.force(s, t)
        if self.contact:
            self.area = area_vectors(s.x, self._bfaces)
            fc, per, depth = contact_forces(self.obstacles, s.x, s.v, self.area, s.mass, t, self.control.dt)
            self.max_penetration = depth
        else:
            fc, per = np.zeros_like(fint), []
        total = fint + fext + fc
        if not np.isfinite(total).all():
            n = int(np.flatnonzero(~np.isfinite(total).all(axis=1))[0])
            raise SimulationError(f"non-finite force on node {n} at step {s.step} (t = {t:.6g} s)", None, s.step, t)
        return Forces(total, fext, fc, per, es, s.vol, self.material, self.viscous_power(es, t), coh)

    def observe(self) -> Forces:
        """The element state and stored energies at the current state, without side effects (no totals)."""
        es = self.evaluate(plastic_update=False, split=False)
        coh = self.cohesive.stored_energies(self.state.x) if self.cohesive is not None else None
        return Forces(None, None, None, [], es, self.state.vol, self.material, 0.0, coh)

    def remesh_change(self) -> float:
        """The cohesive faces' stored-energy change of the remesh transfers so far [J] (0 without them)."""
        return self.cohesive.transfer_change if self.cohesive is not None else 0.0

    # ---- constraints, as the integrators apply them -------------------------------------------
    def apply_velocity_constraints(self, v: np.ndarray, t_vel: float) -> None:
        """:meth:`ductile.constraints.Constraints.apply_velocity` on this body's state."""
        self.constraints.apply_velocity(self.state, v, t_vel)

    def apply_displacement_constraints(self, x_old: np.ndarray, x_new: np.ndarray, v: np.ndarray,
                                       t_new: float, dt: float) -> None:
        """:meth:`ductile.constraints.Constraints.apply_displacement` on this body's state."""
        self.constraints.apply_displacement(self.state, x_old, x_new, v, t_new, dt)

    def apply_displacement_velocities(self, v: np.ndarray, t: float) -> None:
        """:meth:`ductile.constraints.Constraints.apply_displacement_velocities` on this body's state."""
        self.constraints.apply_displacement_velocities(self.state, v, t)


def largest_entry(a: np.ndarray) -> tuple[int, np.ndarray]:
    """The element whose ``a[e]`` has the largest absolute entry (a non-finite entry counts as
    largest), and every element's largest absolute entry: whom an error message names."""
    big = np.abs(a).reshape(len(a), -1).max(axis=1)
    return int(np.argmax(np.where(np.isfinite(big), big, np.inf))), big
