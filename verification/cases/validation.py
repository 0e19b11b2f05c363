"""Validation against the classic fracture benchmarks, each a scene file in ``verification/validation/``.

``validation_torsion``: brittle torsion of a circular cylinder (``torsion.toml``:
R = 0.05 m, L = 0.2 m, h/R = 0.25, bottom fixed, top turned about the axis at
0.4 rad/s, quasi-static: the onset comes after 11 torsional wave transits).
Saint-Venant torsion of a circular shaft has pure shear ``tau = G kappa r``,
so the largest principal stress ``tau`` is greatest at the surface and acts
at 45 degrees to the axis: the crack starts when ``tau_max = fracture_stress``,
at the torque ``T = pi R^3 sigma_f / 2``, with its normal at 45 degrees to the
axis (chalk twisted at one end breaks along a helix; Timoshenko & Goodier,
Theory of Elasticity, 3rd ed. 1970, §101). Measured with the averaged stress
measure of the scene and, beside it, the local stress criterion
(``averaging_radius = 0``): the torque on the turned end at the step before
the first split (the internal forces on its nodes, moments about the axis)
and the mean angle between the crack normals of the splits of the 2 ms after
it and the axis.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ductile import element as el
from ductile.scene import build_simulation, load_scene

from ..registry import Check, Context, Outcome, case

#: the validation scenes (``ductile_verification/validation`` in a wheel)
SCENES = Path(__file__).resolve().parent.parent / "validation"
#: how long the crack is followed after the first split [s]
AFTER_ONSET = 0.002


def _torque(sim, nodes: np.ndarray, axis: np.ndarray, point: np.ndarray) -> float:
    """Torque the set's nodes exert on the rest of the body about the axis (minus the internal forces' moment)."""
    es = sim.evaluate()
    f = el.scatter(es.forces, sim.state.tets, sim.state.n_nodes)[nodes]
    return float(-(np.cross(sim.state.x[nodes] - point, f) @ axis).sum())


def torsion_run(radius: float | None) -> dict:
    """Run ``torsion.toml`` (averaging radius replaced when given) to 2 ms past the first split."""
    scene = load_scene(SCENES / "torsion.toml")
    fr = dict(scene.data["fracture"])
    if radius is not None:
        fr["averaging_radius"] = radius
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(scene, fracture=fr)
    grip = next(c for c in sim.conditions if c.name == "grip")
    nodes, axis, point = grip.nodes(sim.state), np.array([0.0, 0.0, 1.0]), np.zeros(3)
    m = sim.material
    R, L = 0.05, 0.2
    t_pred = m.fracture_stress * L / (m.mu * R) / grip.angular_velocity  # ramp: + ramp_time / 2
    torque, onset = [math.nan], None
    while sim.state.t < sim.duration and (onset is None or sim.state.t < onset["t"] + AFTER_ONSET):
        if sim.state.t > 0.8 * t_pred and onset is None:
            torque.append(_torque(sim, nodes, axis, point))
        n_split = sum(e.get("status") == "split" for e in sim.model.events)
        sim.step(1)
        if onset is None and sum(e.get("status") == "split" for e in sim.model.events) > n_split:
            onset = {"t": sim.state.t, "torque": torque[-1], "theta": grip.theta(sim.state.t), "step": sim.state.step}
    splits = [e for e in sim.model.events if e.get("status") == "split"]
    angles = [math.degrees(math.acos(min(1.0, abs(float(np.dot(e["normal"], axis)))))) for e in splits]
    return {"onset": onset, "splits": len(splits), "events": len(sim.model.events),
            "angles_deg": angles, "mean_angle_deg": float(np.mean(angles)) if angles else math.nan,
            "steps": sim.state.step, "elements": sim.state.n_elements,
            "torque_pred": math.pi * R ** 3 * m.fracture_stress / 2,
            "theta_pred": m.fracture_stress * L / (m.mu * R)}


@case("validation_torsion", "brittle torsion of a cylinder (torsion.toml): onset torque vs pi R^3 sigma_f / 2 "
      "and crack normal at 45 degrees to the axis, averaged stress measure; the local criterion beside it",
      checks=[Check("onset_torque_rel_err", 0.05,
                    "the benchmark's target with the averaged stress measure; quasi-static loading (11 wave "
                    "transits to onset) leaves a dynamic error of well under 1 %"),
              Check("crack_angle_err_deg", 5.0,
                    "the benchmark's target: the largest principal stress of torsion acts at 45 degrees to "
                    "the axis; the mean over the first splits"),
              ], quick=False)
def validation_torsion(ctx: Context) -> Outcome:
    avg, loc = torsion_run(None), torsion_run(0.0)
    measured = {"onset_torque_rel_err": abs(avg["onset"]["torque"] / avg["torque_pred"] - 1.0),
                "crack_angle_err_deg": abs(avg["mean_angle_deg"] - 45.0)}
    return Outcome(measured=measured, details={"averaged": avg, "local": loc})
