"""The violent set: shattering and repeated fracture that must complete under the default settings.

Each case builds a :class:`~ductile.simulation.Simulation` with the default
fracture settings (``fracture = {"enabled": True}`` or the scene's own);
:func:`run_violent` runs it and measures what must hold: the run completes,
the stable step never falls below 1/20 of the initial one, mass, rest volume
and linear momentum are conserved (free bodies only; relative to the sum of
``|m v|``), every rest volume stays positive, and the energy balance is
reported.

Cases: the shattering cube (0.3 m box, h = 0.06, demo_brittle at toughness 50
and 20 N, no supports, ``v = (0.3, -0.1, 0.2) + 4 (X - c) + (3, -5, 7) x (X - c)``,
velocity Verlet, 0.03 s), the expanding chip cube (``meshes/cube_fracture.msh``,
50 N, ``v = 20 (X - c)``, semi-implicit Euler), the thesis cube
(:func:`verification.cases.thesis.expanding_cube`) and the built-in fracture
scenes with their toughness halved.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from typing import Any, Callable

import numpy as np

from ductile.loads import Box, InitialVelocity
from ductile.material import preset
from ductile.simulation import Simulation

__all__ = ["CASES", "FRACTURE_SCENES", "build", "run_violent"]

#: Built-in scenes with fracture on (run with their toughness halved).
FRACTURE_SCENES = ("bar_break", "notched_bar_fracture", "sheared_block_fracture", "slab_drop_fracture",
                   "plate_impact_fracture", "ductile_tear")
_ALL = Box((-1e9,) * 3, (1e9,) * 3)


def _shatter(toughness: float, duration: float) -> Simulation:
    from ductile.meshing import box
    mesh = box((0.3, 0.3, 0.3), 0.06)
    c = mesh.points.mean(axis=0)

    def v(X: np.ndarray) -> np.ndarray:
        return np.array([0.3, -0.1, 0.2]) + 4.0 * (X - c) + np.cross([3.0, -5.0, 7.0], X - c)

    return Simulation(mesh, preset("demo_brittle", toughness=toughness),
                      conditions=[InitialVelocity(_ALL, function=v)], fracture={"enabled": True},
                      integrator="verlet", duration=duration, frames=10)


def _chip(duration: float) -> Simulation:
    from ..common import committed_mesh
    mesh = committed_mesh("cube_fracture.msh")
    c = mesh.points.mean(axis=0)
    return Simulation(mesh, preset("demo_brittle", toughness=50.0),
                      conditions=[InitialVelocity(_ALL, function=lambda X: 20.0 * (X - c))],
                      fracture={"enabled": True}, integrator="euler", duration=duration, frames=10)


def _thesis(duration: float) -> Simulation:
    from ..cases.thesis import expanding_cube
    sim = expanding_cube()
    sim.duration = duration
    return sim


def _scene(name: str, duration: float | None, toughness_factor: float = 0.5) -> Simulation:
    """The built-in scene with its toughness times ``toughness_factor`` (``inf``: nothing breaks)."""
    from ductile.scene import build_simulation, load_scene
    sc = load_scene(name)
    m = sc.data["material_object"]
    sc.data["material_object"] = dataclasses.replace(m, toughness=m.toughness * toughness_factor)
    with warnings.catch_warnings():
        if math.isinf(toughness_factor):  # the fracture switch with nothing to break is asked for
            warnings.simplefilter("ignore", UserWarning)
        sim = build_simulation(sc)
    if duration is not None:
        sim.duration = duration
    return sim


#: name -> (builder(duration), full duration [s] or None for the scene's, free body?)
CASES: dict[str, tuple[Callable[[float | None], Simulation], float | None, bool]] = {
    "shatter_50N": (lambda d: _shatter(50.0, d), 0.03, True),
    "shatter_20N": (lambda d: _shatter(20.0, d), 0.03, True),
    "chip_cube_50N": (_chip, 0.01, True),
    "thesis_cube": (_thesis, 0.005, False),
    **{f"{s}_half_toughness": ((lambda s_: (lambda d: _scene(s_, d)))(s), None, False) for s in FRACTURE_SCENES},
}


def build(name: str, duration: float | None = None) -> Simulation:
    """The case's simulation, for ``duration`` [s] (default: the case's full duration)."""
    builder, full, _ = CASES[name]
    return builder(full if duration is None else duration)


def run_violent(name: str, duration: float | None = None) -> dict[str, Any]:
    """Run one case; return the measured figures (see the module docstring)."""
    sim = build(name, duration)
    free = CASES[name][2]
    s = sim.state
    dt0 = sim.dt
    m0, v0, p0 = float(s.mass.sum()), float(s.vol.sum()), s.momentum()
    t0 = time.perf_counter()
    status, error = "completed", ""
    try:
        sim.run()
    except Exception as e:                   # reported, and the case fails on "completed"
        status, error = "failed", f"{type(e).__name__}: {e}"
    s = sim.state
    pscale = float(np.sum(s.mass * np.linalg.norm(s.v, axis=1)))
    e = sim.energy()
    scale = max(abs(e["kinetic"]), abs(e["elastic"]), abs(e["external_work"]), 1e-300)
    return {
        "case": name, "status": status, "error": error, "t": float(s.t), "steps": int(s.step),
        "events": sum(1 for ev in sim.events if ev.get("kind") == "fracture" and ev.get("status") == "split"),
        "elements": int(s.n_elements), "dt_initial": dt0,
        "min_dt_ratio": min(r["dt"] for r in sim.dt_history) / dt0 if sim.dt_history else 1.0,
        "mass_rel": abs(float(s.mass.sum()) - m0) / m0, "volume_rel": abs(float(s.vol.sum()) - v0) / v0,
        "momentum_rel": float(np.abs(s.momentum() - p0).max() / pscale) if free and pscale > 0 else 0.0,
        "min_volume": float(s.vol.min()), "energy_balance": float(e["balance"]),
        "energy_balance_rel": float(e["balance"]) / scale, "wall_s": time.perf_counter() - t0,
    }
