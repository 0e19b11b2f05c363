"""The :class:`Backend` contract and the registry each backend adds itself to where it is defined
(as meshio's ``register_format``): :mod:`ductile.backends.numpy_backend`,
:mod:`ductile.backends.numba_driver`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ..material import Material
    from ..physics import ElementState

__all__ = ["Backend", "NodeSum", "register_backend", "registered"]


class NodeSum(Protocol):
    """The element-to-node sum of one mesh (built once per mesh)."""

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Sum ``values`` (m, 4, ...) into ``(n_nodes, ...)``."""
        ...

    def separation_eigenpairs(self, f_plus: np.ndarray, f_minus: np.ndarray, rtol: float = 1e-14,
                              scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Largest eigenpair of every node's separation tensor (docs/method.md §5.4)."""
        ...


class Backend(Protocol):
    """What a force-evaluation backend provides; every method returns complete results (the same
    fields on every backend)."""

    name: str

    def evaluate_mesh(self, B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None,
                      tets: np.ndarray, material: Material, plastic_strain: np.ndarray | None = None, *,
                      viscosity: bool = True, plasticity: bool = True, split: bool = False,
                      out: dict | None = None) -> ElementState:
        """:func:`ductile.physics.evaluate_mesh` (nodal ``x``, ``v``)."""
        ...

    def node_sum(self, tets: np.ndarray, n_nodes: int) -> NodeSum:
        """The mesh's element-to-node sum with its separation eigenpairs."""
        ...

    def step_terms(self, x: np.ndarray, tets: np.ndarray, B: np.ndarray, material: Material,
                   plastic_strain: np.ndarray | None = None, viscosity: bool = True) -> dict[str, np.ndarray]:
        """The stable-step terms of every element (:func:`ductile.integrate.element_step_bounds`)
        and its smallest height ``h``: the ``terms`` of :func:`ductile.integrate.stable_time_step`."""
        ...


_REGISTRY: dict[str, Any] = {}


def register_backend(backend: Backend) -> Backend:
    """Add ``backend`` under its ``name`` (called by the module that defines it); returns it."""
    _REGISTRY[backend.name] = backend
    return backend


def registered(name: str) -> Backend | None:
    """The registered backend of that name, or None."""
    return _REGISTRY.get(name)
