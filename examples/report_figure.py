"""A figure for a report, drawn from the files a run directory holds.

``ductile run`` writes ``energy.csv`` (every energy term at every recorded
step), ``fracture_events.jsonl`` (one JSON line per fracture event) and
``summary.json``; this script runs the built-in ``bar_break`` scene for its
first 25 ms (the grips ramp up, the bar cracks near a grip at about 14 ms)
and draws, on one time axis, the energy terms and the bookkeeping balance
(top) and the cumulative number of splits and crack faces (bottom), with
units and the first fracture marked. It reads the files with the standard
library and numpy only, as a report script would.

The balance column is ``kinetic + elastic + dissipated - work - fracture
kinetic change - E0`` (docs/method.md, energy ledger); the script recomputes
it from the other columns and returns the largest difference to the
written one together with the largest |balance| relative to the largest
energy term.

Run: ``python examples/report_figure.py OUTDIR`` (writes ``OUTDIR/report_figure.png`` and the run
directory ``OUTDIR/run/``).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

SCENE, DURATION = "bar_break", 0.025


def read_run(run: Path) -> tuple[dict[str, np.ndarray], list[dict], dict]:
    """``energy.csv`` as columns, the fracture events, ``summary.json``."""
    with open(run / "energy.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    energy = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    events = [json.loads(line) for line in (run / "fracture_events.jsonl").read_text().splitlines() if line]
    return energy, events, json.loads((run / "summary.json").read_text())


def main(outdir: str | Path) -> dict[str, float]:
    """Run the scene, draw the figure; return the checks of the run's own bookkeeping."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    run = out / "run"
    subprocess.run([sys.executable, "-m", "ductile", "run", SCENE, "-o", str(run), "--quiet", "--overwrite",
                    "--duration", str(DURATION), "--frames", "2"], check=True, capture_output=True, text=True)
    e, events, summary = read_run(run)
    dissipated = e["viscous_dissipation"] + e["plastic_dissipation"] + e["damping_dissipation"]
    work = e["external_work"] + e["contact_work"] + e["constraint_work"]
    total0 = e["kinetic"][0] + e["elastic"][0]
    balance = e["kinetic"] + e["elastic"] + dissipated - work - e["fracture_kinetic_change"] - total0
    splits = [ev for ev in events if ev.get("kind") == "fracture" and ev.get("status") == "split"]
    t_split = np.array([ev["time"] for ev in splits])
    faces = np.cumsum([ev["crack_faces"] for ev in splits])

    fig, (a, b) = plt.subplots(2, 1, figsize=(6.5, 5.2), dpi=130, sharex=True, height_ratios=(2, 1))
    for label, y, style in (("kinetic", e["kinetic"], "-"), ("elastic", e["elastic"], "-"),
                            ("dissipated (viscous)", dissipated, "-"), ("work of the grips", work, "-"),
                            ("balance", e["balance"], "--")):
        a.plot(e["t"] * 1e3, y * 1e3, style, lw=1.3, label=label)
    a.set_ylabel("energy [mJ]")
    a.legend(fontsize=8, loc="upper left")
    b.step(np.r_[0.0, t_split] * 1e3, np.r_[0, np.arange(1, len(splits) + 1)], where="post", label="splits")
    b.step(np.r_[0.0, t_split] * 1e3, np.r_[0, faces], where="post", label="crack faces")
    b.set_ylabel("count [-]")
    b.set_xlabel("time [ms]")
    b.legend(fontsize=8, loc="upper left")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        if len(t_split):
            ax.axvline(t_split[0] * 1e3, color="0.5", lw=0.8, ls=":")
    a.set_title(f"{SCENE}: first fracture at {t_split[0] * 1e3:.1f} ms, "
                f"{summary['fracture']['fragments']} fragments at {DURATION * 1e3:g} ms", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "report_figure.png")
    plt.close(fig)
    scale = max(float(np.abs(e[k]).max()) for k in ("kinetic", "elastic", "external_work"))
    return {"balance_recomputed_diff": float(np.abs(balance - e["balance"]).max()) / scale,
            "balance_max": float(np.abs(e["balance"]).max()) / scale,
            "splits_in_log": float(len(splits)), "splits_in_summary": float(summary["fracture"]["splits"]),
            "first_fracture_time": float(t_split[0]) if len(t_split) else float("nan")}


if __name__ == "__main__":
    for k, v in main(sys.argv[1] if len(sys.argv) > 1 else ".").items():
        print(f"{k:24s} {v:.6g}")
