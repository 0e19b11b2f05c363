"""Single-edge-notched plate in slow mode-I tension: grip force, crack and fragments against mesh size.

The scene ``verification/validation/sent.toml`` (plate 0.24 x 0.1 x 0.04 m, a
straight slot a = 0.05 m deep from the long edge at mid-length, clamped grips
pulling along x at 0.04 m/s each, demo_brittle, ``fracture_stress`` 1e5 Pa,
criterion ``"stress"``) on gmsh meshes of ``verification/validation/notched_plate.geo`` with
uniform element sizes ``h`` (:data:`LEVELS`, 18 to 7 mm). Measured per run
(:func:`run_level`):

* grip force [N]: the mean pull of the two grips, from the energy ledger's
  constraint work (docs/method.md §12: the reaction ``r = M (v_{n+1} - v_n)/dt
  - f`` of the driven components, whose work over a step is
  ``dt/2 r . (v_n + v_{n+1})``): with the two grips moving at ``+-v_g`` along x
  the step's increment of ``constraint_work`` divided by ``dt (v_R - v_L)`` is
  the mean grip force of the step. Its history gives the *first-crack* force
  (the step before the first split) and the *peak* force; it is checked once
  per run against minus the internal forces on the right grip's nodes
  (``ledger_vs_internal_rel``);
* crack area (one side, rest configuration: every crack face as
  ``summary.json`` counts it; with cohesive faces the open ones, past ``delta_c``, and the
  inserted area beside it) over the ligament ``(W - a) B = 2e-3 m^2``; the area-weighted mean angle
  between the crack normals and the load axis x and the fraction of the crack
  area within 15 degrees of mode I;
* fragments: all, and those above 1 % of the volume; with cohesive faces the pieces that neither
  uncracked material nor a face pair still carrying traction joins (docs/method.md §18.8), and the
  pieces of the cut mesh alone beside them (``fragments_cut``);
* the energy ledger's terms at the end (dissipation, balance; with the
  cohesive model the cohesive dissipation per unit crack area);
* cost: steps, wall time, mean time per step, the load average of the machine.

A run stops at the scene's duration or :data:`STOP_AFTER` seconds after the
two grips first hold different fragments (:data:`STOP_AFTER_COHESIVE` with
cohesive faces, counted from the step no face pair carries traction between
the grips' pieces any more); the grip force itself never settles, since each released
half rings with the elastic energy it held.

``cohesive=True`` switches on the cohesive crack faces of the fracture-energy
model (``[fracture] cohesive = true``, material ``fracture_energy``
= ``G_c``); a build without them refuses the switch with its own parameter
error. :func:`lefm_estimate` is the linear-elastic fracture mechanics peak load
of the benchmark: ``K_I = sigma sqrt(pi a) f(a/W) = K_Ic = sqrt(E' G_c)``.

Run: ``python -m ductile_verification.studies.notched_plate [--h H ...] [--criterion force]
[--cohesive] [-o OUT.json]`` (one JSON line per mesh as soon as it is done).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ductile import element as el
from ductile.errors import TopologyError
from ductile.fracture.fragments import fragments
from ductile.meshing import from_geo
from ductile.scene import build_simulation, load_scene


__all__ = ["SCENE", "GEO", "LEVELS", "PLATE", "G_C", "tada_f", "brown_srawley_f", "lefm_estimate",
           "clamped_geometry_factor", "crack_plane",
           "run_level", "run_series", "face_angles"]

#: the scene (``ductile_verification/validation/sent.toml`` in a wheel)
SCENE = Path(__file__).resolve().parent.parent / "validation" / "sent.toml"
#: the geometry, beside the scene (``ductile_verification/validation`` in a wheel)
GEO = SCENE.parent / "notched_plate.geo"
#: element sizes of the mesh series [m]
LEVELS = (0.018, 0.013, 0.01, 0.007)
#: length between the grips, width W, thickness B, notch depth a [m] (notched_plate.geo)
PLATE = {"L": 0.24, "W": 0.1, "B": 0.04, "a": 0.05}
#: fracture energy of the cohesive runs [J/m^2] (the fracture-energy model's mode-I study)
G_C = 100.0
#: load axis (the grips pull along x; mode I has crack normals along it)
AXIS = np.array([1.0, 0.0, 0.0])
#: crack area within this angle [deg] of mode I counts as mode I
MODE_I_ANGLE = 15.0
#: a run ends this long [s] after the grips first hold different fragments (about one axial period of
#: the plate, 6.8 ms: the halves' release waves have crossed them, late chips are counted) ...
STOP_AFTER = 0.007
#: ... or, with cohesive faces, this long [s] after no face pair carries traction between the grips'
#: pieces any more: at the grips' 0.08 m/s, 1.6 mm more grip opening (the critical opening 2 G_c / sigma_f
#: is 2 mm), for the faces off that path to open and late chips to come off
STOP_AFTER_COHESIVE = 0.02
#: the ledger's grip force is checked against the internal forces once, at this time [s] (after the ramp)
CHECK_TIME = 0.015
#: steps between the checks of the stop rule
CHUNK = 50


def tada_f(alpha: float) -> float:
    """Geometry factor of a single edge crack in a strip in remote tension, ends free to rotate.

    ``f = sqrt(tan(b)/b) (0.752 + 2.02 alpha + 0.37 (1 - sin b)^3) / cos b``
    with ``b = pi alpha / 2``, ``alpha = a / W`` (Tada 1973, as given in Tada,
    Paris & Irwin, The Stress Analysis of Cracks Handbook, 3rd ed. 2000;
    stated accuracy better than 0.5 % for any ``a / W``), so that
    ``K_I = sigma sqrt(pi a) f`` with the gross stress ``sigma = P / (B W)``.
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"a / W must lie in (0, 1), got {alpha}")
    b = math.pi * alpha / 2
    return math.sqrt(math.tan(b) / b) * (0.752 + 2.02 * alpha + 0.37 * (1 - math.sin(b)) ** 3) / math.cos(b)


def brown_srawley_f(alpha: float) -> float:
    """Brown & Srawley's fit ``1.12 - 0.231 alpha + 10.55 alpha^2 - 21.72 alpha^3 + 30.39 alpha^4``.

    The same configuration as :func:`tada_f` (boundary collocation of Gross,
    Srawley & Brown, NASA TN D-2395, 1964; fit in Brown & Srawley, ASTM STP 410,
    1966), valid to 0.5 % for ``a / W <= 0.6``: an independent check of the
    Tada factor in that range.
    """
    if not 0.0 < alpha <= 0.6:
        raise ValueError(f"the Brown-Srawley fit holds for 0 < a / W <= 0.6, got {alpha}")
    return 1.12 - 0.231 * alpha + 10.55 * alpha**2 - 21.72 * alpha**3 + 30.39 * alpha**4


def lefm_estimate(young: float, poisson: float, fracture_energy: float, fracture_stress: float,
                  plate: dict[str, float] | None = None, f: float | None = None,
                  f_source: str | None = None) -> dict[str, Any]:
    """LEFM peak load of the notched plate: ``P = K_Ic B W / (sqrt(pi a) f(a/W))``, ``K_Ic = sqrt(E' G_c)``.

    Parameters
    ----------
    young, poisson : float
        Elastic constants [Pa], [-].
    fracture_energy : float
        ``G_c`` [J/m^2].
    fracture_stress : float
        Cohesive strength ``sigma_c`` [Pa] (for the cohesive zone length).
    plate : dict, optional
        ``W``, ``B``, ``a`` [m] (default :data:`PLATE`).
    f, f_source : float and str, optional
        Another geometry factor and where it comes from (default: Tada's, :func:`tada_f`), e.g. that of
        the clamped plate from :func:`clamped_geometry_factor`.

    Returns
    -------
    dict
        ``f`` (Tada) and ``f_brown_srawley``, and for ``E' = E`` (plane
        stress, the value used: the cohesive zone is longer than the plate is
        thick, so the crack front is not constrained through the thickness)
        and ``E' = E / (1 - nu^2)`` (plane strain, for the bracket):
        ``K_Ic`` [Pa m^0.5], ``peak_force`` [N], the cohesive zone length
        ``l_cz = E' G_c / sigma_c^2`` [m] and its ratio to the ligament ``W - a``.
    """
    p = dict(PLATE if plate is None else plate)
    alpha = p["a"] / p["W"]
    if f is None:
        f = tada_f(alpha)
        f_source = ("Tada 1973 (Tada, Paris & Irwin handbook, 3rd ed. 2000), remote tension, ends free to rotate; "
                    "clamped grips lower f and raise the peak load")
    out: dict[str, Any] = {"a_over_W": alpha, "f": f, "f_brown_srawley": brown_srawley_f(alpha),
                           "f_source": f_source}
    for name, e_prime in (("plane_stress", young), ("plane_strain", young / (1 - poisson**2))):
        k_ic = math.sqrt(e_prime * fracture_energy)
        l_cz = e_prime * fracture_energy / fracture_stress**2
        out[name] = {"E_prime": e_prime, "K_Ic": k_ic,
                     "peak_force": k_ic * p["B"] * p["W"] / (math.sqrt(math.pi * p["a"]) * f),
                     "cohesive_zone": l_cz, "cohesive_zone_over_ligament": l_cz / (p["W"] - p["a"])}
    return out


def clamped_geometry_factor(slot: float = 0.002) -> dict[str, float]:
    """``f`` of this plate with its clamped grips, 2D plane stress, from the compliance with scikit-fem.

    :func:`verification.references.sent_compliance.geometry_factor` (P2 triangles, Irwin-Kies); the
    plate's own slot width by default. A few seconds of one core (3 solves of about 30 000 unknowns).
    """
    from ..references.sent_compliance import geometry_factor

    return geometry_factor(PLATE["a"], "clamped", length=PLATE["L"], width=PLATE["W"], thickness=PLATE["B"],
                           slot=slot)


def face_angles(points: np.ndarray, tri: np.ndarray, axis: np.ndarray = AXIS) -> tuple[np.ndarray, np.ndarray]:
    """Areas [m^2] and angles [deg] between the normals of triangles ``tri`` and ``axis`` (unsigned lines)."""
    av = el.triangle_area_vectors(np.asarray(points, dtype=float)[tri])
    area = np.linalg.norm(av, axis=1)
    cos = np.abs(av @ (axis / np.linalg.norm(axis))) / np.maximum(area, 1e-300)
    return area, np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def crack_plane(points: np.ndarray, tri: np.ndarray, weight: np.ndarray, axis: np.ndarray = AXIS
                ) -> dict[str, float]:
    """The plane fitted to a crack surface, and how far the surface strays from it.

    The least-squares plane through the triangles' centroids, weighted by area times ``weight`` (the
    fraction of a face that is open): its normal is the eigenvector of the smallest eigenvalue of the
    weighted covariance of the centroids. Returns ``angle_deg`` (its normal against ``axis``, an unsigned
    line) and ``rms_m`` (the weighted root-mean-square distance of the centroids from it). Facet normals
    keep the tilt of the mesh's snapped cuts at every mesh size (``face_angles``); the fitted plane and the
    distance of the surface from it are what converge when the crack converges to a plane. NaN without area.
    """
    tri = np.asarray(tri)
    area, _ = face_angles(points, tri, axis)
    w = area * np.asarray(weight, dtype=float)
    if not len(tri) or w.sum() <= 0:
        return {"angle_deg": math.nan, "rms_m": math.nan}
    c = np.asarray(points, dtype=float)[tri].mean(axis=1)
    mean = (w[:, None] * c).sum(axis=0) / w.sum()
    cov = ((w[:, None] * (c - mean)).T @ (c - mean)) / w.sum()
    val, vec = np.linalg.eigh(cov)
    n = vec[:, 0]
    cos = abs(float(n @ axis)) / float(np.linalg.norm(axis))
    return {"angle_deg": math.degrees(math.acos(min(1.0, cos))), "rms_m": math.sqrt(max(float(val[0]), 0.0))}


class _GripForce:
    """Step hook: the mean grip force of every step from the ledger's constraint work (module docstring)."""

    def __init__(self, sim) -> None:
        self.left = next(c for c in sim.conditions if c.name == "left_grip")
        self.right = next(c for c in sim.conditions if c.name == "right_grip")
        self.w, self.t = 0.0, 0.0
        self.rows: list[tuple[float, float, float]] = []  # (t, grip opening [m], force [N])
        self.first: dict[str, Any] = {}
        self.opening = 0.0

    def __call__(self, sim, kind: str, info: dict) -> None:
        if kind == "fracture" and not self.first:
            split = [e for e in info.get("events", []) if e.get("status") == "split"]
            if split:  # the force of the step before: this step's ledger entry is not booked yet
                f = self.rows[-1][2] if self.rows else math.nan
                self.first.update(t=info["t"], step=info["step"], force=f, opening=self.opening,
                                  node_rest=[float(c) for c in sim.state.rest[int(split[0]["node"])]],
                                  eigenvalue=float(split[0]["eigenvalue"]), normal=list(split[0]["normal"]))
            return
        if kind != "step":
            return
        t, w = float(info["t"]), float(sim.ledger.acc["constraint_work"])
        tm = 0.5 * (self.t + t)
        dv = float(self.right.velocity(tm)[0] - self.left.velocity(tm)[0])
        self.opening += dv * (t - self.t)
        if dv > 0 and t > self.t:
            self.rows.append((t, self.opening, (w - self.w) / ((t - self.t) * dv)))
        self.w, self.t = w, t


def _internal_grip_force(sim) -> float:
    """Minus the x internal force summed over the right grip's nodes [N] (the reaction at constant velocity)."""
    es = sim.evaluate(split=False)
    f = el.scatter(es.forces, sim.state.tets, sim.state.n_nodes)
    return float(-f[np.flatnonzero(sim.state.mask("xmax")), 0].sum())


def build(h: float, criterion: str = "stress", cohesive: bool = False, fracture_energy: float = G_C,
          toughness: float | None = None, averaging_radius: float | None = None, backend: str | None = None):
    """The scene's simulation on the mesh of size ``h``, with the switches of the study."""
    sc = load_scene(SCENE)
    fr = dict(sc.data["fracture"], criterion=criterion)
    mat = sc.data["material_object"]
    if criterion == "force":
        if toughness is None:
            raise ValueError("criterion 'force' needs a toughness [N]")
        mat = mat.with_(toughness=toughness)
    if averaging_radius is not None:
        fr["averaging_radius"] = averaging_radius
    fr["cohesive"] = bool(cohesive)  # the scene ships with the fracture-energy model on
    if not cohesive:
        fr.pop("shielding_radius", None)  # measured from cohesive faces: the free-face runs have none
    if cohesive:
        mat = mat.with_(fracture_energy=fracture_energy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # CoarseMeshWarning: 0.04 m thick at h = 18 mm is the series' choice
        mesh = from_geo(str(GEO), h)
    sc.data["material_object"] = mat
    extra = {} if backend is None else {"backend": backend}
    return build_simulation(sc, mesh=mesh, fracture=fr, **extra)


def _fragments(sim) -> dict[str, Any]:
    """The pieces of the plate: elements joined by shared faces and, with cohesive faces, by the face
    pairs that still carry traction (``FractureModel.cohesive_bonds``, docs/method.md §18.8)."""
    return fragments(sim.state, bonds=sim.model.cohesive_bonds(sim.state))


def _separated(sim, bonded: bool = True) -> bool:
    """Whether the two grips hold different fragments: no path of elements between them through shared
    faces or (``bonded``, with cohesive faces) through face pairs that still carry traction."""
    s = sim.state
    fid = (_fragments(sim) if bonded else fragments(s))["id"]
    left = np.isin(s.tets, np.flatnonzero(s.mask("xmin"))).any(axis=1)
    right = np.isin(s.tets, np.flatnonzero(s.mask("xmax"))).any(axis=1)
    return not np.intersect1d(fid[left], fid[right]).size


def _advance(sim, hook: _GripForce, stop_after: float, after_first_crack: float | None = None
             ) -> tuple[str, float, float, float]:
    """Step until the scene's duration, ``stop_after`` past the separation of the grips or
    ``after_first_crack`` past the first split (when given).

    Returns the error (or ''), the relative difference of the ledger's grip force from the internal
    forces on the right grip (once, after the ramp), the time the grips separated and the time the
    mesh was first cut between them (NaN: never; the same time without cohesive faces).
    """
    check, t_sep, t_cut, n_events = math.nan, math.nan, math.nan, 0
    try:
        while sim.state.t < sim.duration * (1 - 1e-12):
            sim.step(CHUNK)
            if math.isnan(check) and sim.state.t > CHECK_TIME:
                check = abs(_internal_grip_force(sim) / hook.rows[-1][2] - 1.0)
            # the mesh is cut only in steps with events; a cohesive face pair lets go without one, so once
            # the mesh is cut between the grips their separation is looked for every chunk
            if math.isnan(t_sep) and (len(sim.model.events) > n_events or not math.isnan(t_cut)):
                n_events = len(sim.model.events)
                if math.isnan(t_cut) and _separated(sim, bonded=False):
                    t_cut = sim.state.t
                if not math.isnan(t_cut) and (sim.cohesive is None or _separated(sim)):
                    t_sep = sim.state.t
            if sim.state.t - t_sep >= stop_after:
                break
            if after_first_crack is not None and hook.first and sim.state.t - hook.first["t"] >= after_first_crack:
                break
    except Exception as e:  # reported: the run's row carries the message, the case fails on "completed"
        return f"{type(e).__name__}: {e}", check, t_sep, t_cut
    return "", check, t_sep, t_cut


def _open_faces(sim) -> tuple[np.ndarray, np.ndarray]:
    """With cohesive faces: the crack faces and, per face, the fraction of its points past ``delta_c`` (the
    open, traction-free crack, ``CohesiveInterface.areas``); faces still bonded carry the stress like the
    material around them and are not crack. Without: every crack face, weight 1."""
    s, m = sim.state, sim.model
    if sim.cohesive is None:
        tri = m.crack_faces(s)
        return tri, np.ones(len(tri))
    ifc = sim.cohesive
    return ifc.faces, (ifc.kappa >= ifc.law.delta_c).reshape(-1, 3).mean(axis=1)


def _measure(sim, hook: _GripForce) -> dict[str, Any]:
    """Crack, fragments and energy at the end of a run (with cohesive faces: the open crack, and the
    inserted area beside it)."""
    s, m = sim.state, sim.model
    tri, open_ = _open_faces(sim)
    area, ang = face_angles(s.rest, tri)
    inserted = float(area.sum() / 2)  # both sides are listed: one side's area
    plane = crack_plane(s.rest, tri, open_)
    area = area * open_
    crack = {"faces": int(len(tri) // 2), "area": float(area.sum() / 2),
             "angle_deg": float((ang * area).sum() / area.sum()) if area.sum() > 0 else math.nan}
    lig = (PLATE["W"] - PLATE["a"]) * PLATE["B"]
    cut = fragments(s)
    try:
        fr = _fragments(sim)
    except TopologyError:  # a run stopped by an error between a mesh change and the faces' rebuild
        fr = cut
    vol, vol_cut = fr["volume"] / fr["volume"].sum(), cut["volume"] / cut["volume"].sum()
    energy = sim.energy()
    dissipation = sum(v for k, v in energy.items() if k.endswith("dissipation"))
    coh = energy.get("cohesive_dissipation", math.nan)
    f = np.array([r[2] for r in hook.rows])
    k = int(np.argmax(f)) if len(f) else 0
    return {"peak_force": float(f[k]) if len(f) else math.nan,
            "peak_opening": float(hook.rows[k][1]) if len(f) else math.nan,
            "crack_area": crack["area"], "crack_area_over_ligament": crack["area"] / lig,
            "inserted_area_over_ligament": inserted / lig,
            "crack_faces": crack["faces"], "mean_angle_deg": crack["angle_deg"],
            "plane_angle_deg": plane["angle_deg"], "plane_rms_m": plane["rms_m"],
            "within_15_deg": float(area[ang <= MODE_I_ANGLE].sum() / area.sum()) if len(area) else math.nan,
            "fragments": int(fr["count"]), "fragments_over_1pct": int(np.sum(vol > 0.01)),
            "fragments_cut": int(cut["count"]), "fragments_cut_over_1pct": int(np.sum(vol_cut > 0.01)),
            "energy": {k2: float(v) for k2, v in energy.items() if k2 not in ("step", "t")},
            "dissipation": float(dissipation),
            "balance_over_dissipation": abs(float(energy["balance"])) / dissipation if dissipation > 0 else math.nan,
            "cohesive_dissipation_per_area": coh / crack["area"] if crack["area"] > 0 else math.nan,
            "splits": sum(e.get("kind") == "fracture" and e.get("status") == "split" for e in m.events),
            "elements_after": int(s.n_elements), "nodes_after": int(s.n_nodes)}


def run_level(h: float, criterion: str = "stress", cohesive: bool = False, fracture_energy: float = G_C,
              toughness: float | None = None, averaging_radius: float | None = None,
              backend: str | None = None, history_every: int = 20,
              after_first_crack: float | None = None) -> dict[str, Any]:
    """One run of the scene on the mesh of size ``h``; the figures of the module docstring.

    ``history_every``: keep every that many steps of the force history (``history``: t, grip opening, force).
    ``after_first_crack``: end the run this long [s] after the first split (an onset-and-peak run: its crack
    and fragment figures are those of that moment, ``truncated`` true).
    """
    sim = build(h, criterion, cohesive, fracture_energy, toughness, averaging_radius, backend)
    hook = _GripForce(sim)
    sim.hooks.append(hook)
    n0, dt0 = int(sim.state.n_elements), float(sim.dt)
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    error, check, t_sep, t_cut = _advance(sim, hook, STOP_AFTER_COHESIVE if cohesive else STOP_AFTER,
                                          after_first_crack)
    wall = time.perf_counter() - t0
    row: dict[str, Any] = {"h": h, "criterion": criterion, "cohesive": cohesive, "elements": n0, "dt0": dt0,
                           "first_crack_force": hook.first.get("force", math.nan), "first_crack": hook.first,
                           **_measure(sim, hook), "ledger_vs_internal_rel": check, "t_separated": t_sep,
                           "t_cut": t_cut,
                           "t_end": float(sim.state.t), "steps": int(sim.state.step), "wall_s": wall,
                           "ms_per_step": 1e3 * wall / max(1, sim.state.step),
                           "load_average": [load0, os.getloadavg()[0]], "backend": sim.backend,
                           "completed": not error, "error": error,
                           "truncated": after_first_crack is not None}
    row["history"] = [list(r) for r in hook.rows[::history_every]]
    return row


def run_series(levels=LEVELS, criterion: str = "stress", cohesive: bool = False, fracture_energy: float = G_C,
               toughness: float | None = None, averaging_radius: float | None = None,
               backend: str | None = None, out=None, after_first_crack: float | None = None
               ) -> list[dict[str, Any]]:
    """:func:`run_level` on each mesh size in turn (a plain loop: each run uses one core).

    ``toughness=None`` with criterion ``"force"``: the eigenvalue of the first split of a stress run on
    the coarsest mesh (the same first crack there, as in the first measurement of this study on another plate).
    ``out``: a callable given each row as it is done (e.g. print).
    """
    if criterion == "force" and toughness is None:
        toughness = run_level(max(levels), "stress", backend=backend)["first_crack"]["eigenvalue"]
    rows = []
    for h in levels:
        rows.append(run_level(h, criterion, cohesive, fracture_energy, toughness, averaging_radius, backend,
                              after_first_crack=after_first_crack))
        if out is not None:
            out(rows[-1])
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", nargs="*", type=float, default=list(LEVELS))
    ap.add_argument("--criterion", choices=("stress", "force"), default="stress")
    ap.add_argument("--cohesive", action="store_true", help="cohesive crack faces with fracture_energy = G_c")
    ap.add_argument("--toughness", type=float, default=None, help="criterion force: toughness [N]")
    ap.add_argument("--averaging-radius", type=float, default=None)
    ap.add_argument("--backend", default=None)
    ap.add_argument("--after-first-crack", type=float, default=None,
                    help="end each run this long [s] after its first split (onset and peak only)")
    ap.add_argument("-o", "--out", default=None)
    args = ap.parse_args(argv)
    sc = load_scene(SCENE)
    mat = sc.data["material_object"]
    lefm = lefm_estimate(mat.young, mat.poisson, G_C, mat.fracture_stress)
    print(json.dumps({"lefm": lefm}), flush=True)
    rows = run_series(args.h, args.criterion, args.cohesive, G_C, args.toughness, args.averaging_radius,
                      args.backend, out=lambda r: print(json.dumps({k: v for k, v in r.items() if k != "history"}),
                                                        flush=True), after_first_crack=args.after_first_crack)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump({"lefm": lefm, "levels": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
