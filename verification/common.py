"""Helpers shared by the verification cases: meshes, fits, plotting."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np



def _meshes_dir() -> Path:
    """The committed meshes: ``ductile_verification/meshes`` in an installed
    wheel, the top-level ``meshes/`` folder in a checkout."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "meshes", here.parent / "meshes"):
        if (candidate / "bar.msh").is_file():
            return candidate
    raise FileNotFoundError(f"the committed meshes are missing (looked in {here / 'meshes'} and "
                            f"{here.parent / 'meshes'})")


#: Folder of the committed meshes (``bar.msh``, ``cube_coarse.msh``, ...).
MESHES = _meshes_dir()

U64 = float(np.finfo(np.float64).eps)  # 2.2e-16, spacing at 1 (2u)
U32 = float(np.finfo(np.float32).eps)  # 1.2e-7


def committed_mesh(name: str):
    """A mesh committed under ``meshes/`` (gmsh versions differ, so tests use these)."""
    from ductile.io import read_mesh

    return read_mesh(MESHES / name)


@functools.lru_cache(maxsize=None)
def box_mesh(size: tuple[float, float, float], h: float, workdir: str):
    """gmsh box mesh, generated once per run (cached in-process and on disk in ``workdir``)."""
    import warnings

    from ductile.errors import CoarseMeshWarning
    from ductile.io import read_mesh
    from ductile.meshing import box

    p = Path(workdir) / f"box_{size[0]:g}x{size[1]:g}x{size[2]:g}_h{h:g}.msh"
    if p.is_file():
        return read_mesh(p)
    with warnings.catch_warnings():
        # a study's coarsest levels (down to one element size across a bar) are chosen, not a slip of unit
        warnings.simplefilter("ignore", CoarseMeshWarning)
        return box(size, h, output=p)


def fit_rate(h: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """Least-squares slope and intercept of ``log err`` against ``log h``."""
    A = np.vstack([np.log(h), np.ones(len(h))]).T
    (k, c), *_ = np.linalg.lstsq(A, np.log(err), rcond=None)
    return float(k), float(c)


def loglog_figure(h, err, rate: float, intercept: float, theory: float, xlabel: str, ylabel: str, title: str):
    """Error against size on log-log axes with the fitted line and the theoretical slope."""
    import matplotlib.pyplot as plt

    h = np.asarray(h, dtype=float)
    err = np.asarray(err, dtype=float)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(h, err, "o", label="measured")
    hh = np.geomspace(h.min(), h.max(), 20)
    ax.loglog(hh, np.exp(intercept) * hh**rate, "-", label=f"fit: rate {rate:.2f}")
    ax.loglog(hh, err[np.argmin(h)] * (hh / h.min()) ** theory, "--", color="gray", label=f"theory: {theory:g}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation (QR of a Gaussian matrix)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q
