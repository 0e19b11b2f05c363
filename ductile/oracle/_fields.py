"""One field of an oracle output against the expected one under the tolerance rule (docs/oracle-tolerance.md).

Shared by the element and separation comparison (:mod:`ductile.oracle.compare`) and the canonical
fracture comparison (:mod:`ductile.oracle._fracture_compare`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import OracleInputError

__all__ = ["compare_fields"]


def compare_fields(expected: np.ndarray, got: np.ndarray, name: str, rtol: float, atol: Any,
                   what: str = "element") -> tuple[list[str], float]:
    """Differences of one field stacked over entities; returns (problems, largest ``|diff|`` / allowed).

    ``atol`` is one floor for every entity or one per entity (a list as long as the field).
    """
    E, G = np.asarray(expected, dtype=float), np.asarray(got, dtype=float)
    if E.shape != G.shape:
        return [f"field '{name}' has shape {G.shape}, expected {E.shape}"], np.inf
    if E.size == 0:
        return [], 0.0
    a = np.asarray(atol, dtype=float)
    if a.ndim and a.shape != (len(E),):
        raise OracleInputError(f"tolerance.atol.{name}: {a.size} floors for {len(E)} entries")
    allowed = rtol * float(np.abs(E).max()) + a
    d = np.abs(G - E).reshape(len(E), -1).max(axis=1) if E.ndim > 1 else np.abs(G - E)
    allowed = np.broadcast_to(allowed, d.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(allowed > 0, d / np.where(allowed > 0, allowed, 1.0), np.where(d == 0, 0.0, np.inf))
    bad = np.flatnonzero(~(d <= allowed))
    worst = float(ratio.max()) if np.isfinite(d).all() else np.inf
    if bad.size:
        i = int(bad[0])
        ai = float(a) if not a.ndim else float(a[i])
        return [f"field '{name}' {what} {i}: |diff| {d[i]:.3g} > allowed {allowed[i]:.3g} "
                f"(rtol {rtol:g} * {np.abs(E).max():.3g} + atol {ai:.3g}); {bad.size} differ"], worst
    return [], worst
