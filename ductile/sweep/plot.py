"""``ductile sweep plot``: any column of a sweep's table against any other, with matplotlib.

With both axes logarithmic, each group (one per ``hue`` value, or all
points) gets a least-squares line in log-log and its slope in the legend:
the convergence rate of an error against an element size, for example.
A point that a logarithmic axis cannot show (zero or negative) is left out
and said: the count is reported and written beside the fitted slope, which
then fits the remaining points only. Each axis is labelled with its column
and the column's SI unit (:func:`column_unit`): ``mesh.box.h [m]``,
``energies.final.kinetic [J]``, ``steps [-]``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from .table import columns, read_table

__all__ = ["axis_label", "column_unit", "fit_slope", "plot_table"]

# Units of the keys that are not fields of the parameter dataclasses
# (ductile.params carries the units of [physics], [time], [output],
# [fracture] and the contact law): the mesh and material keys of a scene
# (docs/scenes.md), the summary.json keys and the derived results.
_MESH_UNITS = {"size": "m", "h": "m", "origin": "m", "radius": "m", "length": "m", "center": "m"}
_MATERIAL_UNITS = {"lambda": "Pa", "mu": "Pa", "young": "Pa", "poisson": "-", "phi": "Pa s", "psi": "Pa s",
                   "density": "kg/m^3", "toughness": "N", "fracture_stress": "Pa", "elastic_limit": "-",
                   "plastic_limit": "-"}
_RESULT_UNITS = {"energies": "J", "energy_balance": "J", "wall_time": "s", "case_wall_time": "s", "dt": "s",
                 "simulated_time": "s", "first_fracture_time": "s", "crack_area": "m^2", "steps": "-",
                 "fragments": "-", "case": "-", "elements": "-", "nodes": "-", "events": "-", "splits": "-",
                 "area": "m^2", "min_quality": "-", "min_volume_ratio": "-", "kinetic_energy_change": "J",
                 "t": "s", "exit_status": "-"}


def fit_slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Slope and intercept of the least-squares line of ``log y`` against ``log x``."""
    A = np.vstack([np.log(x), np.ones(len(x))]).T
    (k, c), *_ = np.linalg.lstsq(A, np.log(y), rcond=None)
    return float(k), float(c)


def _number(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def column_unit(column: str) -> str | None:
    """The SI unit of a sweep table column, ``"-"`` for a count or ratio, None when unknown.

    Parameters
    ----------
    column : str
        An override key (``mesh.box.h``, ``material.young``, ``time.dt``,
        ``obstacle[0].stiffness``), a ``collect`` path of ``summary.json``
        (``energies.final.kinetic``, ``fracture.crack.area``) or a derived
        result (``wall_time``).

    Examples
    --------
    >>> from ductile.sweep.plot import column_unit
    >>> column_unit("mesh.box.h"), column_unit("energies.final.kinetic"), column_unit("time.duration")
    ('m', 'J', 's')
    """
    from ..params import TABLES, spec_of

    parts = [p.split("[")[0] for p in column.split(".")]
    head, leaf = parts[0], parts[-1]
    try:
        if head in TABLES and len(parts) == 2:  # [obstacle] is the contact law's table
            return spec_of(TABLES[head], leaf).unit or "-"
    except KeyError:
        pass
    if head == "mesh":
        return _MESH_UNITS.get(leaf)
    if head == "material":
        return _MATERIAL_UNITS.get(leaf)
    if head in _RESULT_UNITS:
        return _RESULT_UNITS[head]
    return _RESULT_UNITS.get(leaf)


def axis_label(column: str) -> str:
    """``column [unit]`` (``column [unit unknown]`` when :func:`column_unit` does not know it)."""
    unit = column_unit(column)
    return f"{column} [{unit if unit is not None else 'unit unknown'}]"


def plot_table(sweep_dir: str | Path, x: str, y: str, hue: str | None = None, logx: bool = False,
               logy: bool = False, output: str | Path | None = None,
               report: Callable[[str], None] | None = None) -> tuple[Path, dict]:
    """Draw ``y`` against ``x`` over the cases with status ``ok``.

    Parameters
    ----------
    sweep_dir : path
    x, y : str
        Column names of the table (parameters, results, ``case_wall_time`` ...).
    hue : str, optional
        Column whose values split the points into coloured groups.
    logx, logy : bool
    output : path, optional
        The PNG (``.png`` is added to a name without a suffix), or an
        existing folder to write the default name into. Default:
        ``SWEEP_DIR/plot_<y>_vs_<x>[_by_<hue>].png``.
    report : callable, optional
        Receives one line per group that lost points to a logarithmic axis
        (how many, why, and what the slope then fits).

    Returns
    -------
    path : Path
        The PNG written.
    slopes : dict
        Group label -> fitted log-log slope (only when both axes are log).

    Raises
    ------
    InputError
        For an unknown column, or when no case has numbers in both columns
        (positive ones, on logarithmic axes).
    """
    rows = read_table(sweep_dir)
    cols = columns(rows)
    for name, c in (("--x", x), ("--y", y), ("--hue", hue)):
        if c is not None and c not in cols:
            raise InputError(f"{name} {c!r} is not a column of {sweep_dir}/results.jsonl "
                             f"(columns: {', '.join(cols)})")
    groups, dropped = _groups(rows, x, y, hue, logx, logy)
    if not groups:
        raise InputError(f"no completed case has numbers in both {x!r} and {y!r}"
                         + (f" (positive, for log axes: {sum(dropped.values())} points are zero or negative)"
                            if logx or logy else ""))
    for label, n in dropped.items():
        if n and report is not None:
            left = len(groups.get(label, []))
            what = " or ".join(f"{c} <= 0" for c, on in ((x, logx), (y, logy)) if on)
            report(f"{label}: left out {n} of {n + left} points with {what} (a log axis cannot show them)"
                   + ("; the fitted slope uses the other " + str(left) if logx and logy else ""))
    out = _output(sweep_dir, x, y, hue, output)
    return out, _draw(groups, dropped, x, y, logx, logy, f"{Path(sweep_dir).resolve().name}: {y} vs {x}", out)


def _draw(groups: dict, dropped: dict, x: str, y: str, logx: bool, logy: bool, title: str, out: Path) -> dict:
    """Draw the groups into ``out``; returns the fitted log-log slope of each group (both axes log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    slopes = {}
    try:
        for i, (label, pts) in enumerate(groups.items()):
            pts.sort()
            px, py = np.array(pts).T
            color = f"C{i % 10}"
            lab = label
            if logx and logy and len(pts) >= 2 and len(set(px)) >= 2:
                k, c0 = fit_slope(px, py)
                slopes[label] = k
                xx = np.geomspace(px.min(), px.max(), 20)
                ax.plot(xx, np.exp(c0) * xx**k, "-", color=color, lw=1, alpha=0.7)
                lab = f"{label}: slope {k:.3g}" + (f" ({dropped[label]} points <= 0 left out)"
                                                    if dropped.get(label) else "")
            ax.plot(px, py, "o" if logx and logy else "o-", color=color, label=lab)
        ax.set_xscale("log" if logx else "linear")
        ax.set_yscale("log" if logy else "linear")
        ax.set_xlabel(axis_label(x))
        ax.set_ylabel(axis_label(y))
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out)
    finally:
        plt.close(fig)
    return slopes


def _groups(rows: list[dict], x: str, y: str, hue: str | None, logx: bool,
            logy: bool) -> tuple[dict[str, list[tuple[float, float]]], dict[str, int]]:
    """Points by group, and per group the points a log axis cannot show (zero or negative)."""
    groups: dict[str, list[tuple[float, float]]] = {}
    dropped: dict[str, int] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        px, py = _number(r.get(x)), _number(r.get(y))
        if px is None or py is None:
            continue
        label = "all cases" if hue is None else f"{hue} = {r.get(hue)}"
        if (logx and px <= 0) or (logy and py <= 0):
            dropped[label] = dropped.get(label, 0) + 1
            continue
        groups.setdefault(label, []).append((px, py))
    return groups, dropped


def _output(sweep_dir: str | Path, x: str, y: str, hue: str | None, output: str | Path | None) -> Path:
    """Where the PNG goes: ``output`` (``.png`` added without a suffix), inside it when a folder, else the default."""
    def safe(s: str) -> str:
        return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in s)

    name = f"plot_{safe(y)}_vs_{safe(x)}" + (f"_by_{safe(hue)}" if hue else "") + ".png"
    if output is None:
        return Path(sweep_dir) / name
    out = Path(output)
    if out.is_dir() or str(output).endswith(("/", "\\")):
        out.mkdir(parents=True, exist_ok=True)
        return out / name
    return out if out.suffix else out.with_name(out.name + ".png")
