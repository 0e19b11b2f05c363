"""The nonlocal stress measure of the stress criterion (docs/method.md §16.4).

``stress_averaging_onset``: homogeneous uniaxial tension and pure shear on
five gmsh meshes of a 0.5 m cube with ``averaging_radius > 0``: the average of
a constant stress is that stress, so every node reaches ``fracture_stress``
at the same load, the prediction of §16.3 for these states.

``torsion_onset``: a gmsh cylinder (R = 0.05 m, L = 0.2 m) under the exact
torsion field ``x = Rot_z(kappa Z) X`` (no dynamics: the field is imposed on
the nodes, as the homogeneous states are), evaluated with the element kernels
and the fracture model's detection. The continuum onset is
``tau_max = G kappa R = fracture_stress`` (the largest principal stress of
pure shear is the shear stress). Reported per mesh: the onset twist over the
continuum one for the local stress criterion and for the averaged one with
``r = 0.15 R``, over the nodes of the middle half of the length.
"""

from __future__ import annotations

import numpy as np

from ductile import element as el
from ductile.fracture.averaging import averaging_operator
from ductile.fracture.model import FractureModel
from ductile.material import Material
from ductile.physics import evaluate
from ductile.state import State

from ..common import box_mesh, random_rotation
from ..registry import Check, Context, Outcome, case
from .fracture_stress import CUBE, H_FULL, H_QUICK, MATERIAL, stress_state

#: averaging radius of the homogeneous cases [m] (0.5 m cube): from below to above the element size
RADII = (0.03, 0.06)
#: torsion specimen [m] and its material (small strains at onset: sigma_f / G = 1e-3)
CYL_R, CYL_L = 0.05, 0.2
TORSION = Material(lam=1e6, mu=1e6, density=1000.0, toughness=1.0, fracture_stress=1e3, name="torsion")
#: element size over radius of the torsion series, coarse to fine
HR_FULL = (0.35, 0.25, 0.18, 0.125, 0.09)
#: averaging radius of the torsion case over R
R_OVER_R = 0.15


def _evaluate(mesh, x: np.ndarray, material: Material):
    st = State(mesh, material.density, x=x)
    es = evaluate(st.B, st.vol, st.element_points("x"), None, material, None,
                  viscosity=False, plasticity=False, split=True)
    return st, es


def _measure(st: State, es, material: Material, radius: float) -> np.ndarray:
    """Per node: the criterion's value over its threshold (a node fails above 1)."""
    model = FractureModel(st, material, {"criterion": "stress", "averaging_radius": radius})
    if radius > 0:
        vals, _ = model.detect_averaged(st, es)
        return vals / material.fracture_stress
    vals, vecs = model.detect(st, es)
    return vals / np.broadcast_to(model.thresholds(st, vecs), vals.shape)


@case("stress_averaging_onset", "stress criterion with averaging_radius > 0: onset of homogeneous uniaxial "
      "tension and pure shear on gmsh meshes vs fracture_stress",
      checks=[Check("uniaxial_rel_err", 5e-3,
                    "the average of a constant stress is that stress (rows sum to 1), so what is left is rounding "
                    "of the weighted sums and of the closed-form eigensolver, far below the 0.5 % asked of "
                    "the onset with averaging on"),
              Check("shear_rel_err", 5e-3, "same: the largest principal stress of pure shear is the shear stress"),
              ], quick=True)
def stress_averaging_onset(ctx: Context) -> Outcome:
    R = random_rotation(np.random.default_rng(14))
    rows = []
    for h in H_QUICK if ctx.quick else H_FULL:
        mesh = box_mesh(CUBE, h, str(ctx.workdir))
        row: dict = {"h_target": h, "n_elements": mesh.n_elements}
        for kind in ("uniaxial", "shear"):
            s = 1e3
            F, sc = stress_state(kind, s, R, MATERIAL)
            st, es = _evaluate(mesh, mesh.points @ F.T, MATERIAL)
            s1 = float(np.linalg.eigvalsh(sc)[-1])
            for r in RADII:
                # the averaged measure of a homogeneous state is its largest principal Cauchy stress at
                # every node and every load, so the onset is at s1 = fracture_stress exactly when the
                # measure equals s1: the error is the largest |measure / s1 - 1| over all nodes
                measure = _measure(st, es, MATERIAL, r) * MATERIAL.fracture_stress
                row[f"{kind}_r{r}_err"] = float(np.abs(measure / s1 - 1.0).max())
        rows.append(row)
    measured = {f"{k}_rel_err": max(r[f"{k}_r{rad}_err"] for r in rows for rad in RADII)
                for k in ("uniaxial", "shear")}
    return Outcome(measured=measured, details={"rows": rows, "radii": RADII})


def torsion_field(X: np.ndarray, kappa: float) -> np.ndarray:
    """Positions of the torsion field ``Rot_z(kappa Z) X`` (twist ``kappa`` per length about the z axis)."""
    th = kappa * X[:, 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * X[:, 0] - s * X[:, 1], s * X[:, 0] + c * X[:, 1], X[:, 2]], axis=1)


def torsion_row(hr: float, workdir) -> dict:
    """One mesh of the torsion series: onset twist over the continuum one, local and averaged."""
    from ductile import meshing

    mesh = meshing.cylinder(CYL_R, CYL_L, hr * CYL_R, axis=2)
    Z = mesh.points[:, 2]
    middle = (Z > 0.25 * CYL_L) & (Z < 0.75 * CYL_L)
    k_pred = TORSION.fracture_stress / (TORSION.mu * CYL_R)
    k = 0.5 * k_pred  # the measure is linear in kappa to O(strain) = 5e-4
    st, es = _evaluate(mesh, torsion_field(mesh.points, k), TORSION)
    row = {"h_over_R": hr, "n_elements": mesh.n_elements}
    for name, r in (("local", 0.0), ("averaged", R_OVER_R * CYL_R)):
        m = _measure(st, es, TORSION, r)[middle]
        row[f"{name}_onset_over_continuum"] = float(k / m.max() / k_pred)
    W = averaging_operator(st.rest, st.tets, st.vol, R_OVER_R * CYL_R)
    row["mean_set_size"] = float(W.nnz / W.shape[0])
    # scatter of single elements: their largest principal stress against the continuum field
    # G kappa r at their centroid, over the outer half of the radius
    c = st.rest[st.tets].mean(axis=1)
    rc = np.hypot(c[:, 0], c[:, 1])
    outer = rc > 0.5 * CYL_R
    s1 = np.linalg.eigvalsh(el.cauchy_stress(es.F, es.stress))[:, -1]
    dev = s1[outer] / (TORSION.mu * k * rc[outer]) - 1.0
    row["element_scatter_std"] = float(dev.std())
    row["element_scatter_max"] = float(dev.max())
    return row


def _torsion_figure(rows: list[dict]):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    hr = [r["h_over_R"] for r in rows]
    ax.plot(hr, [r["local_onset_over_continuum"] for r in rows], "o-", label="local stress criterion")
    ax.plot(hr, [r["averaged_onset_over_continuum"] for r in rows], "s-",
            label=f"averaged, r = {R_OVER_R:g} R")
    ax.axhline(1.0, color="gray", lw=0.8)
    ax.axhspan(0.95, 1.05, color="gray", alpha=0.15, label="continuum +- 5 %")
    limit = 1.0 / (1.0 - 3.0 * R_OVER_R / 8.0)
    ax.axhline(limit, color="gray", ls=":", lw=1.0, label=f"averaged, fine-mesh limit 1/(1 - 3r/8R) = {limit:.3f}")
    ax.set_ylim(top=max(ax.get_ylim()[1], limit + 0.01))
    ax.set_xlabel("h / R (element size over cylinder radius)")
    ax.set_ylabel("onset twist / continuum onset twist")
    ax.set_title("torsion onset of a gmsh cylinder (R = 0.05 m, L = 0.2 m)")
    ax.invert_xaxis()
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


@case("torsion_onset", "stress criterion in torsion of a gmsh cylinder: onset twist vs the continuum "
      "prediction tau_max = fracture_stress, local and with averaging_radius = 0.15 R",
      checks=[Check("averaged_max_rel_err", 0.05,
                    "the target for the averaged measure once h/R <= 0.25 (meshes with h/R <= 0.25 only); "
                    "limited from below by the scatter of linear-element stress in a gradient field (about 6 % "
                    "at star level) and from above by the bias of a ball average at the surface, "
                    "3 r / 8 R = 5.6 % at r = 0.15 R (docs/method.md §16.4)"),
              ], quick=False)
def torsion_onset(ctx: Context) -> Outcome:
    rows = [torsion_row(hr, ctx.workdir) for hr in HR_FULL]
    fine = [r for r in rows if r["h_over_R"] <= 0.25]
    measured = {"averaged_max_rel_err": max(abs(r["averaged_onset_over_continuum"] - 1.0) for r in fine)}
    details = {"rows": rows, "radius_over_R": R_OVER_R,
               "half_ball_limit": 1.0 / (1.0 - 3.0 * R_OVER_R / 8.0)}
    return Outcome(measured=measured, details=details, figure=_torsion_figure(rows))

