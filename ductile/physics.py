"""Element physics assembled from the kernels: one batched evaluation.

:func:`evaluate` chains the formulas of :mod:`ductile.element` (and
:mod:`ductile.plasticity`) for a stack of elements, computing only what is
switched on: no strain rate without viscosity, no plastic update without
plasticity, no tensile/compressive split without fracture. The element
oracle, the time loop and the fracture detection all call it, so there is one
place where the order of operations lives.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from . import element as el
from .material import Material
from .errors import NonFiniteError
from .plasticity import plastic_update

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
    """Everything one evaluation computed, per element (``None`` when off).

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
    unhealthy : int or None
        Elements with a non-finite deformation gradient or force, or ``det F <= 0``,
        when the evaluation counted them (the compiled path does, in the same pass);
        None when it did not.
    viscous_power : float or None
        ``sum (vol/4) sigma_v : nu`` [W] (:func:`ductile.energy.viscous_power` of
        ``strain_rate``; 0 without viscosity) when the evaluation summed it in its own
        pass (the compiled path does); None when it did not.
    split_force_scale : float or None
        Largest absolute entry of ``forces_tensile`` and ``forces_compressive``
        (:func:`ductile.element.max_abs`; NaN when one is NaN) when the evaluation took
        it in its own pass (the compiled path does, with the split); None when it did not.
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
    unhealthy: int | None = None
    viscous_power: float | None = None
    split_force_scale: float | None = None


def evaluate(B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None,
             material: Material, plastic_strain: np.ndarray | None = None, *,
             viscosity: bool = True, plasticity: bool = True, split: bool = False) -> ElementState:
    """Evaluate strain, stress and nodal forces for a stack of elements.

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
    F = el.deformation_gradient(x, B)
    eps = el.strain(F)
    eps_p = None
    if plasticity:
        prev = np.zeros_like(eps) if plastic_strain is None else plastic_strain
        eps_p = plastic_update(eps, prev, material.elastic_limit, material.plastic_limit)
        eps_e = eps - eps_p
    elif plastic_strain is not None:
        eps_e = eps - plastic_strain
        eps_p = plastic_strain
    else:
        eps_e = eps
    sigma = el.elastic_stress(eps_e, material.lam, material.mu)
    nu = None
    if viscosity and material.viscous:
        if v is None:
            raise ValueError("viscosity needs velocities")
        nu = el.strain_rate(F, el.deformation_gradient(v, B))
        sigma += el.viscous_stress(nu, material.phi, material.psi)
    f = el.nodal_forces(F, sigma, B, vol)
    sp = sm = fp = fm = None
    if split:
        sp, sm = el.split_stress(sigma)
        fp = el.nodal_forces(F, sp, B, vol)
        fm = el.nodal_forces(F, sm, B, vol)
    return ElementState(F, eps, nu, eps_p, eps_e, sigma, sp, sm, f, fp, fm)


def work_array(work: dict | None, name: str, shape: tuple) -> np.ndarray:
    """``work[name]`` if it has ``shape``, else a new float64 array (kept in ``work`` when given)."""
    if work is None:
        return np.empty(shape)
    a = work.get(name)
    if a is None or a.shape != shape:
        a = work[name] = np.empty(shape)
    return a


#: Elements per chunk of :func:`evaluate_mesh`: the temporaries of one chunk stay in cache.
CHUNK = 4096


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
    m = len(tets)
    first = evaluate(B[:0], vol[:0], x[tets[:0]], None if v is None else v[tets[:0]], material,
                     None if plastic_strain is None else plastic_strain[:0], viscosity=viscosity,
                     plasticity=plasticity, split=split)
    names = [f.name for f in fields(ElementState)]
    work, out = out, {}
    for k in names:
        a = getattr(first, k)
        same = [j for j in out if a is not None and getattr(first, j) is a]
        out[k] = out[same[0]] if same else (None if a is None else work_array(work, k, (m,) + a.shape[1:]))
    fill = [k for k in names if out[k] is not None and not any(out[j] is out[k] for j in names[:names.index(k)])]
    if not plasticity and plastic_strain is not None:  # passed through unchanged, as evaluate does
        out["plastic_strain"] = plastic_strain
        fill.remove("plastic_strain")
    for i in range(0, m, chunk):
        c = slice(i, min(m, i + chunk))
        t = tets[c]
        es = evaluate(B[c], vol[c], x[t], None if v is None else v[t], material,
                      None if plastic_strain is None else plastic_strain[c], viscosity=viscosity,
                      plasticity=plasticity, split=split)
        for k in fill:
            out[k][c] = getattr(es, k)
    return ElementState(**out)
