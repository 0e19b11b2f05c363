"""Notched bar with the stress criterion on several meshes: first-crack time, crack area, fragments vs h.

The built-in scene ``notched_bar_fracture`` (grips pulling a V-notched bar)
with ``[fracture] criterion = "stress"`` and the toughness of the scene
converted to a fracture stress at its own element size h = 0.04 m
(``fracture_stress = 3 tau / A_proj_max`` in a uniaxial stretch, the recipe
of docs/fracture.md), run on meshes of the same geometry with other element
sizes. Measures, per mesh: time of the first fracture event, crack area (rest
configuration, one side), fragment count (all, and those above 1 % of the
volume). The notch root concentrates stress, so propagation is expected to
stay mesh-sensitive (docs/method.md §16.3); this study measures it.

Run: ``python -m ductile_verification.studies.notched_stress [-o OUT.json] [--h H ...]``
(each mesh's row is printed as soon as it is done).
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources

import numpy as np

from ductile import element as el
from ductile.fracture.model import STRESS_CONSTANT
from ductile.mesh import boundary_faces
from ductile.meshing import from_geo
from ductile.physics import evaluate
from ductile.scene import build_simulation, load_scene
from ductile.state import State

H_CALIBRATION = 0.04
LEVELS = [0.065, 0.05, 0.04, 0.032, 0.025]
NOTCH_ZONE = 0.1  # m: half width of the band around the notch plane counted as "near the notch"


def _geo():
    return resources.files("ductile") / "scenes" / "notched_bar.geo"


def converted_fracture_stress(toughness: float, material, h: float = H_CALIBRATION) -> float:
    """``3 tau / A_proj_max`` of the scene's mesh at size ``h`` in a small uniaxial stretch along x."""
    mesh = from_geo(str(_geo()), h)
    x = mesh.points * np.array([1.001, 1.0, 1.0])
    st = State(mesh, material.density, x=x)
    es = evaluate(st.B, st.vol, st.element_points("x"), None, material, None, viscosity=False,
                  plasticity=False, split=True)
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, st.tets, st.n_nodes)
    _, n = el.largest_eigenpairs(zeta)
    interior = np.setdiff1d(np.arange(mesh.n_nodes), np.unique(boundary_faces(mesh.tets)))
    a = el.projected_star_areas(st.element_points("x"), st.tets, n)[interior]
    return float(toughness / (STRESS_CONSTANT * a.max()))


def run_level(h: float, fracture_stress: float) -> dict:
    """One mesh: the scene with the stress criterion; first crack, crack area, fragments."""
    sc = load_scene("notched_bar_fracture")
    sc.data["fracture"]["criterion"] = "stress"
    sc.data["material_object"] = sc.data["material_object"].with_(fracture_stress=fracture_stress)
    mesh = from_geo(str(_geo()), h)
    sim = build_simulation(sc, mesh=mesh)
    first: dict = {}

    def hook(s, kind: str, info: dict) -> None:
        split = [e for e in info.get("events", []) if e.get("status") == "split"] if kind == "fracture" else []
        if split and not first:  # the first node that really split (a step's first event may be refused)
            node = int(split[0]["node"])
            first.update(t=info["t"], step=info["step"], x=[float(c) for c in s.state.rest[node]])

    sim.hooks.append(hook)
    m0, v0 = float(sim.state.mass.sum()), float(sim.state.vol.sum())
    error = ""
    try:
        sim.run()
    except Exception as e:  # reported: the case fails on "completed", with the message in its details
        error = f"{type(e).__name__}: {e}"
    s, m = sim.state, sim.model
    fr = m.fragments(s)
    vol = fr["volume"] / fr["volume"].sum()
    tri = m.crack_faces(s)
    a_tri = np.linalg.norm(el.triangle_area_vectors(s.rest[tri]), axis=1)
    area = float(a_tri.sum()) / 2
    # where the crack lies: within NOTCH_ZONE of the notch plane x = 0.5 (the ligament's own cross-section
    # is 0.08 x 0.1 = 0.008 m^2) or elsewhere (grips, chips off the flanks, spalls)
    near = np.abs(s.rest[tri].mean(axis=1)[:, 0] - 0.5) <= NOTCH_ZONE
    area_near = float(a_tri[near].sum()) / 2
    ev = [e for e in m.events if e["kind"] == "fracture" and e["status"] == "split"]
    return {"h": h, "n_elements": mesh.n_elements, "first_crack_time": first.get("t"),
            "first_crack_rest_position": first.get("x"), "events": len(ev),
            "crack_area_one_side": area, "crack_area_near_notch": area_near, "fragments": int(fr["count"]), "fragments_over_1pct": int(np.sum(vol > 0.01)),
            "steps": int(s.step), "elements_after": int(s.n_elements),
            "completed": not error and bool(s.t >= sim.duration * (1 - 1e-12)), "error": error,
            "mass_rel": abs(float(s.mass.sum()) - m0) / m0, "volume_rel": abs(float(s.vol.sum()) - v0) / v0,
            "min_volume": float(s.vol.min())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", nargs="*", type=float, default=LEVELS)
    ap.add_argument("-o", "--out", default=None)
    args = ap.parse_args(argv)
    sc = load_scene("notched_bar_fracture")
    mat = sc.data["material_object"]
    sf = converted_fracture_stress(mat.toughness, mat)
    print(json.dumps({"toughness": mat.toughness, "h_calibration": H_CALIBRATION, "fracture_stress": sf}), flush=True)
    rows = []
    for h in args.h:
        rows.append(run_level(h, sf))
        print(json.dumps(rows[-1]), flush=True)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump({"fracture_stress": sf, "levels": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
