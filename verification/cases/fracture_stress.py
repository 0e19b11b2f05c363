"""The stress criterion (docs/method.md §16): onset of homogeneous states on several meshes.

``fracture_stress_onset`` deforms gmsh meshes of a 0.5 m cube affinely
(``x = F X``, no dynamics; P1 holds a homogeneous state exactly), evaluates
the element kernels (:func:`ductile.physics.evaluate` with the split) and the
fracture model's detection and thresholds, and finds per mesh the load at
which the first *interior* node fails, for three stress states whose second
Piola-Kirchhoff stress is ``s * S_hat`` in a fixed rotated frame (so that no
principal axis lines up with the box):

* uniaxial tension ``S_hat = e1 e1``;
* pure shear ``S_hat = e1 e1 - e2 e2``;
* equal biaxial tension ``S_hat = e1 e1 + e2 e2``.

``F`` is the symmetric stretch ``sqrt(I + 2E)`` with ``E`` the SVK strain of
the stress, so the Cauchy stress ``F S F / J`` shares the principal frame. The
onset is reported as the largest principal Cauchy stress at the first failure
and compared with the prediction of §16: ``fracture_stress`` for uniaxial
tension and pure shear (exact on any mesh: ``c = 1/3``), and
``fracture_stress / (pi/4)`` for biaxial tension (the isotropic average of the
area vectors; the mesh's own factor is reported beside it). The same states
are run with the force criterion, its toughness converted from the stress
criterion at the coarsest mesh (``tau = c sigma_f max A_proj`` over the
interior nodes in uniaxial tension, the recipe of docs/fracture.md), to show the force criterion's mesh
dependence on the same meshes.
"""

from __future__ import annotations

import math

import numpy as np

from ductile.fracture.model import STRESS_CONSTANT, FractureModel
from ductile.material import Material
from ductile.mesh import boundary_faces
from ductile.physics import evaluate
from ductile.state import State

from ..common import box_mesh, fit_rate, random_rotation
from ..registry import Check, Context, Outcome, case

CUBE = (0.5, 0.5, 0.5)
H_FULL = [0.1, 0.07, 0.05, 0.035, 0.025]
H_QUICK = [0.1, 0.07]
MATERIAL = Material(lam=1e6, mu=1e6, density=1000.0, toughness=1.0, fracture_stress=1e4, name="stress-onset")
#: principal PK2 stresses (in the rotated frame) of each state, per unit load
STATES = {"uniaxial": (1.0, 0.0, 0.0), "shear": (1.0, -1.0, 0.0), "biaxial": (1.0, 1.0, 0.0)}
#: lambda_max / ((s/3) A_proj) for two equal tensile principal stresses, isotropic area vectors (§16)
BIAXIAL_ISOTROPIC = math.pi / 4


def stress_state(kind: str, s: float, R: np.ndarray, material: Material) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric stretch ``F`` and Cauchy stress for the PK2 stress ``s * S_hat`` (SVK, exact inverse)."""
    S = R @ np.diag(STATES[kind]) @ R.T * s
    lam, mu = material.lam, material.mu
    # S = lam tr(E) I + 2 mu E  ->  E = (S - lam tr(S) / (3 lam + 2 mu) I) / (2 mu)
    E = (S - lam * np.trace(S) / (3 * lam + 2 * mu) * np.eye(3)) / (2 * mu)
    w, V = np.linalg.eigh(np.eye(3) + 2 * E)
    F = V @ np.diag(np.sqrt(w)) @ V.T
    return F, F @ S @ F.T / np.linalg.det(F)


def onset(mesh, kind: str, criterion: str, material: Material, R: np.ndarray, interior: np.ndarray) -> dict:
    """Load at which the first interior node fails (secant on the load; the ratio is nearly linear in it)."""
    X = mesh.points

    def ratio(s: float) -> tuple[float, int, float]:
        F, _ = stress_state(kind, s, R, material)
        st = State(mesh, material.density, x=X @ F.T)
        model = FractureModel(st, material, {"criterion": criterion})
        es = evaluate(st.B, st.vol, st.element_points("x"), None, material, None,
                      viscosity=False, plasticity=False, split=True)
        vals, vecs = model.detect(st, es)
        thr = np.broadcast_to(model.thresholds(st, vecs), vals.shape)
        r = vals[interior] / thr[interior]
        k = int(np.argmax(r))
        a = math.nan if model.last_a_proj is None else float(model.last_a_proj[interior].max())
        return float(r[k]), int(interior[k]), a

    s0 = 1e3
    r0 = ratio(s0)[0]
    s1 = s0 / r0
    r1, node, a = ratio(s1)
    for _ in range(20):
        if abs(r1 - 1.0) <= 1e-12:
            break
        s_new = s1 + (1.0 - r1) * (s1 - s0) / (r1 - r0)
        s0, r0, s1 = s1, r1, s_new
        r1, node, a = ratio(s1)
    F, sc = stress_state(kind, s1, R, material)
    return {"load": s1, "cauchy_max": float(np.linalg.eigvalsh(sc)[-1]), "node": node, "a_proj_max": a,
            "residual": r1 - 1.0, "F": F}


def biaxial_factors(mesh, F: np.ndarray, plane: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Per interior node, ``lambda_max(Z) / A_proj(n_Z)`` from the area vectors alone (numpy, no kernels).

    ``Z = 1/2 sum_e (P a_e)(P a_e)^T / |P a_e|`` with ``P`` the projector on the plane of the two
    equal tensile principal stresses and ``a_e`` the world area vector of the face opposite the node:
    with ``f+_e = s P a_e / 3`` the separation tensor is ``(s/3) Z`` (docs/method.md §16), so the node
    fails at the principal stress ``fracture_stress / factor``.
    """
    x = mesh.points @ F.T
    tets = mesh.tets
    Z = np.zeros((mesh.n_nodes, 3, 3))
    faces = [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]
    areas = []
    for i, (j, k, l) in enumerate(faces):  # four local nodes, not elements
        a = 0.5 * np.cross(x[tets[:, k]] - x[tets[:, j]], x[tets[:, l]] - x[tets[:, j]])
        pa = a @ plane.T
        np.add.at(Z, tets[:, i], 0.5 * pa[:, :, None] * pa[:, None, :] / np.linalg.norm(pa, axis=1)[:, None, None])
        areas.append(a)
    w, V = np.linalg.eigh(Z[interior])
    n = V[:, :, -1]
    A = np.zeros(len(interior))
    pos = {v: q for q, v in enumerate(interior.tolist())}
    for i, a in enumerate(areas):
        sel = np.isin(tets[:, i], interior)
        rows = np.array([pos[v] for v in tets[sel, i].tolist()], dtype=int)
        np.add.at(A, rows, 0.5 * np.abs(np.einsum("ea,ea->e", a[sel], n[rows])))
    return w[:, -1] / A


def _figure(rows: list[dict], sigma_f: float):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    H = [r["h_eff"] for r in rows]
    marks = {"uniaxial": "o", "shear": "s", "biaxial": "^"}
    for kind in STATES:
        ax.loglog(H, [r[f"{kind}_stress"] / sigma_f for r in rows], marks[kind] + "-",
                  label=f"stress criterion, {kind}")
        ax.loglog(H, [r[f"{kind}_force"] / sigma_f for r in rows], marks[kind] + "--", mfc="none",
                  label=f"force criterion, {kind}")
    ax.axhline(1.0, color="gray", lw=0.8)
    ax.axhline(1.0 / BIAXIAL_ISOTROPIC, color="gray", lw=0.8, ls=":", label="biaxial, isotropic 4/pi")
    ax.loglog(H, [r["biaxial_prediction_mesh"] / sigma_f for r in rows], "k+", ms=10,
              label="biaxial, mesh's own factor")
    ax.set_xlabel("h (edge of a regular tet of mean volume) [m]")
    ax.set_ylabel("onset principal Cauchy stress / fracture_stress")
    ax.set_title("onset of homogeneous states, interior nodes, 0.5 m cube")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig


@case("fracture_stress_onset", "stress criterion: onset of uniaxial tension, pure shear and biaxial tension "
      "vs prediction on gmsh meshes; the force criterion on the same meshes",
      checks=[Check("uniaxial_rel_err", 1e-8,
                    "exact identity lambda_max = (s/3) A_proj for one tensile principal stress (§16); "
                    "what is left is rounding of sums of a few dozen element terms and of the secant stop "
                    "at 1e-12, far below 1e-8"),
              Check("shear_rel_err", 1e-8, "same identity (the compressive part is orthogonal, §16)"),
              Check("biaxial_rel_err", 1e-8,
                    "prediction from the mesh's own area vectors (numpy, not the kernels): lambda_max = "
                    "(s/3) factor A_proj is an identity for two equal tensile principal stresses (§16); "
                    "rounding only"),
              Check("biaxial_isotropic_rel_err", 0.2,
                    "the isotropic factor pi/4 is an average over directions; the onset node is the "
                    "most favourable node of the mesh, whose factor lies above the average by the "
                    "node-to-node spread (measured 6 % coarse to 13 % fine: the extreme grows with the node count; "
                    "reported, not a convergence property)"),
              Check("force_exponent_abs", 1.5,
                    "the force criterion's onset stress scales like h^-2 by dimensions (§6.1): a fitted "
                    "|exponent| of at least 1.5 shows the mesh dependence the stress criterion removes",
                    op=">="),
              ], quick=True)
def fracture_stress_onset(ctx: Context) -> Outcome:
    mat = MATERIAL
    R = random_rotation(np.random.default_rng(14))
    hs = H_QUICK if ctx.quick else H_FULL
    rows = []
    tau = None
    for h in hs:
        mesh = box_mesh(CUBE, h, str(ctx.workdir))
        interior = np.setdiff1d(np.arange(mesh.n_nodes), np.unique(boundary_faces(mesh.tets)))
        row: dict = {"h_target": h, "h_eff": float((6 * np.sqrt(2) * mesh.volumes().mean()) ** (1 / 3)),
                     "n_elements": mesh.n_elements, "n_interior_nodes": int(len(interior))}
        for kind in STATES:
            o = onset(mesh, kind, "stress", mat, R, interior)
            row[f"{kind}_stress"] = o["cauchy_max"]
            if tau is None:
                # toughness converted at the coarsest mesh (docs/fracture.md): tau = c sigma_f A_proj with the
                # largest interior A_proj, the node the force criterion breaks first in this state
                tau = STRESS_CONSTANT * mat.fracture_stress * o["a_proj_max"]
            row[f"{kind}_node"] = o["node"]
            row[f"{kind}_a_proj_max"] = o["a_proj_max"]
            of = onset(mesh, kind, "force", mat.with_(toughness=tau), R, interior)
            row[f"{kind}_force"] = of["cauchy_max"]
            if kind == "biaxial":
                plane = R[:, :2] @ R[:, :2].T  # the Cauchy principal frame is R's (F symmetric, coaxial)
                kappa = biaxial_factors(mesh, o["F"], plane, interior)
                row.update(biaxial_factor_max=float(kappa.max()), biaxial_factor_mean=float(kappa.mean()),
                           biaxial_factor_cv=float(kappa.std() / kappa.mean()),
                           biaxial_prediction_mesh=mat.fracture_stress / float(kappa.max()))
        rows.append(row)
    sf = mat.fracture_stress
    pred = {"uniaxial": sf, "shear": sf, "biaxial_isotropic": sf / BIAXIAL_ISOTROPIC}
    measured = {f"{k}_rel_err": max(abs(r[f"{k}_stress"] - pred[k]) / pred[k] for r in rows)
                for k in ("uniaxial", "shear")}
    measured["biaxial_rel_err"] = max(abs(r["biaxial_stress"] - r["biaxial_prediction_mesh"])
                                      / r["biaxial_prediction_mesh"] for r in rows)
    measured["biaxial_isotropic_rel_err"] = max(abs(r["biaxial_stress"] - pred["biaxial_isotropic"])
                                                / pred["biaxial_isotropic"] for r in rows)
    force = [r["uniaxial_force"] for r in rows]
    H = np.array([r["h_eff"] for r in rows])
    k_force = fit_rate(H, np.array(force))[0] if len(rows) >= 2 else math.nan
    measured["force_exponent_abs"] = abs(k_force)
    return Outcome(measured, {"fracture_stress": sf, "toughness_converted": tau, "predictions": pred,
                              "force_variation": max(force) / min(force),
                              "biaxial_isotropic_factor": BIAXIAL_ISOTROPIC, "force_exponent": k_force,
                              "levels": rows}, _figure(rows, sf))


def static_tension_onset_stress(mesh, material: Material) -> dict:
    """Axial stretch of the homogeneous uniaxial bar state at which the first node (any) fails, stress criterion."""
    from .static import uniaxial_closed_form

    X = mesh.points

    def ratio(s: float) -> float:
        r, _ = uniaxial_closed_form(s, material.lam, material.mu)
        st = State(mesh, material.density, x=X * np.array([s, r, r]))
        model = FractureModel(st, material, {"criterion": "stress"})
        es = evaluate(st.B, st.vol, st.element_points("x"), None, material, None,
                      viscosity=False, plasticity=False, split=True)
        vals, vecs = model.detect(st, es)
        return float((vals / model.thresholds(st, vecs)).max())

    s0, s1 = 1.0005, 1.001
    r0, r1 = ratio(s0), ratio(s1)
    for _ in range(30):
        if abs(r1 - 1.0) <= 1e-12:
            break
        s_new = s1 + (1.0 - r1) * (s1 - s0) / (r1 - r0)
        s0, r0, s1 = s1, r1, s_new
        r1 = ratio(s1)
    r, t = uniaxial_closed_form(s1, material.lam, material.mu)
    return {"stretch": s1, "traction": t, "cauchy": t / r**2, "lateral": r}


@case("fracture_stress_tension", "bar in tension (the bar of fracture_onset_tension): first-crack grip force vs "
      "element size, force and stress criteria side by side",
      checks=[Check("stress_static_rel_err", 1e-8,
                    "homogeneous uniaxial stress: every interior node reaches the measure s exactly (§16) and "
                    "no surface node exceeds it, so the static onset is the fracture stress up to rounding"),
              Check("stress_sim_rel_err", 0.01,
                    "simulated first-crack Cauchy stress (grip force / current area) vs fracture_stress: the "
                    "onset is detected at the first step past it (1/250 of the strain) and the motion is the "
                    "homogeneous state up to the lateral vibration, as in fracture_onset_tension"),
              Check("force_exponent_abs", 1.5, "the force criterion's onset load scales like h^-2 (§6.1)",
                    op=">="),
              ], quick=True)
def fracture_stress_tension(ctx: Context) -> Outcome:
    from ductile.material import preset

    from .fracture_onset import BAR, TENSION_LEVELS_FULL, TENSION_LEVELS_QUICK, dynamic_tension_onset, h_eff
    from .fracture_onset import static_tension_onset

    force_mat = preset("demo_brittle")
    stress_mat = force_mat.with_(fracture_stress=1e4)  # Pa: about 2x the force criterion's onset at h = 0.07
    # quick: two sizes, the coarse one simulated (the CI budget); full: every size static, two simulated
    hs = TENSION_LEVELS_QUICK[:2] if ctx.quick else TENSION_LEVELS_FULL
    dyn_hs = hs[:1] if ctx.quick else hs[:2]
    area0 = BAR[1] * BAR[2]
    rows = []
    for h in hs:
        mesh = box_mesh(BAR, h, str(ctx.workdir))
        fst = static_tension_onset(mesh, force_mat)
        sst = static_tension_onset_stress(mesh, stress_mat)
        row = {"h_target": h, "h_eff": h_eff(mesh), "n_elements": mesh.n_elements,
               "force_static_grip_force": fst["force"], "stress_static_grip_force": sst["traction"] * area0,
               "stress_static_cauchy": sst["cauchy"]}
        if h in dyn_hs:
            d = dynamic_tension_onset(mesh, stress_mat, sst["stretch"], {"enabled": True, "criterion": "stress"})
            r = sst["lateral"]  # lateral stretch: the grip area is r^2 A0 to the first order of the vibration
            row.update(stress_sim_grip_force=d["force"], stress_sim_stretch=d["stretch"],
                       stress_sim_cauchy=d["force"] / (area0 * r**2), stress_sim_step=d["step"])
        rows.append(row)
    sf = stress_mat.fracture_stress
    H = np.array([r["h_eff"] for r in rows])
    k_force = fit_rate(H, np.array([r["force_static_grip_force"] for r in rows]))[0]
    k_stress = fit_rate(H, np.array([r["stress_static_grip_force"] for r in rows]))[0]
    dyn = [r for r in rows if "stress_sim_cauchy" in r]
    measured = {"stress_static_rel_err": max(abs(r["stress_static_cauchy"] - sf) / sf for r in rows),
                "stress_sim_rel_err": max(abs(r["stress_sim_cauchy"] - sf) / sf for r in dyn),
                "force_exponent_abs": abs(k_force)}

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(H, [r["force_static_grip_force"] for r in rows], "o--", label=f"force criterion, tau = "
              f"{force_mat.toughness:g} N (static)")
    ax.loglog(H, [r["stress_static_grip_force"] for r in rows], "s-", label=f"stress criterion, sigma_f = "
              f"{sf:g} Pa (static)")
    ax.loglog([r["h_eff"] for r in dyn], [r["stress_sim_grip_force"] for r in dyn], "kx", ms=9,
              label="stress criterion, simulation")
    ax.set_xlabel("h (edge of a regular tet of mean volume) [m]")
    ax.set_ylabel("grip force at first fracture [N]")
    ax.set_title("bar in tension: onset load vs element size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return Outcome(measured, {"fracture_stress": sf, "toughness": force_mat.toughness, "bar": BAR,
                              "exponent_force": k_force, "exponent_stress": k_stress, "levels": rows}, fig)


@case("fracture_stress_notched", "notched bar with the stress criterion on five meshes: first-crack time, crack "
      "area and fragment count vs element size (measured, not assumed to converge)",
      checks=[Check("levels", 4, "at least four meshes", op=">="),
              Check("completed_fraction", 1.0, "every mesh must run the scene to its end", op=">="),
              Check("mass_rel", 1e-12, "a split re-associates sums of the same linear fields: rounding only, "
                                       "~1e-16 per element for up to ~1e4 elements"),
              Check("volume_rel", 1e-12, "as for the mass"),
              Check("all_volumes_positive", 1.0, "every rest volume stays positive (1 = yes)", op=">=")])
def fracture_stress_notched(ctx: Context) -> Outcome:
    """The scene ``notched_bar_fracture`` with ``criterion = "stress"`` (:mod:`..studies.notched_stress`)."""
    from ductile.scene import load_scene

    from ..studies.notched_stress import H_CALIBRATION, LEVELS, converted_fracture_stress, run_level

    mat = load_scene("notched_bar_fracture").data["material_object"]
    sf = converted_fracture_stress(mat.toughness, mat)
    rows = []
    for h in LEVELS:
        rows.append(run_level(h, sf))
        print(f"    h = {h:g}: {rows[-1]}", flush=True)
    measured = {"levels": len(rows), "completed_fraction": sum(r["completed"] for r in rows) / len(rows),
                "mass_rel": max(r["mass_rel"] for r in rows), "volume_rel": max(r["volume_rel"] for r in rows),
                "all_volumes_positive": float(all(r["min_volume"] > 0 for r in rows))}
    H = np.array([r["h"] for r in rows])
    details = {"fracture_stress": sf, "toughness": mat.toughness, "h_calibration": H_CALIBRATION, "levels": rows}
    for key in ("first_crack_time", "crack_area_one_side", "crack_area_near_notch", "fragments"):
        y = np.array([r[key] for r in rows], dtype=float)
        if np.all(y > 0):
            details[f"exponent_{key}"] = fit_rate(H, y)[0]
        details[f"spread_{key}"] = float((y.max() - y.min()) / y.mean()) if y.mean() else None

    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(11, 3.6))
    for ax, key, label in zip(axs, ("first_crack_time", "crack_area_one_side", "fragments"),
                              ("first crack time [s]", "crack area, one side [m^2]", "fragments"), strict=True):
        ax.plot(H, [r[key] for r in rows], "o-", label="all" if key == "fragments" else None)
        if key == "fragments":
            ax.plot(H, [r["fragments_over_1pct"] for r in rows], "s--", label="> 1 % of the volume")
            ax.legend(fontsize=8)
        if key == "crack_area_one_side":
            ax.lines[-1].set_label("all")
            ax.plot(H, [r["crack_area_near_notch"] for r in rows], "s--", label="within 0.1 m of the notch plane")
            ax.axhline(0.008, color="k", lw=0.8, ls=":", label="ligament cross-section")
            ax.legend(fontsize=8)
        ax.set_xscale("log")
        ax.set_xlabel("h (gmsh target size) [m]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"notched bar, stress criterion sigma_f = {sf:.4g} Pa (converted at h = {H_CALIBRATION:g} m)")
    fig.tight_layout()
    return Outcome(measured, details, fig)
