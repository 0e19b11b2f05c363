"""The numpy backend (the reference): :func:`ductile.physics.evaluate_mesh`, the sparse node sum
:class:`ductile.element.NodeScatter` and :func:`ductile.integrate.element_step_bounds`, registered
as ``numpy``."""

from __future__ import annotations

import numpy as np

from .. import element as el
from ..integrate import element_step_bounds
from ..material import Material
from ..physics import ElementState, evaluate_mesh
from .registry import register_backend

__all__ = ["NumpyBackend", "BACKEND"]


class NumpyBackend:
    """The :class:`ductile.backends.registry.Backend` of the numpy driver."""

    name = "numpy"

    def evaluate_mesh(self, B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None,
                      tets: np.ndarray, material: Material, plastic_strain: np.ndarray | None = None, *,
                      viscosity: bool = True, plasticity: bool = True, split: bool = False,
                      out: dict | None = None) -> ElementState:
        """:func:`ductile.physics.evaluate_mesh` (velocities only read with viscosity)."""
        return evaluate_mesh(B, vol, x, v if viscosity else None, tets, material, plastic_strain,
                             viscosity=viscosity, plasticity=plasticity, split=split, out=out)

    def node_sum(self, tets: np.ndarray, n_nodes: int) -> el.NodeScatter:
        """:class:`ductile.element.NodeScatter` of the mesh."""
        return el.NodeScatter(tets, n_nodes)

    def step_terms(self, x: np.ndarray, tets: np.ndarray, B: np.ndarray, material: Material,
                   plastic_strain: np.ndarray | None = None, viscosity: bool = True) -> dict[str, np.ndarray]:
        """:func:`ductile.integrate.element_step_bounds` and :func:`ductile.element.min_heights` of the
        elements (nodal ``x``)."""
        xe = np.asarray(x)[np.asarray(tets)]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # such an element is refused later
            return dict(element_step_bounds(xe, material, B=B, plastic_strain=plastic_strain, viscosity=viscosity),
                        h=el.min_heights(xe))


BACKEND = register_backend(NumpyBackend())
