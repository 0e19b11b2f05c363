"""A mesh convergence study on gmsh meshes: the strain energy of a smooth deformation.

A block of 0.2 x 0.2 x 0.2 m of the built-in ``vibrating_bar`` scene's
material is meshed by gmsh at four element sizes ``h``; on each mesh the
nodes are moved to ``x = X + u(X)`` for one smooth displacement field and
ductile's elastic energy (``Simulation.energy()["elastic"]``) is compared
with the exact energy of ``u``, the integral over the bar of the papers'
energy density ``lambda/8 tr(eps)^2 + mu/4 eps:eps`` with ``eps = F^T F - I``
(docs/method.md section 5), by a 16^3-point Gauss-Legendre rule (exact to
far below the errors measured here).

Linear tetrahedra interpolate ``u`` with gradients accurate to O(h), and the
energy error is the square of that error plus a term that integrates to
O(h^2) as well, so the error falls as ``h^2``: the fitted log-log slope is
about 2 (unstructured meshes scatter it by a few tenths).

Run: ``python examples/convergence_energy.py OUTDIR`` (writes ``OUTDIR/convergence_energy.png``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SIZE = (0.2, 0.2, 0.2)
H = (0.045, 0.032, 0.022, 0.015)
A = 0.005  # displacement amplitude [m]


def displacement(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``u(X)`` and its gradient ``du_i/dX_j`` at points ``X`` (k, 3)."""
    kx = ky = np.pi / SIZE[0]
    x, y, z = X.T
    u = np.stack([A * np.sin(kx * x) * np.cos(ky * y), A * np.sin(kx * x) * np.sin(ky * z),
                  0.5 * A * np.cos(kx * x) * np.sin(ky * y)], axis=1)
    g = np.zeros((len(X), 3, 3))
    g[:, 0, 0] = A * kx * np.cos(kx * x) * np.cos(ky * y)
    g[:, 0, 1] = -A * ky * np.sin(kx * x) * np.sin(ky * y)
    g[:, 1, 0] = A * kx * np.cos(kx * x) * np.sin(ky * z)
    g[:, 1, 2] = A * ky * np.sin(kx * x) * np.cos(ky * z)
    g[:, 2, 0] = -0.5 * A * kx * np.sin(kx * x) * np.sin(ky * y)
    g[:, 2, 1] = 0.5 * A * ky * np.cos(kx * x) * np.cos(ky * y)
    return u, g


def exact_energy(lam: float, mu: float, n: int = 16) -> float:
    """The energy of ``u`` over the bar by an ``n^3`` Gauss-Legendre rule."""
    t, w = np.polynomial.legendre.leggauss(n)
    axes = [(0.5 * s * (t + 1.0), 0.5 * s * w) for s in SIZE]
    X = np.stack(np.meshgrid(*[a[0] for a in axes], indexing="ij"), axis=-1).reshape(-1, 3)
    W = np.einsum("i,j,k->ijk", *[a[1] for a in axes]).ravel()
    _, g = displacement(X)
    F = np.eye(3) + g
    eps = np.einsum("kji,kjl->kil", F, F) - np.eye(3)
    tr = np.trace(eps, axis1=1, axis2=2)
    density = lam / 8.0 * tr**2 + mu / 4.0 * np.einsum("kij,kij->k", eps, eps)
    return float(W @ density)


def main(outdir: str | Path) -> dict[str, object]:
    """Run the study; return the sizes, errors and the fitted slope."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ductile.meshing import box
    from ductile.scene import build_simulation
    from ductile.sweep.plot import fit_slope

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    hs, errors, elements = [], [], []
    exact = None
    for h in H:
        mesh = box(SIZE, h)
        sim = build_simulation("vibrating_bar", mesh=mesh)
        if exact is None:
            exact = exact_energy(sim.material.lam, sim.material.mu)
        X = np.asarray(sim.state.rest, dtype=np.float64)
        sim.state.x[:] = X + displacement(X)[0]
        hs.append(float(np.mean(np.linalg.norm(X[mesh.tets[:, 1:]] - X[mesh.tets[:, :1]], axis=2))))
        errors.append(abs(sim.energy()["elastic"] - exact) / exact)
        elements.append(len(mesh.tets))
    slope, c = fit_slope(np.array(hs), np.array(errors))
    fig, ax = plt.subplots(figsize=(5.5, 4), dpi=130)
    ax.loglog(hs, errors, "o", color="#1f77b4", label="ductile, gmsh meshes")
    hh = np.geomspace(min(hs), max(hs), 10)
    ax.loglog(hh, np.exp(c) * hh**slope, "-", color="#1f77b4", lw=1, label=f"fit: slope {slope:.2f}")
    ax.loglog(hh, errors[0] * (hh / hs[0]) ** 2, "--", color="0.4", lw=1, label="slope 2 (P1 theory)")
    for h, e, m in zip(hs, errors, elements):
        ax.annotate(f"{m} el.", (h, e), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_xlabel("mean edge length h [m]")
    ax.set_ylabel("relative energy error |W_h - W| / W [-]")
    ax.set_title(f"strain energy of a smooth deformation, exact W = {exact:.4g} J", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "convergence_energy.png")
    plt.close(fig)
    return {"h": hs, "errors": errors, "elements": elements, "slope": slope, "exact": exact}


if __name__ == "__main__":
    r = main(sys.argv[1] if len(sys.argv) > 1 else ".")
    print(f"slope {r['slope']:.3f}; relative errors {', '.join(f'{e:.3g}' for e in r['errors'])}")
