"""Validation against the classic fracture benchmarks, each a scene file in ``verification/validation/``.

Every benchmark runs its scene file as it ships, with at most the mesh size
and ``[fracture]`` keys replaced (:func:`scene_variant`): the cohesive column
of a benchmark is the same run with ``fracture={"cohesive": True}`` once the
model has it.

``validation_torsion``: brittle torsion of a circular cylinder (``torsion.toml``:
R = 0.05 m, L = 0.2 m, bottom fixed, top turned about the axis at
0.4 rad/s, quasi-static: the onset comes after 11 torsional wave transits).
Saint-Venant torsion of a circular shaft has pure shear ``tau = G kappa r``,
so the largest principal stress ``tau`` is greatest at the surface and acts
at 45 degrees to the axis: the crack starts when ``tau_max = fracture_stress``,
at the torque ``T = pi R^3 sigma_f / 2``, with its normal at 45 degrees to the
axis (chalk twisted at one end breaks along a helix; Timoshenko & Goodier,
Theory of Elasticity, 3rd ed. 1970, §101). Measured with the averaged stress
measure of the scene on the mesh series ``TORSION_H`` (h/R = 0.5, 0.35, 0.25;
the checks bind on h/R <= 0.35, about three elements across the radius)
and, beside it on the finest, the local stress criterion
(``averaging_radius = 0``) and the averaged measure with cohesive crack faces
(the scene's ``fracture_energy``; unchecked): the torque on the turned end at the step before
the first split (the internal forces on its nodes, moments about the axis),
the mean angle between the split normals of the 2 ms after it and the axis,
and the area-weighted mean angle of the crack faces then
(:func:`ductile.fracture.fragments.crack_orientation`). The quick variant runs
the coarsest checked mesh (h/R = 0.35), averaged measure only.

``validation_brazilian``: a disc (``brazilian.toml``: D = 0.1 m, t = 0.02 m)
between two frictionless 20-degree jaws (prescribed normal velocity on their
arcs); the indirect tensile strength ``2 P_max / (pi D t)`` against
``fracture_stress`` (Hondros' arc factor :func:`hondros_factor` reported
beside it) and the crack faces' distance from the loaded diameter, on
D/h = 8, 10, 13.3 (checks on the two finest) with the averaged measure, and
on D/h = 10 the local criterion and cohesive crack faces beside them.

``validation_crack_speed``: a strip with an edge V notch
(``crack_speed.toml``, ``notched_strip.geo``) stretched over 1 ms and held;
the crack-tip speed from the split events (:func:`tip_history`,
:func:`tip_speeds`) against the Rayleigh speed from E, nu, rho
(:func:`rayleigh_speed`, the exact root), on two meshes; the same two runs with
cohesive crack faces (the scene's ``fracture_energy``) beside them, unchecked.
The quick variant runs the coarser mesh only (h = 12 mm), free faces.

``validation_kalthoff``: the Kalthoff-Winkler impact (``kalthoff.toml``,
``kalthoff.geo``: the symmetric half plate of steel, the edge below the notch
driven at 16.5 m/s); the initiation angle of the crack to the notch line,
from the split nodes 2-10 mm from the notch root's corner
(:func:`segment_angle`, a least-squares line through the corner) with the
crack faces' traces there beside it (:func:`face_trace_angle`), against the
experiment's 70 deg, with the cohesive faces (the benchmark's G_c; the checks)
and with free faces, on three meshes refined about the notch tip.
"""

from __future__ import annotations

import copy
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ductile import element as el
from ductile.fracture.fragments import crack_orientation
from ductile.scene import Scene, build_simulation, load_scene, scene_from_dict
from ductile.simulation import Simulation

from ..registry import Check, Context, Outcome, case

#: the validation scenes (``ductile_verification/validation`` in a wheel)
SCENES = Path(__file__).resolve().parent.parent / "validation"
#: how long the torsion crack is followed after the first split [s]
AFTER_ONSET = 0.002
#: torsion mesh series, element size h [m] for R = 0.05 m: h/R = 0.5, 0.35, 0.25 (634, 1,523, 4,109 tets)
TORSION_H = (0.025, 0.0175, 0.0125)
#: the torsion checks bind on the meshes with h <= this (h/R <= 0.35); h/R = 0.5 is reported beside them
TORSION_H_CHECKED = 0.0175


def scene_variant(name: str, mesh: dict[str, Any] | None = None,
                  fracture: dict[str, Any] | None = None) -> Scene:
    """A validation scene with some ``[mesh]`` entry keys and ``[fracture]`` keys replaced.

    Parameters
    ----------
    name : str
        Scene file stem in ``verification/validation/``.
    mesh : dict, optional
        Keys merged into the scene's single ``[mesh]`` entry (e.g. ``{"h": 0.02}``).
    fracture : dict, optional
        Keys merged into ``[fracture]`` (e.g. ``{"averaging_radius": 0.0}``, ``{"cohesive": True}``).

    Returns
    -------
    Scene
        Validated as a scene file is (an unknown key is refused the same way).
    """
    base = load_scene(SCENES / f"{name}.toml")
    raw = copy.deepcopy(base.raw)
    if mesh:
        (kind,) = raw["mesh"].keys()
        raw["mesh"][kind] = {**raw["mesh"][kind], **mesh}
    if fracture:
        raw["fracture"] = {**raw.get("fracture", {}), **fracture}
    return scene_from_dict(raw, str(base.path), base=SCENES)


def quiet_build(scene: Scene) -> Simulation:
    """:func:`ductile.scene.build_simulation` with its warnings (coarse-mesh hints) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(scene)


def n_splits(sim: Simulation) -> int:
    """Number of fracture events that split elements so far."""
    return sum(e.get("status") == "split" for e in sim.model.events)


def _torque(sim: Simulation, nodes: np.ndarray, axis: np.ndarray, point: np.ndarray) -> float:
    """Torque the set's nodes exert on the rest of the body about the axis (minus the internal forces' moment)."""
    es = sim.evaluate()
    f = el.scatter(es.forces, sim.state.tets, sim.state.n_nodes)[nodes]
    return float(-(np.cross(sim.state.x[nodes] - point, f) @ axis).sum())


def torsion_run(h: float, fracture: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``torsion.toml`` with element size ``h`` (and ``[fracture]`` overrides) to 2 ms past the first split.

    Returns the onset (time, torque, twist, step), the torque-twist history
    (every 20th step before 0.8 of the predicted onset, every step after),
    the split normals' angles to the axis, the crack faces' area-weighted
    angle and the rest positions of the split nodes (the crack picture).
    """
    sim = quiet_build(scene_variant("torsion", mesh={"h": h}, fracture=fracture))
    grip = next(c for c in sim.conditions if c.name == "grip")
    nodes, axis, point = grip.nodes(sim.state), np.array([0.0, 0.0, 1.0]), np.zeros(3)
    m = sim.material
    R, L = 0.05, 0.2
    t_pred = m.fracture_stress * L / (m.mu * R) / grip.angular_velocity  # ramp: + ramp_time / 2
    hist: list[tuple[float, float]] = []
    onset: dict[str, Any] | None = None
    while sim.state.t < sim.duration and (onset is None or sim.state.t < onset["t"] + AFTER_ONSET):
        if onset is None and (sim.state.t > 0.8 * t_pred or sim.state.step % 20 == 0):
            hist.append((grip.theta(sim.state.t), _torque(sim, nodes, axis, point)))
        before = n_splits(sim)
        sim.step(1)
        if onset is None and n_splits(sim) > before:
            onset = {"t": sim.state.t, "torque": hist[-1][1], "theta": hist[-1][0], "step": sim.state.step}
    if onset is None:
        onset = {"t": math.nan, "torque": math.nan, "theta": math.nan, "step": sim.state.step}
    splits = [e for e in sim.model.events if e.get("status") == "split"]
    angles = [math.degrees(math.acos(min(1.0, abs(float(np.dot(e["normal"], axis)))))) for e in splits]
    faces = sim.model.crack_faces(sim.state)
    return {"h": h, "onset": onset, "splits": len(splits), "events": len(sim.model.events),
            "angles_deg": angles, "mean_angle_deg": float(np.mean(angles)) if angles else math.nan,
            "crack": crack_orientation(sim.state.rest, faces, axis),
            "face_angles_deg": _face_angles(sim.state.rest, faces, axis),
            "split_positions": [sim.state.rest[e["node"]].tolist() for e in splits],
            "history": hist, "steps": sim.state.step, "elements": int(sim.state.n_elements),
            "initial_elements": int(sim.model.initial_elements),
            "torque_pred": math.pi * R ** 3 * m.fracture_stress / 2,
            "theta_pred": m.fracture_stress * L / (m.mu * R), "stiffness_pred": m.mu * math.pi * R ** 4 / 2 / L}


def _face_angles(points: np.ndarray, tri: np.ndarray, axis: np.ndarray) -> list[list[float]]:
    """Angle [deg] of each crack face's normal to ``axis`` and its area [m^2] (one side: each face counted once)."""
    if len(tri) == 0:
        return []
    P = np.asarray(points)[tri]
    cr = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    a = np.linalg.norm(cr, axis=1)
    ang = np.degrees(np.arccos(np.clip(np.abs(cr @ axis) / np.maximum(a, 1e-300), 0.0, 1.0)))
    return [[float(x), float(y) / 4] for x, y in zip(ang, a)]  # area / 2 per face, halved for the two sides


#: line style of each kind of run in the validation figures
_LINESTYLE = {"averaged": "-", "local": "-.", "cohesive": "--"}


def _kind(r: dict[str, Any], local: dict[str, Any] | None, cohesive: dict[str, Any] | None) -> str:
    """Which kind of run ``r`` is in a figure: the local-criterion run, the cohesive one, or the averaged series."""
    return "local" if r is local else "cohesive" if r is cohesive else "averaged"


def torsion_figure(series: list[dict[str, Any]], local: dict[str, Any], cohesive: dict[str, Any] | None = None):
    """Torque-twist curves with the onsets, the crack unrolled on the surface, and the crack-face angles.

    ``local``: the finest mesh with the local criterion; ``cohesive``: the same mesh with the averaged measure
    and cohesive crack faces (both drawn beside the averaged series)."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(15, 4.4))
    ax = axs[0]
    ref = series[-1]
    th = np.linspace(0.0, 1.15 * ref["theta_pred"], 2)
    ax.plot(th, ref["stiffness_pred"] * th, "k:", lw=1, label="Saint-Venant $T = GJ\\theta/L$")
    ax.axhline(ref["torque_pred"], color="k", lw=1, ls="--", label="$\\pi R^3\\sigma_f/2$")
    extra = [local] + ([cohesive] if cohesive else [])
    for r in series + extra:
        hh = np.asarray(r["history"])
        kind = _kind(r, local, cohesive)
        (ln,) = ax.plot(hh[:, 0], hh[:, 1], lw=1.2, ls=_LINESTYLE[kind], label=f"h/R = {r['h'] / 0.05:.2f}, {kind}")
        ax.plot(r["onset"]["theta"], r["onset"]["torque"], "o", color=ln.get_color())
    ax.set(xlabel="twist of the top [rad]", ylabel="torque on the top [N m]", title="onset (dots): first split")
    ax.legend(fontsize=7)
    ax = axs[1]
    p = np.asarray(ref["split_positions"]).reshape(-1, 3)
    if len(p):
        ang = np.arctan2(p[:, 1], p[:, 0])
        phi = np.angle(np.exp(1j * (ang - np.angle(np.exp(1j * ang).mean()))))  # about the mean direction
        sc = ax.scatter(0.05 * phi, p[:, 2], c=np.hypot(p[:, 0], p[:, 1]) / 0.05, s=10, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="r / R")
        s0, z0 = 0.05 * phi.mean(), p[:, 2].mean()
        for sgn in (1, -1):
            ax.plot([s0 - 0.06, s0 + 0.06], [z0 - sgn * 0.06, z0 + sgn * 0.06], "k--", lw=0.8)
    ax.set(xlabel="R phi [m] (surface unrolled)", ylabel="z [m]", aspect="equal",
           title=f"split nodes, h/R = {ref['h'] / 0.05:.2f}; dashed: 45 deg")
    ax = axs[2]
    for r in [ref] + extra:
        fa = np.asarray(r["face_angles_deg"]).reshape(-1, 2)
        kind = _kind(r, local, cohesive)
        ax.hist(fa[:, 0], bins=np.arange(0, 91, 5), weights=fa[:, 1] / max(fa[:, 1].sum(), 1e-300), alpha=0.5,
                label=f"{kind}: mean {r['crack']['angle_deg']:.1f} deg")
    ax.axvline(45.0, color="k", ls="--", lw=1)
    ax.set(xlabel="crack-face normal to the axis [deg]", ylabel="area fraction",
           title=f"crack faces 2 ms after onset, h/R = {ref['h'] / 0.05:.2f}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


@case("validation_torsion", "brittle torsion of a cylinder (torsion.toml): onset torque vs pi R^3 sigma_f / 2 "
      "and crack normal at 45 degrees to the axis, averaged stress measure on 3 meshes; the local criterion "
      "beside it",
      checks=[Check("onset_torque_rel_err", 0.05,
                    "the benchmark's target with the averaged stress measure, on the meshes with h/R <= 0.35 "
                    "(three elements across the radius; h/R = 0.5 is reported, not checked); quasi-static "
                    "loading (11 wave transits to onset) leaves a dynamic error of well under 1 %"),
              Check("crack_angle_err_deg", 5.0,
                    "the benchmark's target: the largest principal stress of torsion acts at 45 degrees to "
                    "the axis; the area-weighted mean over the crack faces 2 ms after onset, same meshes"),
              ], quick=True)
def validation_torsion(ctx: Context) -> Outcome:
    hs = [TORSION_H_CHECKED] if ctx.quick else list(TORSION_H)
    series = [torsion_run(h) for h in hs]
    checked = [r for r in series if r["h"] <= TORSION_H_CHECKED]
    measured = {"onset_torque_rel_err": max(abs(r["onset"]["torque"] / r["torque_pred"] - 1.0) for r in checked),
                "crack_angle_err_deg": max(abs(r["crack"]["angle_deg"] - 45.0) for r in checked)}
    if ctx.quick:
        return Outcome(measured=measured, details={"averaged": series})
    local = torsion_run(hs[-1], {"averaging_radius": 0.0})
    cohesive = torsion_run(hs[-1], {"cohesive": True})  # the averaged measure with cohesive faces, unchecked
    return Outcome(measured=measured, details={"averaged": series, "local": local, "cohesive": cohesive},
                   figure=torsion_figure(series, local, cohesive))


# ---- Brazilian disc ------------------------------------------------------------------------------------
#: Brazilian disc mesh series, element size h [m] for D = 0.1 m: D/h = 8, 10, 13.3
BRAZIL_H = (0.0125, 0.01, 0.0075)
#: the Brazilian checks bind on the two finest meshes of the three (as the Kalthoff-Winkler target does)
BRAZIL_H_CHECKED = 0.01
#: how long the disc is followed after the first split at most [s] (it stops earlier once the load halves)
BRAZIL_AFTER_ONSET = 0.0015
#: half-angle of the jaws' arc in brazilian.toml [rad] (y >= R cos alpha)
JAW_ALPHA = math.acos(0.04924 / 0.05)


def hondros_factor(alpha: float) -> float:
    """Centre tension of a disc under pressure over two arcs ``2 alpha``, over the point-load value ``2P/(pi D t)``.

    Hondros (1959): along the loaded diameter at the centre,
    ``sigma = (2 P / (pi D t)) (sin 2 alpha - alpha) / alpha`` with the load
    ``P = 2 alpha R t p`` of a radial pressure ``p``; 1 as ``alpha -> 0``.
    """
    return (math.sin(2 * alpha) - alpha) / alpha


def _jaw_load(sim: Simulation, nodes: np.ndarray) -> float:
    """Load the disc puts on the jaw's nodes along +y [N] (the internal forces on them)."""
    es = sim.evaluate()
    return float(el.scatter(es.forces, sim.state.tets, sim.state.n_nodes)[nodes, 1].sum())


def brazilian_run(h: float, fracture: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``brazilian.toml`` with element size ``h`` until the load halves after the first split (or 1.5 ms).

    Returns the load history (jaw closure, load), the peak and onset loads,
    the indirect tensile strength ``2 P_max / (pi D t)`` over the fracture
    stress, and the crack faces' distances from the loaded diameter (the
    plane x = 0, rest coordinates).
    """
    sim = quiet_build(scene_variant("brazilian", mesh={"h": h}, fracture=fracture))
    jaw = next(c for c in sim.conditions if c.name == "top_jaw")
    nodes = jaw.nodes(sim.state)
    R, t_disc, sf = 0.05, 0.02, sim.material.fracture_stress
    p_pred = math.pi * 2 * R * t_disc * sf / 2
    hist: list[tuple[float, float]] = []
    onset: dict[str, Any] | None = None
    load = 0.0
    while sim.state.t < sim.duration:
        if load > 0.7 * p_pred or sim.state.step % 10 == 0:
            load = _jaw_load(sim, nodes)
            hist.append((sim.state.t, load))
        before = n_splits(sim)
        sim.step(1)
        if onset is None and n_splits(sim) > before:
            onset = {"t": sim.state.t, "load": load, "step": sim.state.step}
        if onset is not None and (load < 0.5 * max(p for _, p in hist) or sim.state.t > onset["t"] + BRAZIL_AFTER_ONSET):
            break
    peak = max(p for _, p in hist)
    faces = sim.model.crack_faces(sim.state)
    P = sim.state.rest[faces]
    area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    dist = np.abs(P.mean(axis=1)[:, 0])
    offset = float((dist * area).sum() / area.sum()) if len(faces) else math.nan
    splits = [e for e in sim.model.events if e.get("status") == "split"]
    return {"h": h, "elements": int(sim.model.initial_elements), "steps": sim.state.step,
            "onset": onset, "peak_load": peak, "load_pred": p_pred,
            "strength_ratio": 2 * peak / (math.pi * 2 * R * t_disc) / sf,
            "onset_ratio": 2 * onset["load"] / (math.pi * 2 * R * t_disc) / sf if onset else math.nan,
            "hondros_factor": hondros_factor(JAW_ALPHA),
            "crack_offset_over_D": offset / (2 * R), "crack_area": float(area.sum() / 2),
            "crack_within_5pc": float(area[dist <= 0.05 * 2 * R].sum() / max(area.sum(), 1e-300)),
            "splits": len(splits), "events": len(sim.model.events),
            "split_positions": [sim.state.rest[e["node"]].tolist() for e in splits],
            "face_centroids": P.mean(axis=1)[:, :2].tolist(),
            "history": [(2 * 0.025 * t, p) for t, p in hist]}


def _disc_panel(ax, r: dict[str, Any], label: str) -> None:
    """Crack-face centroids of one Brazilian run in the disc's plane, with the jaws and the 5 % band."""
    ph = np.linspace(0, 2 * np.pi, 200)
    ax.plot(0.05 * np.cos(ph), 0.05 * np.sin(ph), "k", lw=0.8)
    a = np.linspace(-JAW_ALPHA, JAW_ALPHA, 20) + np.pi / 2
    for sgn in (1, -1):
        ax.plot(0.05 * np.cos(a), sgn * 0.05 * np.sin(a), color="tab:red", lw=4, solid_capstyle="butt")
    ax.axvspan(-0.005, 0.005, color="0.85", zorder=0, label="|x| <= 0.05 D")
    c = np.asarray(r["face_centroids"]).reshape(-1, 2)
    ax.plot(c[:, 0], c[:, 1], ".", ms=3, label="crack faces (centroids)")
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]",
           title=f"{label}, D/h = {0.1 / r['h']:.0f}: mean |x| = {100 * r['crack_offset_over_D']:.1f} % D")
    ax.legend(fontsize=7, loc="lower right")


def brazilian_figure(series: list[dict[str, Any]], local: dict[str, Any] | None,
                     cohesive: dict[str, Any] | None = None):
    """Load against jaw closure per mesh with the splitting load, and the crack in the disc's plane (each criterion;
    ``cohesive``: the averaged measure with cohesive crack faces)."""
    import matplotlib.pyplot as plt

    extra = [r for r in (local, cohesive) if r]
    fig, axs = plt.subplots(1, 2 + len(extra), figsize=(5 * (2 + len(extra)), 4.6))
    ax = axs[0]
    pf = series[0]["load_pred"]
    ax.axhline(pf, color="k", ls="--", lw=1, label="$\\pi D t \\sigma_f / 2$")
    ax.axhline(pf / series[0]["hondros_factor"], color="k", ls=":", lw=1, label="same, Hondros' 20-deg arc")
    ax.axhspan(0.9 * pf, 1.1 * pf, color="0.9", zorder=0, label="target +- 10 %")
    for r in series + extra:
        hh = np.asarray(r["history"])
        kind = _kind(r, local, cohesive)
        (ln,) = ax.plot(1e3 * hh[:, 0], hh[:, 1], ls=_LINESTYLE[kind], lw=1.2, label=f"D/h = {0.1 / r['h']:.1f}, {kind}")
        if r["onset"]:
            ax.plot(1e3 * 2 * 0.025 * r["onset"]["t"], r["onset"]["load"], "o", color=ln.get_color())
    lo = min(1e3 * np.asarray(r["history"])[-1, 0] for r in series) * 0.8
    ax.set(xlim=(lo, None), ylim=(0.7 * pf, 1.3 * pf), xlabel="jaw closure [mm]", ylabel="load P [N]",
           title="load (dots: first split)")
    ax.legend(fontsize=7)
    _disc_panel(axs[1], series[-1], "averaged")
    for ax, r in zip(axs[2:], extra):
        _disc_panel(ax, r, _kind(r, local, cohesive))
    fig.tight_layout()
    return fig


@case("validation_brazilian", "Brazilian disc (brazilian.toml): indirect tensile strength 2 P_max / (pi D t) vs "
      "fracture_stress and the crack on the loaded diameter, averaged stress measure on 3 meshes; the local "
      "criterion beside it",
      checks=[Check("strength_rel_err", 0.10,
                    "the benchmark's target (peak load over the first 1.5 ms of cracking), on the two finest "
                    "meshes of three (D/h = 10, 13.3); Hondros' solution for the jaws' 20-degree arc puts the "
                    "centre stress 4 % below 2 P / (pi D t), inside the bound"),
              Check("crack_offset_over_D", 0.05,
                    "the benchmark's target: the crack faces' area-weighted mean distance from the loaded "
                    "diameter, over D, same meshes"),
              ], quick=False)
def validation_brazilian(ctx: Context) -> Outcome:
    series = [brazilian_run(h) for h in BRAZIL_H]
    checked = [r for r in series if r["h"] <= BRAZIL_H_CHECKED]
    measured = {"strength_rel_err": max(abs(r["strength_ratio"] - 1.0) for r in checked),
                "crack_offset_over_D": max(r["crack_offset_over_D"] for r in checked)}
    local = brazilian_run(BRAZIL_H_CHECKED, {"averaging_radius": 0.0})  # the coarsest checked mesh: cost
    cohesive = brazilian_run(BRAZIL_H_CHECKED, {"cohesive": True})  # the averaged measure with cohesive faces
    return Outcome(measured=measured, details={"averaged": series, "local": local, "cohesive": cohesive},
                   figure=brazilian_figure(series, local, cohesive))


# ---- crack speed ---------------------------------------------------------------------------------------
#: crack-speed mesh series, element size h [m] (notched_strip.geo: 0.2 x 0.08 x 0.016 m): 1,123 and ~3,000 tets
SPEED_H = (0.012, 0.008)
#: window of the tip-speed fits [s]: at c_R the tip crosses five elements of h = 0.008 m in it
SPEED_WINDOW = 0.001
#: the crack line of notched_strip.geo (y = 0.04 m) and the half-width of the band its tip is looked for in [m]
CRACK_LINE_Y, CRACK_BAND = 0.04, 0.01


def rayleigh_speed(young: float, poisson: float, density: float) -> dict[str, float]:
    """Rayleigh wave speed: the root ``xi = c_R / c_s`` in (0, 1) of the Rayleigh equation.

    ``(2 - xi^2)^2 - 4 sqrt(1 - xi^2 c_s^2 / c_p^2) sqrt(1 - xi^2) = 0``
    (e.g. Freund, Dynamic Fracture Mechanics, 1990, §1.3), solved with
    :func:`scipy.optimize.brentq`; Viktorov's approximation
    ``xi = (0.862 + 1.14 nu) / (1 + nu)`` beside it.

    Returns
    -------
    dict
        ``c_p``, ``c_s``, ``c_R`` (exact root) and ``c_R_viktorov`` [m/s].
    """
    from scipy.optimize import brentq

    mu = young / (2 * (1 + poisson))
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    cp, cs = math.sqrt((lam + 2 * mu) / density), math.sqrt(mu / density)
    k2 = (cs / cp) ** 2

    def f(xi: float) -> float:
        return (2 - xi ** 2) ** 2 - 4 * math.sqrt(1 - xi ** 2 * k2) * math.sqrt(1 - xi ** 2)

    xi = brentq(f, 0.5, 1.0 - 1e-12, xtol=1e-14)  # f(0.5) > 0 > f(1 - eps) for 0 <= nu < 0.5
    return {"c_p": cp, "c_s": cs, "c_R": xi * cs, "c_R_viktorov": (0.862 + 1.14 * poisson) / (1 + poisson) * cs}


def tip_history(splits: list[tuple[float, float, float]]) -> np.ndarray:
    """Crack-tip history ``(k, 2)`` of (time, x): the splits in the crack band that advance the farthest x so far.

    ``splits`` are (time, x, y) of every split node (rest coordinates), in event order.
    """
    out, far = [], -math.inf
    for t, x, y in splits:
        if abs(y - CRACK_LINE_Y) <= CRACK_BAND and x > far:
            far = x
            out.append((t, x))
    return np.asarray(out, dtype=float).reshape(-1, 2)


def tip_speeds(tip: np.ndarray, window: float = SPEED_WINDOW) -> np.ndarray:
    """Tip speed ``(k, 2)`` of (window centre time, speed): least-squares slope of x(t) over sliding windows.

    Windows start at every tip advance; a window needs three advances, spanning at least half its length.
    """
    out = []
    for t0 in tip[:, 0]:
        sel = tip[(tip[:, 0] >= t0) & (tip[:, 0] <= t0 + window)]
        if len(sel) >= 3 and sel[-1, 0] - sel[0, 0] >= 0.5 * window:
            out.append((t0 + window / 2, float(np.polyfit(sel[:, 0], sel[:, 1], 1)[0])))
    return np.asarray(out, dtype=float).reshape(-1, 2)


def crack_speed_run(h: float, fracture: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``crack_speed.toml`` with element size ``h``; the split nodes' (time, x, y), tip history and speeds."""
    sim = quiet_build(scene_variant("crack_speed", mesh={"h": h}, fracture=fracture))
    while sim.state.t < sim.duration:
        sim.step(1)
    model = sim.model
    assert model is not None
    splits = [(e["time"], *sim.state.rest[e["node"]][:2].tolist()) for e in model.events if e.get("status") == "split"]
    tip = tip_history(splits)
    v = tip_speeds(tip)
    m = sim.material
    young = m.mu * (3 * m.lam + 2 * m.mu) / (m.lam + m.mu)
    waves = rayleigh_speed(young, m.lam / (2 * (m.lam + m.mu)), m.density)
    return {"h": h, "elements": int(model.initial_elements), "steps": sim.state.step, "splits": len(splits),
            "events": len(model.events), "split_events": splits, "tip": tip.tolist(), "speeds": v.tolist(),
            "max_speed": float(v[:, 1].max()) if len(v) else math.nan,
            "mean_speed": float((tip[-1, 1] - tip[0, 1]) / (tip[-1, 0] - tip[0, 0])) if len(tip) > 1 else math.nan,
            **waves}


def crack_speed_figure(series: list[dict[str, Any]], cohesive: list[dict[str, Any]] | None = None):
    """Tip position and tip speed against time per mesh with ``c_R`` drawn, and the split nodes of the finest.

    ``cohesive``: the same meshes with cohesive crack faces, drawn dashed (open markers) in the same colours.
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(15, 4.4))
    cr = series[0]["c_R"]
    runs = [(r, f"C{i}", False) for i, r in enumerate(series)] + [(r, f"C{i}", True) for i, r in enumerate(cohesive or [])]
    for r, colour, coh in runs:
        tip, v = np.asarray(r["tip"]).reshape(-1, 2), np.asarray(r["speeds"]).reshape(-1, 2)
        lab = f"h = {1e3 * r['h']:.0f} mm ({r['elements']} tets)" + (", cohesive" if coh else "")
        axs[0].step(1e3 * tip[:, 0], 1e3 * tip[:, 1], where="post", color=colour, ls="--" if coh else "-", label=lab)
        axs[1].plot(1e3 * v[:, 0], v[:, 1], "o", ms=3, color=colour, mfc="none" if coh else colour, label=lab)
    axs[0].set(xlabel="t [ms]", ylabel="tip x [mm]", title="crack tip (farthest split in the band)")
    axs[0].legend(fontsize=8)
    axs[1].axhline(cr, color="k", ls="--", lw=1, label=f"$c_R$ = {cr:.2f} m/s (Rayleigh root)")
    axs[1].axhline(series[0]["c_s"], color="0.5", ls=":", lw=1, label=f"$c_s$ = {series[0]['c_s']:.2f} m/s")
    axs[1].set(xlabel="t [ms] (window centre)", ylabel="tip speed [m/s]", ylim=(0, None),
               title=f"tip speed, {1e3 * SPEED_WINDOW:.0f} ms least-squares windows")
    axs[1].legend(fontsize=8)
    s = np.asarray(series[-1]["split_events"]).reshape(-1, 3)
    ax = axs[2]
    ax.plot([0, 0.03, 0], [0.037, 0.04, 0.043], "k", lw=1)
    ax.add_patch(plt.Rectangle((0, 0), 0.2, 0.08, fill=False, lw=0.8))
    sc = ax.scatter(s[:, 1], s[:, 2], c=1e3 * s[:, 0], s=8, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="split time [ms]")
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=f"split nodes, h = {1e3 * series[-1]['h']:.0f} mm")
    fig.tight_layout()
    return fig


@case("validation_crack_speed", "crack speed (crack_speed.toml): the tip speed of a crack running from a notch "
      "under a sudden stretch stays below the Rayleigh speed computed from E, nu, rho; 2 meshes",
      checks=[Check("max_speed_over_c_R", 1.0,
                    "the benchmark's target on every mesh: the largest 1 ms least-squares tip speed; a window "
                    "holds five elements of advance at c_R on the finer mesh, so the fit's quantisation is "
                    "well under the margin a crack at 0.5-0.7 c_R leaves", op="<="),
              Check("crack_reached_over_ligament", 0.5,
                    "the measurement needs a running crack: its tip must cross half the 0.17 m ligament "
                    "within the 8 ms run, on every mesh", op=">="),
              ], quick=True)
def validation_crack_speed(ctx: Context) -> Outcome:
    # quick: the coarsest mesh alone, without the cohesive runs (33 s CPU with numpy; the torsion variant 13 s)
    series = [crack_speed_run(h) for h in (SPEED_H[:1] if ctx.quick else SPEED_H)]
    measured = {"max_speed_over_c_R": max(r["max_speed"] / r["c_R"] for r in series),
                "crack_reached_over_ligament": min((max(x for _, x in r["tip"]) - 0.03) / 0.17 if r["tip"] else 0.0
                                                   for r in series)}
    if ctx.quick:
        return Outcome(measured=measured, details={"series": series})
    cohesive = [crack_speed_run(h, {"cohesive": True}) for h in SPEED_H]  # reported beside the checks
    return Outcome(measured=measured, details={"series": series, "cohesive": cohesive},
                   figure=crack_speed_figure(series, cohesive))


# ---- Kalthoff-Winkler impact ---------------------------------------------------------------------------
#: Kalthoff-Winkler mesh series, element size h [m] within 12 mm of the notch tip (kalthoff.geo grades it
#: to 3 h away from the tip, two layers through the thickness): 6,672, 12,486 and 23,466 tets
KALTHOFF_H = (0.002, 0.0014, 0.001)
#: the Kalthoff-Winkler checks bind on the meshes with h <= this: the two finest of three
KALTHOFF_H_CHECKED = 0.0014
#: the corner of the notch root the crack leaves from (x = a, y = c + w/2 of kalthoff.geo, rest) [m]
KALTHOFF_CORNER = (0.05, 0.0255)
#: the crack segment the initiation angle is measured over: split nodes this far from the corner [m]
#: (from the coarsest element size, so every mesh is measured over the same 2-10 mm of crack)
KALTHOFF_SEGMENT = (0.002, 0.010)
#: the run stops once a split node above the notch lies between these distances from the corner [m] (the
#: crack has crossed the segment; a split farther out is not this crack), or at this time [s]
KALTHOFF_STOP, KALTHOFF_T_MAX = (0.011, 0.015), 6.0e-5
#: the experiment's initiation angle [deg] (Kalthoff & Winkler 1988) and the benchmark's band about it
KALTHOFF_ANGLE, KALTHOFF_BAND = 70.0, 6.0


def segment_angle(points: np.ndarray, origin: tuple[float, float] = KALTHOFF_CORNER,
                  segment: tuple[float, float] = KALTHOFF_SEGMENT) -> dict[str, float]:
    """Direction [deg from +x] of the least-squares line through ``origin`` fitted to the points of a segment.

    The points (rest x, y; further columns ignored) above the notch line (``y >= origin[1]``) whose
    distance from ``origin`` lies in ``segment`` are kept; the line through ``origin`` that minimises
    their squared distances to it has the direction of the leading eigenvector of ``sum p p^T``
    (``p`` relative to ``origin``), taken with ``u_y >= 0``.

    Parameters
    ----------
    points : ndarray, shape (n, 2) or (n, 3)
        Split-node positions [m].
    origin : tuple of float
        The point the line passes through [m].
    segment : tuple of float
        Smallest and largest distance from ``origin`` of the points used [m].

    Returns
    -------
    dict
        ``angle_deg`` (NaN with fewer than two points), ``points`` (how many were used),
        ``rms_offset`` [m] (root-mean-square distance of those points from the line).
    """
    p = np.asarray(points, dtype=float).reshape(len(points), -1)[:, :2] - np.asarray(origin, dtype=float)
    r = np.hypot(p[:, 0], p[:, 1])
    p = p[(r >= segment[0]) & (r <= segment[1]) & (p[:, 1] >= 0.0)]
    if len(p) < 2:
        return {"angle_deg": math.nan, "points": int(len(p)), "rms_offset": math.nan}
    w, v = np.linalg.eigh(p.T @ p)
    u = v[:, -1] if v[1, -1] >= 0 else -v[:, -1]
    off = p @ np.array([-u[1], u[0]])
    return {"angle_deg": math.degrees(math.atan2(u[1], u[0])), "points": int(len(p)),
            "rms_offset": float(np.sqrt(np.mean(off ** 2)))}


def face_trace_angle(points: np.ndarray, tri: np.ndarray, origin: tuple[float, float] = KALTHOFF_CORNER,
                     segment: tuple[float, float] = KALTHOFF_SEGMENT) -> dict[str, float]:
    """Mean direction [deg from +x] of the crack faces' traces in the plate's plane, over a segment.

    A face's trace is its line of intersection with the plane z = const, at 90 deg to the in-plane part
    of its normal. Faces whose centroid (rest x, y) lies above the notch line within ``segment`` of
    ``origin`` are averaged as axial data (the doubled angle), each weighted by its area times the
    in-plane length of its unit normal (a face parallel to the plate has no trace).

    Returns
    -------
    dict
        ``angle_deg`` in [0, 180) (NaN without faces), ``faces`` (one side each counted once per side),
        ``area`` [m^2] of those faces (both sides).
    """
    if len(tri) == 0:
        return {"angle_deg": math.nan, "faces": 0, "area": 0.0}
    P = np.asarray(points, dtype=float)[tri]
    c = P.mean(axis=1)[:, :2] - np.asarray(origin, dtype=float)
    r = np.hypot(c[:, 0], c[:, 1])
    keep = (r >= segment[0]) & (r <= segment[1]) & (c[:, 1] >= 0.0)
    cr = np.cross(P[keep, 1] - P[keep, 0], P[keep, 2] - P[keep, 0])  # 2 x area x unit normal
    if not keep.any():
        return {"angle_deg": math.nan, "faces": 0, "area": 0.0}
    wgt = 0.5 * np.hypot(cr[:, 0], cr[:, 1])
    trace = np.arctan2(cr[:, 0], -cr[:, 1])  # direction (-n_y, n_x) of the trace
    z = (wgt * np.exp(2j * trace)).sum()
    return {"angle_deg": float(np.degrees(np.angle(z) / 2) % 180.0), "faces": int(keep.sum()),
            "area": float(0.5 * np.linalg.norm(cr, axis=1).sum())}


def _crack_reach(splits: np.ndarray) -> float:
    """Farthest distance [m] from the notch root's corner of the split nodes (rows: t, x, y, z) above the notch
    line and within :data:`KALTHOFF_STOP`'s outer radius (0 without any)."""
    d = np.asarray(splits, dtype=float).reshape(-1, 4)[:, 1:3] - np.asarray(KALTHOFF_CORNER)
    r = np.hypot(d[:, 0], d[:, 1])[(d[:, 1] >= 0) & (np.hypot(d[:, 0], d[:, 1]) <= KALTHOFF_STOP[1])]
    return float(r.max()) if len(r) else 0.0


def kalthoff_run(h: float, fracture: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``kalthoff.toml`` with tip element size ``h`` until the crack above the notch is 11 mm long (or 60 us).

    Returns the onset (time of the first split), every split's (time, rest x, y, z), the initiation
    angle of the split nodes 2-10 mm from the notch root's corner (:func:`segment_angle`) and of the
    crack faces there (:func:`face_trace_angle`), the splits not counted (below the notch line or
    farther than 10 mm) and the cost.
    """
    import time

    cpu = time.process_time()
    sim = quiet_build(scene_variant("kalthoff", mesh={"h": h}, fracture=fracture))
    model = sim.model
    assert model is not None
    corner = np.asarray(KALTHOFF_CORNER)
    splits: list[list[float]] = []
    seen = 0
    while sim.state.t < KALTHOFF_T_MAX:
        sim.step(1)
        new = [e for e in model.events[seen:] if e.get("status") == "split"]
        seen = len(model.events)
        splits += [[float(e["time"]), *sim.state.rest[e["node"]].tolist()] for e in new]
        if new and _crack_reach(np.asarray(splits[-len(new):])) >= KALTHOFF_STOP[0]:
            break
    s = np.asarray(splits, dtype=float).reshape(-1, 4)
    path = segment_angle(s[:, 1:3])
    faces = face_trace_angle(sim.state.rest, model.crack_faces(sim.state))
    rel = s[:, 1:3] - corner
    counted = (np.hypot(rel[:, 0], rel[:, 1]) <= KALTHOFF_SEGMENT[1]) & (rel[:, 1] >= 0)
    return {"h": h, "cohesive": bool((fracture or {}).get("cohesive", False)),
            "elements": int(model.initial_elements), "steps": sim.state.step, "t_end": sim.state.t,
            "onset_t": float(s[0, 0]) if len(s) else math.nan, "splits": len(s), "events": len(model.events),
            "split_events": s.tolist(), "path": path, "faces": faces,
            "splits_elsewhere": int((~counted).sum()),
            "reach_mm": 1e3 * _crack_reach(s), "cpu_s": time.process_time() - cpu}


def _kalthoff_panel(ax, runs: list[dict[str, Any]], title: str) -> None:
    """Split nodes near the notch tip per mesh, the notch, the 70-deg line and the 64-76-deg band."""
    from matplotlib.patches import Rectangle

    a, c, w = 0.05, 0.025, 0.001  # kalthoff.geo's notch
    ax.add_patch(Rectangle((1e3 * (a - 0.03), 1e3 * (c - w / 2)), 30, 1e3 * w, color="0.6"))
    x0, y0 = (1e3 * v for v in KALTHOFF_CORNER)
    for ang, ls in ((KALTHOFF_ANGLE, "--"), (KALTHOFF_ANGLE - KALTHOFF_BAND, ":"), (KALTHOFF_ANGLE + KALTHOFF_BAND, ":")):
        t = math.radians(ang)
        ax.plot([x0, x0 + 20 * math.cos(t)], [y0, y0 + 20 * math.sin(t)], "k", ls=ls, lw=0.9)
    th = np.linspace(0, math.pi, 60)
    for rr in KALTHOFF_SEGMENT:
        ax.plot(x0 + 1e3 * rr * np.cos(th), y0 + 1e3 * rr * np.sin(th), color="0.75", lw=0.6)
    for r, mk in zip(runs, "os^"):
        s = np.asarray(r["split_events"]).reshape(-1, 4)
        (ln,) = ax.plot(1e3 * s[:, 1], 1e3 * s[:, 2], mk, ms=3.5, mfc="none",
                        label=f"h = {1e3 * r['h']:.1f} mm: {r['path']['angle_deg']:.1f} deg")
        t = math.radians(r["path"]["angle_deg"]) if math.isfinite(r["path"]["angle_deg"]) else math.nan
        ax.plot([x0, x0 + 10 * math.cos(t)], [y0, y0 + 10 * math.sin(t)], color=ln.get_color(), lw=1.5)
    ax.set(xlim=(40, 65), ylim=(20, 45), aspect="equal", xlabel="x [mm]", ylabel="y [mm]", title=title)
    ax.legend(fontsize=7, loc="upper left")


def kalthoff_figure(free: list[dict[str, Any]], cohesive: list[dict[str, Any]]):
    """Split nodes near the tip (free faces, cohesive faces) against the 70-deg line, and the angle per mesh."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(15, 4.8))
    _kalthoff_panel(axs[0], free, "free crack faces: split nodes (rest), fitted lines")
    _kalthoff_panel(axs[1], cohesive, "cohesive faces (G_c = 22.13 kJ/m^2)")
    ax = axs[2]
    ax.axhspan(KALTHOFF_ANGLE - KALTHOFF_BAND, KALTHOFF_ANGLE + KALTHOFF_BAND, color="0.9", label="target 64-76 deg")
    ax.axhline(KALTHOFF_ANGLE, color="k", ls="--", lw=1, label="experiment, 70 deg")
    for runs, lab, col in ((free, "free", "tab:blue"), (cohesive, "cohesive", "tab:red")):
        hh = [1e3 * r["h"] for r in runs]
        ax.plot(hh, [r["path"]["angle_deg"] for r in runs], "o-", color=col, label=f"{lab}: split nodes 2-10 mm")
        ax.plot(hh, [r["faces"]["angle_deg"] for r in runs], "s:", color=col, mfc="none",
                label=f"{lab}: crack-face traces")
    ax.set(xlabel="h at the notch tip [mm]", ylabel="initiation angle to the notch line [deg]", ylim=(50, 90),
           xlim=(2.2, 0.8), title="angle per mesh (checked: cohesive, h <= 1.4 mm)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


@case("validation_kalthoff", "Kalthoff-Winkler impact (kalthoff.toml): the crack's initiation angle to the notch "
      "line, 2-10 mm from the notch root, against the experiment's 70 deg; cohesive faces (G_c) on 3 meshes, "
      "free faces beside them",
      checks=[Check("initiation_angle_err_deg", KALTHOFF_BAND,
                    "the benchmark's target 64-76 deg on the two finest meshes of three (h = 1.4, 1 mm at the "
                    "tip), with the cohesive faces: the references pose the benchmark through G_c. The angle is "
                    "the least-squares line through the notch root's corner fitted to the split nodes 2-10 mm "
                    "from it (segment_angle); a node snaps to within about h / 2 of the path, which tilts a "
                    "10 mm chord by at most ~3 deg at h = 1 mm, inside the band"),
              Check("crack_reached_mm", 10.0,
                    "the measurement needs a crack through the whole 2-10 mm segment above the notch "
                    "(farthest split node from the corner), on every checked mesh", op=">="),
              ], quick=False)
def validation_kalthoff(ctx: Context) -> Outcome:
    # no quick variant: on the coarsest mesh (h = 2 mm, the only one within the quick budget's reach) the
    # cohesive crack leaves at 61.6 deg, outside the band the quick run would have to meet, and its run
    # costs 23 s CPU with numba, 2-3 times that with numpy (paper/report.md §5)
    hs = list(KALTHOFF_H)
    cohesive = [kalthoff_run(h, {"cohesive": True}) for h in hs]
    checked = [r for r in cohesive if r["h"] <= KALTHOFF_H_CHECKED]
    measured = {"initiation_angle_err_deg": max(abs(r["path"]["angle_deg"] - KALTHOFF_ANGLE) for r in checked),
                "crack_reached_mm": min(1e3 * _crack_reach(np.asarray(r["split_events"])) for r in checked)}
    free = [kalthoff_run(h) for h in hs]
    return Outcome(measured=measured, details={"cohesive": cohesive, "free": free},
                   figure=kalthoff_figure(free, cohesive))
