"""Force-evaluation backends: drivers of the kernels of :mod:`ductile.kernels`.

``numpy`` (:mod:`ductile.backends.numpy_backend` on the reference driver
:mod:`ductile.backends.numpy_driver`: the kernels on component-first stacks)
and ``numba`` (:mod:`ductile.backends.numba_driver`: the same kernel
functions compiled, the ``[fast]`` extra). Each implements the
:class:`Backend` contract (:mod:`ductile.backends.registry`) and registers
itself where it is defined; :func:`get_backend` imports a backend's module on
first use (the numpy path never imports numba). A simulation names one
(``Simulation(backend=...)``, the scene key ``[physics] backend``,
``--backend`` of ``ductile run``) or takes the process default (``--backend``
of ``ductile verify`` sets it).
"""

from __future__ import annotations

import importlib

from ..errors import InputError
from .registry import Backend, NodeSum, register_backend, registered

__all__ = ["BACKENDS", "Backend", "NodeSum", "check_backend", "default_backend", "set_default_backend",
           "get_backend", "register_backend"]

#: The module that defines (and registers) each backend.
_MODULES = {"numpy": "ductile.backends.numpy_backend", "numba": "ductile.backends.numba_driver"}
#: Names of the force-evaluation backends (``[physics] backend`` of a scene, ``--backend``).
BACKENDS = tuple(_MODULES)
_default = {"backend": "numpy"}


def default_backend() -> str:
    """The backend of simulations that do not name one (``numpy`` unless set)."""
    return _default["backend"]


def set_default_backend(name: str) -> None:
    """Set the process-wide default backend (``ductile verify --backend``)."""
    _default["backend"] = check_backend(name)


def check_backend(name: str) -> str:
    """Validate a backend name; ``numba`` must be importable (the ``[fast]`` extra).

    Raises
    ------
    InputError
        Unknown name, or numba not installed (a ``ValueError``).
    """
    if name not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if registered(name) is None:
        try:
            importlib.import_module(_MODULES[name])
        except ImportError as e:
            raise InputError(f"backend {name!r} needs numba (pip install \"ductile-fracture[fast]\", or "
                             f"pip install -e \".[fast]\" in a checkout): {e}") from None
    return name


def get_backend(name: str) -> Backend:
    """The backend of that name (its module imported on first use; :func:`check_backend` rules)."""
    check_backend(name)
    b = registered(name)
    assert b is not None  # the module registered it
    return b
