"""Force-evaluation backends: the numpy reference path and the compiled numba path.

``numpy`` is :func:`ductile.physics.evaluate_mesh` with
:class:`ductile.element.NodeScatter`; ``numba`` is :mod:`ductile.fast` (the
``[fast]`` extra). A simulation names one (``Simulation(backend=...)``, the
scene key ``[physics] backend``, ``--backend`` of ``ductile run``) or takes
the process default (``--backend`` of ``ductile verify`` sets it).
"""

from __future__ import annotations

from .errors import InputError

__all__ = ["BACKENDS", "check_backend", "default_backend", "set_default_backend"]

#: Names of the force-evaluation backends (``[physics] backend`` of a scene, ``--backend``).
BACKENDS = ("numpy", "numba")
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
    if name == "numba":
        try:
            from . import fast  # noqa: F401
        except ImportError as e:
            raise InputError("backend 'numba' needs numba (pip install \"ductile-fracture[fast]\", or "
                             f"pip install -e \".[fast]\" in a checkout): {e}") from None
    return name
