"""A small parameter sweep: the vibrating bar's frequency error against the element size.

The sweep file below runs the built-in ``vibrating_bar`` (1 x 0.1 x 0.1 m,
lambda = 0, started in its fundamental mode) for a quarter period on three
gmsh meshes. At that instant the exact bar is at rest; the discrete bar's
frequency is off by O(h^2) (linear elements, lumped masses), so it keeps a
kinetic energy ``K ~ (pi/2 df/f)^2 E0 ~ h^4``: the fitted log-log slope of
``K`` against ``h`` is about 4 (verification/sweeps/mesh_convergence.toml
runs the same study on finer meshes). The cases run one after the other in
this process (:func:`ductile.sweep.driver.run_serial`); ``ductile sweep
FILE`` or :func:`ductile.sweep.driver.run_sweep` run them on Dask instead,
and ``ductile sweep plot`` draws the figure from the table.

Run: ``python examples/sweep_mesh.py OUTDIR`` (writes ``OUTDIR/sweep_mesh.png`` and the sweep
directory ``OUTDIR/sweep_mesh/``).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

SWEEP = '''
[sweep]
name = "bar_h"
scene = "vibrating_bar"
description = "kinetic energy left at a quarter period against the element size"

[set]
"time.duration" = 0.022360679774997897   # 1 / (4 f0), f0 = sqrt(2 mu / rho) / (4 L) = 11.18 Hz
"time.frames" = 1
"bc[1].value" = [1.0e-4, 0.0, 0.0]
"output.vtu" = false
"output.pictures" = false

[grid]
"mesh.box.h" = [0.035, 0.025, 0.018]

[results]
collect = ["energies.initial.kinetic", "energies.final.kinetic", "steps"]
derived = ["wall_time"]
'''


def main(outdir: str | Path) -> dict[str, object]:
    """Run the sweep and plot it; return the table's rows and the fitted slope."""
    from ductile.sweep import load_sweep
    from ductile.sweep.driver import run_serial
    from ductile.sweep.plot import plot_table

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    spec_file = out / "bar_h.toml"
    spec_file.write_text(SWEEP)
    sweep_dir = out / "sweep_mesh"
    if sweep_dir.exists():  # a sweep directory is never overwritten: start afresh
        shutil.rmtree(sweep_dir)
    result = run_serial(load_sweep(spec_file), sweep_dir)
    _, slopes = plot_table(sweep_dir, "mesh.box.h", "energies.final.kinetic", logx=True, logy=True,
                           output=out / "sweep_mesh.png")
    return {"rows": result.rows, "slope": slopes["all cases"]}


if __name__ == "__main__":
    r = main(sys.argv[1] if len(sys.argv) > 1 else ".")
    for row in r["rows"]:
        print(row["mesh.box.h"], row["energies.final.kinetic"], row["status"])
    print(f"slope {r['slope']:.3f}")
