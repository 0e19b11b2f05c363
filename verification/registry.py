"""Case registry: every verification case declares its checks *before* it runs.

A case is a function ``run(ctx) -> Outcome`` registered with :func:`case`.
The decorator records, ahead of any computation, the case's name, whether it
belongs to the quick (CI) subset, and one :class:`Check` per measured figure:
the figure's name, the comparison (``<=`` an upper bound, ``>=`` a lower
bound), the tolerance and the reason for it. The case then returns the
measured values (one per check), free-form details for the report and
optionally a matplotlib figure. The runner (:mod:`verification.runner`)
decides pass or fail from the declared checks alone, so a case cannot move
its own goal posts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

__all__ = ["Check", "Outcome", "Context", "Case", "case", "CASES", "select"]


@dataclass(frozen=True)
class Check:
    """One measured figure and its declared acceptance bound.

    Parameters
    ----------
    name : str
        Key of the measured value in :attr:`Outcome.measured`.
    tolerance : float
        The bound.
    reason : str
        Why this bound (the error model it comes from).
    op : {"<=", ">="}
        ``"<="``: pass when measured <= tolerance; ``">="``: measured >= tolerance.
    """

    name: str
    tolerance: float
    reason: str
    op: str = "<="

    def __post_init__(self) -> None:
        if self.op not in ("<=", ">="):
            raise ValueError(f"check '{self.name}': op must be '<=' or '>=', got {self.op!r}")

    def passes(self, value: float) -> bool:
        """Whether a measured value satisfies the bound (NaN never does)."""
        if value is None or not math.isfinite(float(value)):
            return False
        return float(value) <= self.tolerance if self.op == "<=" else float(value) >= self.tolerance


@dataclass
class Outcome:
    """What a case measured.

    Attributes
    ----------
    measured : dict of str to float
        One value per declared check (missing values fail the check).
    details : dict
        JSON-ready extra numbers for the report (tables, levels, rates).
    figure : matplotlib Figure or None
        Written to ``paper/figures/<case>.png`` by the runner.
    """

    measured: dict[str, float]
    details: dict[str, Any] = field(default_factory=dict)
    figure: Any = None


@dataclass
class Context:
    """What the runner hands to a case.

    Attributes
    ----------
    quick : bool
        True in the CI subset: cases may use fewer or smaller levels there,
        never different tolerances.
    workdir : Path
        Scratch directory for meshes and intermediate files.
    progress : bool
        Whether the case may show a progress bar.
    """

    quick: bool
    workdir: Path
    progress: bool = True


@dataclass(frozen=True)
class Case:
    """A registered verification case (see :func:`case`)."""

    name: str
    title: str
    checks: tuple[Check, ...]
    quick: bool
    run: Callable[[Context], Outcome]
    module: str

    def describe(self) -> dict[str, Any]:
        """JSON-ready declaration (name, title, checks with tolerances and reasons)."""
        return {
            "name": self.name, "title": self.title, "quick": self.quick,
            "checks": [{"name": c.name, "op": c.op, "tolerance": c.tolerance, "reason": c.reason}
                       for c in self.checks],
        }


#: All registered cases, in registration order.
CASES: dict[str, Case] = {}


def case(name: str, title: str, checks: list[Check] | tuple[Check, ...], quick: bool = False
         ) -> Callable[[Callable[[Context], Outcome]], Callable[[Context], Outcome]]:
    """Register a verification case.

    Parameters
    ----------
    name : str
        Unique identifier (also the file name of its JSON and PNG).
    title : str
        One line for the table.
    checks : sequence of Check
        Declared before the case runs.
    quick : bool
        Member of the quick (CI) subset.
    """
    if not checks:
        raise ValueError(f"case '{name}' declares no check")

    def deco(fn: Callable[[Context], Outcome]) -> Callable[[Context], Outcome]:
        if name in CASES:
            raise ValueError(f"duplicate verification case '{name}'")
        CASES[name] = Case(name, title, tuple(checks), quick, fn, fn.__module__)
        return fn

    return deco


def select(names: list[str] | None = None, quick: bool = False) -> list[Case]:
    """Cases to run: the named ones (any membership), else all or the quick ones.

    Raises
    ------
    KeyError
        For an unknown name, listing the known ones.
    """
    from . import cases  # noqa: F401  (registers every case)

    if names:
        unknown = [n for n in names if n not in CASES]
        if unknown:
            raise KeyError(f"unknown verification case(s) {', '.join(unknown)} (known: {', '.join(CASES)})")
        return [CASES[n] for n in names]
    return [c for c in CASES.values() if c.quick or not quick]
