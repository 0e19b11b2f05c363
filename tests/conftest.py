"""Shared fixtures: ``backend`` runs a physics test once per force-evaluation backend (numpy, and
numba where the ``[fast]`` extra is installed)."""

from __future__ import annotations

import importlib.util

import pytest

HAVE_NUMBA = importlib.util.find_spec("numba") is not None
BACKEND_NAMES = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed "
                                                                                                "(the [fast] extra)"))]


@pytest.fixture(params=BACKEND_NAMES)
def backend(request):
    """The :class:`ductile.backends.Backend` of each installed backend."""
    from ductile.backends import get_backend

    return get_backend(request.param)
