"""docs/method.md names, per section, the kernel function of :mod:`ductile.kernels` that implements
it: every name it gives exists, and every public kernel is named there."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

from ductile.kernels import KERNEL_MODULES

ROOT = Path(__file__).resolve().parents[1]


def _named_kernels() -> set[str]:
    return set(re.findall(r"`(ductile\.kernels\.[a-z_]+\.[a-z_0-9]+)`", (ROOT / "docs" / "method.md").read_text()))


def test_method_doc_names_existing_kernels_and_every_kernel():
    named = _named_kernels()
    assert len(named) >= 15
    for name in sorted(named):
        mod, _, fn = name.rpartition(".")
        assert callable(getattr(importlib.import_module(mod), fn, None)), f"docs/method.md names {name}: not found"
    public = {f"{m.__name__}.{f}" for m in KERNEL_MODULES for f in m.__all__}
    assert public - named == set(), "kernels docs/method.md does not name"
