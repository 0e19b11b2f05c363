"""Mode-I convergence of fracture on the single-edge-notched plate (``verification/validation/sent.toml``).

``notched_plate_convergence``: the notched plate (0.24 x 0.1 x 0.04 m, slot
0.05 m deep, clamped grips pulling slowly along x, demo_brittle,
``fracture_stress`` 1e5 Pa, criterion ``"stress"``) on four gmsh meshes of
``verification/validation/notched_plate.geo`` (h = 18, 13, 10, 7 mm), measured by
:mod:`verification.studies.notched_plate`. The checks are the mode-I targets
of the fracture-energy model (cohesive crack faces, docs/method.md §16): with
a fracture energy the peak grip force, the crack (one plane through the
ligament, normal along the load) and its dissipation (``G_c`` per unit area)
must converge under refinement. :data:`COHESIVE` is the switch: off, the case
runs the papers' model, which has no fracture energy, and fails the targets
(the crack roughens and fragments as h falls, and nothing dissipates
``G_c``): the case reports by how much. The LEFM peak load of the benchmark
(:func:`verification.studies.notched_plate.lefm_estimate`, ``G_c = 100 J/m^2``)
is in the details, beside the measured peaks.
"""

from __future__ import annotations

import math

import numpy as np

from ..registry import Check, Context, Outcome, case
from ..studies import notched_plate as study

#: the cohesive crack faces of the fracture-energy model (``[fracture] cohesive = true``, material
#: ``fracture_energy = study.G_C``); False runs the papers' model
COHESIVE = True
#: averaging radius of the stress criterion [m] (None: the scene's, 0 = the local criterion)
AVERAGING_RADIUS: float | None = None


def _figure(rows: list[dict], lefm: dict, lefm_clamped: dict):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        hist = np.array(r["history"]) if r["history"] else np.zeros((0, 3))
        ax.plot(1e3 * hist[:, 1], hist[:, 2], lw=1, label=f"h = {1e3 * r['h']:g} mm: peak {r['peak_force']:.0f} N")
    for est, what, color in ((lefm, "Tada f, free ends", "gray"), (lefm_clamped, "clamped f", "black")):
        ax.axhline(est["plane_stress"]["peak_force"], color=color, ls="--",
                   label=f"LEFM ({what} = {est['f']:.3f}), plane stress, G_c = {study.G_C:g} J/m^2")
    ax.set_xlabel("grip opening [mm]")
    ax.set_ylabel("grip force [N]")
    ax.set_title("notched plate, " + ("cohesive" if COHESIVE else "papers' model (no fracture energy)"))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


@case("notched_plate_convergence", "single-edge-notched plate, slow mode-I tension on four meshes (18-7 mm): "
      "peak grip force, crack area and angle, fragments, dissipation per unit area vs G_c",
      checks=[Check("completed", 1.0, "every run reaches its end (the stop rule or the duration)", op=">="),
              Check("grip_force_measure_rel", 0.01,
                    "the study's grip force (ledger constraint work / (dt (v_R - v_L)), the mean of the two grips) "
                    "against minus the internal forces on the right grip's nodes at 15 ms: equal but for the "
                    "one-step lag (O(dt / t) ~ 1e-3) and the difference of the two grips' pulls, which the "
                    "quasi-static loading keeps near 1e-3 (measured 1.1e-3 at h = 18 mm)"),
              Check("peak_force_spread", 0.05,
                    "the fracture-energy model's mode-I target: (max - min) / mean of the four meshes' peak grip forces "
                    "within 5 %; a converged cohesive model leaves the discretisation error of the elastic "
                    "field (P1, h <= 18 mm against a 55 mm cohesive zone), a few per cent"),
              Check("peak_force_finest_diff", 0.02,
                    "the mode-I target: |P(10 mm) - P(7 mm)| / P(7 mm) within 2 % (the error falls with h)"),
              Check("crack_area_ratio_min", 0.95,
                    "the mode-I target: crack area (one side) / ligament 2e-3 m^2 at least 0.95 on every mesh "
                    "(the crack crosses the ligament)", op=">="),
              Check("crack_area_ratio_max", 1.10,
                    "the mode-I target: at most 1.10 on every mesh (one plane: a zigzag of faces over "
                    "tetrahedra adds up to about 10 %, no branches or chips)"),
              Check("mean_angle_max_deg", 5.0,
                    "the mode-I target: area-weighted mean angle between crack normals and the load axis at "
                    "most 5 degrees on every mesh (mode I)"),
              Check("within_15_deg_min", 0.90,
                    "the mode-I target: at least 90 % of the crack area within 15 degrees of mode I on every "
                    "mesh", op=">="),
              Check("large_fragments_off_by", 0.0,
                    "the mode-I target: exactly 2 fragments above 1 % of the volume on every mesh (max over "
                    "meshes of |count - 2|)"),
              Check("fragments_max", 3.0, "the mode-I target: at most 3 fragments in all on every mesh. With "
                    "cohesive faces a fragment is a piece that neither uncracked material nor a face pair still "
                    "carrying traction joins to another (docs/method.md §18.8: a chip on faces that have barely "
                    "opened is not loose); the cut mesh's counts are in the details (fragments_cut)"),
              Check("cohesive_dissipation_rel_err", 0.05,
                    "the mode-I target: cohesive dissipation per unit crack area equal to G_c within 5 % "
                    "(worst mesh; faces not fully open at the end dissipate less); NaN without cohesive faces"),
              Check("balance_over_dissipation", 0.01,
                    "the mode-I target: |energy balance| within 1 % of the dissipated energy (worst mesh; the "
                    "ledger's balance is an O(dt) quadrature error)"),
              ], quick=False)
def notched_plate_convergence(ctx: Context) -> Outcome:
    rows = study.run_series(study.LEVELS, "stress", cohesive=COHESIVE, averaging_radius=AVERAGING_RADIUS)
    from ductile.scene import load_scene

    mat = load_scene(study.SCENE).data["material_object"]
    lefm = study.lefm_estimate(mat.young, mat.poisson, study.G_C, mat.fracture_stress)
    fc = study.clamped_geometry_factor()
    lefm_clamped = study.lefm_estimate(mat.young, mat.poisson, study.G_C, mat.fracture_stress, f=fc["f"],
                                       f_source="this plate with clamped grips, 2D plane stress compliance "
                                                "(verification/references/sent_compliance.py)")
    peaks = np.array([r["peak_force"] for r in rows])
    g = np.array([r["cohesive_dissipation_per_area"] for r in rows])
    measured = {
        "completed": float(all(r["completed"] for r in rows)),
        "grip_force_measure_rel": max(r["ledger_vs_internal_rel"] for r in rows),
        "peak_force_spread": float((peaks.max() - peaks.min()) / peaks.mean()),
        "peak_force_finest_diff": float(abs(peaks[-2] - peaks[-1]) / peaks[-1]),
        "crack_area_ratio_min": min(r["crack_area_over_ligament"] for r in rows),
        "crack_area_ratio_max": max(r["crack_area_over_ligament"] for r in rows),
        "mean_angle_max_deg": max(r["mean_angle_deg"] for r in rows),
        "within_15_deg_min": min(r["within_15_deg"] for r in rows),
        "large_fragments_off_by": float(max(abs(r["fragments_over_1pct"] - 2) for r in rows)),
        "fragments_max": float(max(r["fragments"] for r in rows)),
        "cohesive_dissipation_rel_err": float(np.max(np.abs(g / study.G_C - 1.0))) if np.all(np.isfinite(g))
        else math.nan,
        "balance_over_dissipation": max(r["balance_over_dissipation"] for r in rows),
    }
    details = {"cohesive": COHESIVE, "averaging_radius": AVERAGING_RADIUS, "lefm": lefm,
               "lefm_clamped": lefm_clamped, "clamped_compliance": fc,
               "peak_over_lefm_plane_stress": (peaks / lefm["plane_stress"]["peak_force"]).tolist(),
               "peak_over_lefm_clamped_plane_stress": (peaks / lefm_clamped["plane_stress"]["peak_force"]).tolist(),
               "fragments_cut": [r["fragments_cut"] for r in rows],
               "levels": rows}
    return Outcome(measured=measured, details=details, figure=_figure(rows, lefm, lefm_clamped))
