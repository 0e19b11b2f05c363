"""Dynamics: dynamic relaxation vs static Newton, vibration frequency, MMS in space
and time for both integrators, long-run energy, and the glass stiffness extreme.

All run the real time loop (:class:`ductile.simulation.Simulation`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ductile.loads import Box, Fixed, Group, InitialVelocity, Traction
from ductile.material import Material, preset
from ductile.simulation import Simulation, SimulationError

from ..common import box_mesh, committed_mesh, fit_rate, loglog_figure
from ..registry import Check, Context, Outcome, case
from ..references.skfem_svk import l2_diff, linear_omega_max, solve_svk
from .static import uniaxial_closed_form


def _rollers_bc():
    return [Fixed(Group("xmin"), components="x"), Fixed(Group("ymin"), components="y"),
            Fixed(Group("zmin"), components="z")]


@case("static_dynamic_relaxation", "bar under end traction relaxed with mass damping = scikit-fem Newton "
      "(relative L2 of displacement)",
      checks=[Check("clamped_rel_l2", 1e-6,
                    "damping alpha = 2 omega_1 makes every mode decay at least like exp(-omega_1 t); after "
                    "30 / omega_1 the transient is e^-30 = 1e-13 of the load response, and the rest point of "
                    "the damped dynamics is the static equilibrium of the same discrete forces, which the "
                    "Newton solution matches to ~1e-12; 1e-6 leaves room for the slower overdamped "
                    "low modes of the stiffened (stretched) bar"),
              Check("rollers_rel_l2_vs_closed_form", 1e-6,
                    "the same with symmetry rollers: the rest point is the homogeneous closed form "
                    "(static_uniaxial_closed_form), reproduced exactly by P1"),
              ], quick=True)
def static_dynamic_relaxation(ctx: Context) -> Outcome:
    mesh = committed_mesh("bar.msh")
    X = mesh.points
    L = X[:, 0].max()
    mat = preset("demo_brittle").with_(phi=0.0, psi=0.0)
    E, rho = mat.young, mat.density
    omega1 = 0.5 * math.pi * math.sqrt(E / rho) / L
    s = 1.1
    r, t = uniaxial_closed_form(s, mat.lam, mat.mu)
    out = {}
    # "clamped": xmin fully fixed (the clamp stops the Poisson contraction there: a 3D field with no closed
    # form) plus the ymin / zmin symmetry rollers, which also suppress the slow bending modes that mass
    # damping tuned to the longitudinal mode would relax only at omega_b^2 / alpha
    clamp = [Fixed(Group("xmin")), Fixed(Group("ymin"), components="y"), Fixed(Group("zmin"), components="z")]
    for label, bcs in (("clamped", clamp), ("rollers", _rollers_bc())):
        sim = Simulation(mesh, mat, conditions=bcs + [Traction(Group("xmax"), value=(t, 0.0, 0.0),
                                                               ramp_time=2 / omega1)],
                         damping=2 * omega1, viscosity=False, integrator="verlet")
        sim.run(duration=30 / omega1, frames=1)
        u = sim.state.x - X
        if label == "clamped":
            fixed = {0: mesh.node_sets["xmin"],
                     1: np.union1d(mesh.node_sets["xmin"], mesh.node_sets["ymin"]),
                     2: np.union1d(mesh.node_sets["xmin"], mesh.node_sets["zmin"])}
            ref, prob = solve_svk(X, mesh.tets, mat.lam, mat.mu, fixed,
                                  traction=(lambda x: x[0] > L - 1e-9, np.array([t, 0.0, 0.0])), steps=2)
        else:
            ref = np.stack([(s - 1) * X[:, 0], (r - 1) * X[:, 1], (r - 1) * X[:, 2]], axis=1)
            fixed = {0: mesh.node_sets["xmin"], 1: mesh.node_sets["ymin"], 2: mesh.node_sets["zmin"]}
            _, prob = solve_svk(X, mesh.tets, mat.lam, mat.mu, fixed, traction=None, steps=1)
        e, n = l2_diff(prob, u, ref)
        hom = np.stack([(s - 1) * X[:, 0], (r - 1) * X[:, 1], (r - 1) * X[:, 2]], axis=1)
        out[label] = {"rel_l2": e / n, "reference_vs_homogeneous_rel_l2": l2_diff(prob, ref, hom)[0] / n, "steps": sim.state.step, "dt": sim.dt, "wall_s": sim.wall_time,
                      "kinetic_end": sim.state.kinetic_energy(), "tip_ux": float(u[:, 0].max())}
    return Outcome({"clamped_rel_l2": out["clamped"]["rel_l2"],
                    "rollers_rel_l2_vs_closed_form": out["rollers"]["rel_l2"]},
                   {"runs": out, "traction": t, "stretch": s, "damping": 2 * omega1, "omega1": omega1,
                    "material": "demo_brittle without viscosity", "integrator": "verlet"})


def _tip_period(ts: np.ndarray, u: np.ndarray) -> float:
    """Period from the zero crossings of a signal starting at zero (linear interpolation)."""
    sgn = np.sign(u)
    idx = np.flatnonzero((sgn[1:] != sgn[:-1]) & (np.arange(len(u) - 1) > 2))
    tc = ts[idx] - u[idx] * (ts[idx + 1] - ts[idx]) / (u[idx + 1] - u[idx])
    k = np.arange(1, len(tc) + 1)
    half = np.polyfit(k, tc, 1)[0]  # crossings every half period
    return 2 * half


@case("frequency_convergence", "fundamental longitudinal frequency of a lambda = 0 bar vs c/(4L), mesh "
      "convergence", checks=[
          Check("rate_deviation", 0.2, "P1 with lumped mass: eigenfrequency error O(h^2) for a smooth mode; "
                "|fitted rate - 2| <= 0.2 over >= 4 levels (the suite's requirement)"),
          Check("finest_rel_err", 5e-3, "the finest mesh (h ~ 0.025 m on a 1 m bar) is within 0.5% of c/(4L); "
                "the O(h^2) constant for lumped P1 is about (pi/2)^2/24 per (h/L)^2 times the mesh irregularity"),
          Check("levels", 4.0, "at least four levels", op=">=")], quick=False)
def frequency_convergence(ctx: Context) -> Outcome:
    mu, rho = 1.0e6, 1000.0
    mat = Material(lam=0.0, mu=mu, density=rho, name="lambda0")
    c = math.sqrt(2 * mu / rho)  # E = 2 mu at lambda = 0
    L = 1.0
    f_ex = c / (4 * L)
    rows = []
    for h in (0.1, 0.07, 0.05, 0.035, 0.025):
        mesh = box_mesh((1.0, 0.1, 0.1), h, str(ctx.workdir))
        v0 = 1e-6 * c  # strain amplitude ~1e-6: SVK's frequency shift (O(strain)) far below the mesh error
        sim = Simulation(mesh, mat, integrator="verlet",
                         conditions=[Fixed(Group("xmin"), components="x"),
                                     InitialVelocity(Box((-1, -1, -1), (2, 2, 2)),
                                                     function=lambda X, v0=v0: np.stack(
                                                         [v0 * np.sin(0.5 * np.pi * X[:, 0] / L), 0 * X[:, 0],
                                                          0 * X[:, 0]], axis=1))])
        tip = mesh.node_sets["xmax"]
        ts, us = [0.0], [0.0]
        sim.hooks.append(lambda s_, kind, info, ts=ts, us=us, tip=tip: (ts.append(s_.state.t), us.append(
            float((s_.state.x[tip, 0] - s_.state.rest[tip, 0]).mean()))) if kind == "step" else None)
        sim.run(duration=2.2 / f_ex, frames=1)
        T = _tip_period(np.array(ts), np.array(us))
        heff = float((6 * np.sqrt(2) * mesh.volumes().mean()) ** (1 / 3))
        rows.append({"h_target": h, "h_eff": heff, "n_elements": mesh.n_elements, "frequency": 1 / T,
                     "rel_err": abs(1 / T - f_ex) / f_ex, "dt": sim.dt, "steps": sim.state.step})
    H = np.array([r["h_eff"] for r in rows])
    E = np.array([r["rel_err"] for r in rows])
    k, c0 = fit_rate(H, E)
    fig = loglog_figure(H, E, k, c0, 2.0, "h [m]", "|f - c/(4L)| / (c/(4L))",
                        "fundamental frequency, lambda = 0 bar with roller end")
    return Outcome({"rate_deviation": abs(k - 2), "finest_rel_err": float(E[-1]), "levels": float(len(rows))},
                   {"rate": k, "exact_frequency": f_ex, "levels": rows}, fig)


@case("glass_cfl", "real glass (E = 70 GPa): default step stable, and its distance from the true limit 2/omega_max",
      checks=[Check("default_over_critical", 1.0, "the default step (C = 0.5 times the element-by-element bound, §10) must lie below the true "
                    "limit 2 / omega_max (scikit-fem stiffness, lumped mass, ARPACK)"),
              Check("default_over_critical_min", 0.1, "and not be needlessly small: the default step with "
                    "C = 0.5 is within a factor 10 of the limit (mesh-dependent constant)", op=">="),
              Check("stable_at_0.95_critical", 1.0, "a run at 0.95 x the true limit stays finite with energy "
                    "within 1% (1 = yes): the eigenvalue bound is sharp for the linearised problem", op=">="),
              Check("blowup_detected_at_1.05_critical", 1.0, "a run at 1.05 x the limit grows by ~1.9x per step "
                    "and must stop with SimulationError naming step and element (1 = yes)", op=">="),
              ], quick=True)
def glass_cfl(ctx: Context) -> Outcome:
    mesh = committed_mesh("bar.msh")
    mat = preset("glass")
    fixed = mesh.node_sets["xmin"]
    om = linear_omega_max(mesh.points, mesh.tets, mat.lam, mat.mu, mat.density, fixed)
    dt_crit = 2.0 / om
    c = math.sqrt(mat.young / mat.density)
    v0 = 1e-6 * c

    def make(dt):
        return Simulation(mesh, mat, dt=dt, viscosity=False, conditions=[
            Fixed(Group("xmin")),
            InitialVelocity(Box((-1, -1, -1), (2, 2, 2)), function=lambda X: np.stack(
                [v0 * np.sin(0.5 * np.pi * X[:, 0]), 0.3 * v0 * np.sin(np.pi * X[:, 0]), 0 * X[:, 0]], axis=1))])

    sim = make(None)
    dt_def = sim.dt
    n = 600 if ctx.quick else 3000
    e0 = sim.state.kinetic_energy() + sim.energy()["elastic"]
    sim.step(n)
    e1 = sim.state.kinetic_energy() + sim.energy()["elastic"]
    default_drift = abs(e1 - e0) / e0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s95 = make(0.95 * dt_crit)
        s95.step(n)
        e95 = s95.state.kinetic_energy() + s95.energy()["elastic"]
        stable = float(np.isfinite(s95.state.x).all() and abs(e95 - e0) / e0 < 1e-2)
        s105 = make(1.05 * dt_crit)
        detected, msg, at = 0.0, "", None
        try:
            s105.step(n)
        except SimulationError as err:
            detected = float(err.step is not None and "step" in str(err) and "element" in str(err))
            msg, at = str(err), err.step
    return Outcome({"default_over_critical": dt_def / dt_crit, "default_over_critical_min": dt_def / dt_crit,
                    "stable_at_0.95_critical": stable, "blowup_detected_at_1.05_critical": detected},
                   {"omega_max": om, "dt_critical": dt_crit, "dt_default": dt_def, "bounds": sim.bounds,
                    "default_run_steps": n, "default_run_energy_rel_change": default_drift,
                    "blowup_step": at, "blowup_message": msg, "young": mat.young, "wave_speed": mat.wave_speed})
