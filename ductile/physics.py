"""Element physics assembled from the kernels: one batched evaluation.

:func:`evaluate` runs the kernels of :mod:`ductile.kernels` for a stack of
elements with the numpy driver (:mod:`ductile.backends.numpy_driver`, whose
``evaluate_chunk`` holds the order of operations), computing only what is
switched on: no strain rate without viscosity, no plastic update without
plasticity, no tensile/compressive split without fracture. The element
oracle, the time loop and the fracture detection all call it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .backends import numpy_driver as nd
from .backends.numpy_driver import work_array
from .material import Material
from .errors import NonFiniteError

__all__ = ["ElementState", "evaluate", "evaluate_mesh", "work_array", "NonFiniteError", "check_finite"]


def check_finite(name: str, a: np.ndarray, step: int | None = None, index_name: str = "element") -> None:
    """Raise :class:`NonFiniteError` naming the first row of ``a`` that is not finite."""
    a = np.asarray(a)
    if a.size and not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).all(axis=1))
        where = f" at step {step}" if step is not None else ""
        raise NonFiniteError(f"non-finite {name} in {index_name} {int(bad[0])}{where} "
                             f"({bad.size} {index_name}s affected)", element=int(bad[0]), step=step)


@dataclass
class ElementState:
    """Everything one evaluation computed, per element (``None`` when switched off).

    Both backends fill the same fields (:mod:`ductile.backends`).

    Attributes
    ----------
    F : (m, 3, 3) deformation gradient ``P B``.
    strain : (m, 3, 3) ``F^T F - I`` (paper convention, twice Green).
    strain_rate : (m, 3, 3) ``F^T Fdot + Fdot^T F``, or None without viscosity.
    plastic_strain : (m, 3, 3) updated plastic strain, or None without plasticity.
    elastic_strain : (m, 3, 3) ``strain - plastic_strain``.
    stress : (m, 3, 3) paper's sigma = sigma_e + sigma_v (material frame,
        elastic part twice the second Piola-Kirchhoff stress).
    stress_tensile, stress_compressive : (m, 3, 3) or None without split.
    forces : (m, 4, 3) forces the element exerts on its nodes.
    forces_tensile, forces_compressive : (m, 4, 3) or None without split.
    unhealthy : int
        Elements with a non-finite deformation gradient or force, or ``det F <= 0``
        (:func:`ductile.kernels.elastic.healthy`).
    viscous_power : float
        ``sum (vol/4) sigma_v : nu`` [W] (:func:`ductile.kernels.elastic.viscous_power_density`;
        0 without viscosity).
    split_force_scale : float or None
        Largest absolute entry of ``forces_tensile`` and ``forces_compressive``
        (:func:`ductile.element.max_abs`; NaN when one is NaN); None without split.
    """

    F: np.ndarray
    strain: np.ndarray
    strain_rate: np.ndarray | None
    plastic_strain: np.ndarray | None
    elastic_strain: np.ndarray
    stress: np.ndarray
    stress_tensile: np.ndarray | None
    stress_compressive: np.ndarray | None
    forces: np.ndarray
    forces_tensile: np.ndarray | None
    forces_compressive: np.ndarray | None
    unhealthy: int = 0
    viscous_power: float = 0.0
    split_force_scale: float | None = None


def evaluate(B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None,
             material: Material, plastic_strain: np.ndarray | None = None, *,
             viscosity: bool = True, plasticity: bool = True, split: bool = False) -> ElementState:
    """Evaluate strain, stress and nodal forces for a stack of elements (the numpy driver).

    Parameters
    ----------
    B : (m, 4, 3) array
        Shape gradients (:func:`ductile.element.shape_gradients`).
    vol : (m,) array
        Rest volumes.
    x, v : (m, 4, 3) arrays
        World positions and velocities per element (``v`` may be None when
        viscosity is off).
    material : Material
    plastic_strain : (m, 3, 3) array, optional
        Plastic strain before this step (zero if None).
    viscosity : bool
        Compute the strain rate and viscous stress (skipped when the
        material has ``phi = psi = 0``).
    plasticity : bool
        Apply the plastic update (docs/method.md §8.3) before the stress.
    split : bool
        Compute the tensile/compressive split and its forces (fracture).

    Returns
    -------
    ElementState
    """
    fl = nd.flags_of(material, v, plastic_strain, viscosity, plasticity, split)
    x = np.asarray(x, dtype=np.float64)
    vv = None if v is None else np.asarray(v, dtype=np.float64)

    def gather(c: slice) -> tuple:
        return x[c].transpose(2, 1, 0), None if vv is None else vv[c].transpose(2, 1, 0)

    return ElementState(**nd.evaluate_gathered(len(x), gather, np.asarray(B, dtype=np.float64),
                                                np.asarray(vol, dtype=np.float64), plastic_strain, material, fl, None))


#: Elements per chunk of :func:`evaluate_mesh`: the temporaries of one chunk stay in cache.
CHUNK = 4096  # as ductile.backends.numpy_driver.CHUNK


def evaluate_mesh(B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None, tets: np.ndarray,
                  material: Material, plastic_strain: np.ndarray | None = None, *, viscosity: bool = True,
                  plasticity: bool = True, split: bool = False, chunk: int = CHUNK,
                  out: dict | None = None) -> ElementState:
    """:func:`evaluate` over a whole mesh, chunk by chunk (the same numbers, bit for bit).

    ``x`` and ``v`` are the nodal ``(n, 3)`` arrays; each chunk gathers its
    element nodes itself, so neither the ``(m, 4, 3)`` gathers nor any
    intermediate of :func:`evaluate` exist for the whole mesh at once: only
    the outputs do. Per-element formulas, so chunking changes no result.
    ``out`` is an optional workspace (a dict, filled on first use) whose
    arrays are reused for the outputs when their shapes fit: the caller
    promises not to keep an earlier result of the same workspace (the time
    loop alternates two).
    """
    fl = nd.flags_of(material, v, plastic_strain, viscosity, plasticity, split)
    xT = np.ascontiguousarray(np.asarray(x, dtype=np.float64).T)
    vT = None if v is None or not fl.viscous else np.ascontiguousarray(np.asarray(v, dtype=np.float64).T)
    tets = np.asarray(tets)

    def gather(c: slice) -> tuple:
        t = tets[c].T
        return xT[:, t], None if vT is None else vT[:, t]

    return ElementState(**nd.evaluate_gathered(len(tets), gather, np.asarray(B, dtype=np.float64),
                                                np.asarray(vol, dtype=np.float64), plastic_strain, material, fl, out,
                                                chunk))
