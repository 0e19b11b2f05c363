"""Cohesive crack faces (docs/method.md §18).

``cohesive_law_exact``: a pair of elements, two tetrahedra whose faces coincide in the rest
configuration (the two sides of a crack), pulled apart rigidly along load paths: normal, shear,
mixed, unload-reload and compression. A rigid motion of one side gives the same opening at every
quadrature point, so the total force on one side over the face area is the traction of the law.
It is compared with the law written here again independently, in scalar Python (the envelope,
the history and the secant unloading of §18.2), and the dissipation the history updates book is
compared with ``G_c`` per unit area once the opening passes ``delta_c``.
"""

from __future__ import annotations

import math

import numpy as np

from ductile.fracture.cohesive import CohesiveInterface, CohesiveLaw

from ..registry import Check, Context, Outcome, case

#: the law of the case: demo_brittle's E with the notched-plate numbers (sigma_c 1e5 Pa, G_c 100 J/m^2)
LAW = CohesiveLaw(sigma_c=1e5, fracture_energy=100.0, shear_factor=0.7, penalty=10.0, young=5e6)
#: local element size of the pair [m] (sets the penalty stiffness alpha E / l)
SIZE = 0.02


def pair(law: CohesiveLaw = LAW, size: float = SIZE) -> tuple[CohesiveInterface, np.ndarray, np.ndarray, float]:
    """Two tetrahedra with coincident faces in the plane z = 0 (a tilted, scalene triangle), their
    interface, the rest positions and the indices of the upper side's nodes; and the face area."""
    tri = np.array([[0.0, 0.0, 0.0], [0.031, 0.004, 0.0], [0.009, 0.027, 0.0]])
    lower = np.vstack([tri, [[0.01, 0.01, -0.02]]])
    upper = np.vstack([tri, [[0.012, 0.008, 0.02]]])
    rest = np.vstack([lower, upper])
    # outward faces: the lower tet's top face has normal +z, the upper tet's bottom face -z
    faces = np.array([[0, 1, 2], [4, 6, 5]])
    ifc = CohesiveInterface(law)
    ifc.rebuild(rest, rest, faces, np.full(2, size))
    area = 0.5 * float(np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0])))
    return ifc, rest, np.arange(4, 8), area


def law_reference(d: np.ndarray, kappa_old: float, law: CohesiveLaw, k: float) -> tuple[np.ndarray, float]:
    """The traction on the lower face at opening ``d`` (normal +z) and the new history, in scalar Python."""
    dn = float(d[2])
    ds = np.array([d[0], d[1], 0.0])
    b2 = law.shear_factor ** 2
    delta = math.sqrt(b2 * float(ds @ ds) + max(dn, 0.0) ** 2)
    kappa = max(kappa_old, delta)
    d0, dc, sc = law.sigma_c / k, law.delta_c, law.sigma_c
    if kappa <= d0:
        S = k
    else:
        S = max(sc * (dc - kappa) / (dc - d0), 0.0) / kappa
    t = S * b2 * ds + S * max(dn, 0.0) * np.array([0.0, 0.0, 1.0])
    if dn < 0:
        t = t + k * dn * np.array([0.0, 0.0, 1.0])  # contact penalty
    return t, kappa


def paths(law: CohesiveLaw = LAW) -> dict[str, np.ndarray]:
    """Opening histories (rows: openings [m]) of the five load paths, each past ``delta_c`` but compression."""
    dc = law.delta_c
    s = np.unique(np.concatenate([np.linspace(0.0, 0.05, 11), np.linspace(0.0, 1.0, 41)]))[1:]  # the rising branch too
    ez, ex, mix = np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), np.array([0.6, 0.3, 0.74])
    ramp = lambda a, b, v: np.outer(a + (b - a) * s, v)  # noqa: E731
    return {
        "normal": ramp(0.0, 1.3 * dc, ez),
        "shear": ramp(0.0, 1.3 * dc / law.shear_factor, ex),
        "mixed": ramp(0.0, 1.5 * dc, mix / np.linalg.norm(mix)),
        "unload_reload": np.vstack([ramp(0.0, 0.4 * dc, ez), ramp(0.4 * dc, 0.1 * dc, ez), ramp(0.1 * dc, 0.7 * dc, ez),
                                    ramp(0.7 * dc, 0.0, ez), ramp(0.0, 1.2 * dc, ez)]),
        "compression": np.vstack([ramp(0.0, -0.3 * dc, ez), ramp(-0.3 * dc, 0.5 * dc, ez)]),
    }


def run_path(openings: np.ndarray, law: CohesiveLaw = LAW) -> dict[str, np.ndarray | float]:
    """Drive the pair along ``openings``: measured and reference tractions, the dissipation booked."""
    ifc, rest, up, area = pair(law)
    k = float(ifc.stiffness[0])
    kappa, dissipated = 0.0, 0.0
    got, want = [], []
    for d in openings:
        x = rest.copy()
        x[up] += d
        r = ifc.evaluate(x, update=True)
        dissipated += r.dissipation
        got.append(r.forces[:4].sum(axis=0) / area)  # force on the lower side per unit area = its traction
        t, kappa = law_reference(d, kappa, law, k)
        want.append(t)
    return {"traction": np.array(got), "reference": np.array(want), "dissipated_per_area": dissipated / area}


@case("cohesive_law_exact", "cohesive crack faces: a pair of elements along normal, shear, mixed, unload-reload "
      "and compression paths vs the traction-separation law and G_c",
      checks=[Check("traction_rel_err", 1e-12,
                    "a rigid motion of one side opens every quadrature point alike, so the summed nodal force is "
                    "the law's traction times the area; what is left is rounding of a few dozen operations "
                    "(~1e-15), and 1e-12 is the bound asked of the law"),
              Check("dissipation_rel_err", 1e-10,
                    "past delta_c the history has swept the whole envelope: the booked increments telescope to "
                    "D(kappa) = sigma_c delta_c / 2 = G_c exactly, up to rounding of about 100 increments"),
              Check("compression_penetration_traction_rel_err", 1e-12,
                    "in compression the normal traction is the penalty k d_n exactly (docs/method.md §18.4)"),
              ], quick=True)
def cohesive_law_exact(ctx: Context) -> Outcome:
    rows, curves = {}, {}
    err = 0.0
    for name, op in paths().items():
        r = run_path(op)
        scale = LAW.sigma_c
        e = float(np.abs(r["traction"] - r["reference"]).max() / scale)
        rows[name] = {"traction_rel_err": e, "dissipated_per_area": r["dissipated_per_area"],
                      "max_opening_over_delta_c": float(np.linalg.norm(op, axis=1).max() / LAW.delta_c)}
        curves[name] = (op, r["traction"])
        err = max(err, e) if name != "compression" else err
    full = [n for n in ("normal", "shear", "mixed", "unload_reload")]
    diss = max(abs(rows[n]["dissipated_per_area"] / LAW.fracture_energy - 1.0) for n in full)
    measured = {"traction_rel_err": err, "dissipation_rel_err": diss,
                "compression_penetration_traction_rel_err": rows["compression"]["traction_rel_err"]}
    return Outcome(measured=measured, details={"paths": rows, "law": LAW.__dict__ | {"delta_c": LAW.delta_c}},
                   figure=_figure(curves))


def _figure(curves: dict):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    dc, sc = LAW.delta_c, LAW.sigma_c
    for name, (op, t) in curves.items():
        n = op[:, 2]
        if name in ("normal", "unload_reload", "compression"):
            axes[0].plot(n / dc, t[:, 2] / sc, "-", lw=1.2, label=name)
        elif name == "shear":
            axes[1].plot(LAW.shear_factor * op[:, 0] / dc, t[:, 0] / sc / LAW.shear_factor, "-", lw=1.2,
                         label="shear: t_s / beta vs beta d_s")
        else:
            eff = np.sqrt(LAW.shear_factor ** 2 * (op[:, 0] ** 2 + op[:, 1] ** 2) + np.maximum(op[:, 2], 0) ** 2)
            t_eff = np.sqrt(np.sum(t[:, :2] ** 2, axis=1) / LAW.shear_factor ** 2 + t[:, 2] ** 2)
            axes[1].plot(eff / dc, t_eff / sc, "--", lw=1.2, label="mixed: effective traction vs effective opening")
    axes[0].set_xlabel("normal opening / delta_c")
    axes[0].set_ylabel("normal traction / sigma_c")
    axes[0].set_title("normal, unload-reload, compression (penalty clipped)")
    axes[0].set_ylim(-0.5, 1.15)
    axes[1].set_xlabel("effective opening / delta_c")
    axes[1].set_ylabel("effective traction / sigma_c")
    axes[1].set_title(f"shear and mixed (beta = {LAW.shear_factor:g})")
    for ax in axes:
        ax.axhline(0, color="gray", lw=0.6)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
