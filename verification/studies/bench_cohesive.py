"""Cost of the cohesive crack faces: a step of a cracked body with and without them (docs/method.md §18).

A cohesive run of the scene is taken until its crack has grown (``--until`` seconds past the first
split) and saved. From that state both variants take the same steps of the same length, alternated
``--repeats`` times (median of the ratios, side by side in one process): *with* (the interface as it
is) and *without* (the interface removed; its crack faces then separate freely). Further events are
switched off in both (the criterion still runs: its cost is in both), so both step the same mesh.
Printed: the mesh, the points, ms per step of each, the ratio, and the stable steps of the cohesive
and the free model on that mesh (the springs' share of the bound).

Run::

    python -m verification.studies.bench_cohesive [SCENE.toml] [--h H] [--steps N] [--repeats R] [--state S.npz]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

from ductile.scene import build_simulation, load_scene


def _mesh(scene: Path, sc, h: float | None):
    """The scene's gmsh geometry meshed at ``h`` (None: the scene's own mesh)."""
    if h is None or "geo" not in sc.data["mesh"]:
        return None
    from ductile.meshing import from_geo

    return from_geo(str((scene.parent / sc.data["mesh"]["geo"]["file"]).resolve()), h)


def cracked(scene: Path, h: float | None, until: float, backend: str) -> tuple[object, Path]:
    """A cohesive simulation of ``scene`` run to ``until`` past its first split, and its saved state."""
    sc = load_scene(scene)
    mesh = _mesh(scene, sc, h)
    sim = build_simulation(sc, mesh=mesh, backend=backend)
    if sim.cohesive is None:
        raise SystemExit(f"{scene}: the scene has no cohesive faces ([fracture] cohesive = true)")
    t_first = None
    while sim.state.t < sim.duration:
        sim.step(20)
        if t_first is None and sim.events:
            t_first = sim.state.t
        if t_first is not None and sim.state.t - t_first >= until:
            break
    path = Path(tempfile.mkdtemp()) / "cracked.npz"
    sim.save(path)
    return (sc, mesh), path


def _timed(build, path: Path, cohesive: bool, steps: int, dt: float) -> tuple[float, float]:
    sim = build()
    sim.restore(path)
    sim.model.material = sim.model.material.with_(fracture_stress=math.inf)  # no further events
    if not cohesive:
        sim.cohesive = sim.model.cohesive = None
    sim.update_dt("bench")
    bound = sim.stable_dt
    sim.step(2, dt=dt)  # warm caches
    t0 = time.perf_counter()
    sim.step(steps, dt=dt)
    return (time.perf_counter() - t0) / steps, bound


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default=str(Path(__file__).resolve().parent.parent / "validation" /
                                                   "sent_cohesive.toml"))
    ap.add_argument("--h", type=float, default=None, help="mesh size of a geo scene [m]")
    ap.add_argument("--until", type=float, default=0.01, help="run this long past the first split [s]")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--backend", default="numpy")
    ap.add_argument("--state", default=None, help="a saved cracked state of this scene and mesh (skips the run)")
    a = ap.parse_args(argv)
    if a.state is None:
        (sc, mesh), path = cracked(Path(a.scene), a.h, a.until, a.backend)
    else:
        sc, path = load_scene(Path(a.scene)), Path(a.state)
        mesh = _mesh(Path(a.scene), sc, a.h)

    def build():
        return build_simulation(sc, mesh=mesh, backend=a.backend)

    probe = build().restore(path)
    dt = probe.dt
    print(f"{a.scene}: {probe.state.n_elements} elements, {probe.cohesive.n_points} cohesive points "
          f"({len(probe.cohesive.faces)} crack faces), step {dt:.3g} s, backend {a.backend}")
    ratios, on, off = [], [], []
    for _ in range(a.repeats):
        t_on, b_on = _timed(build, path, True, a.steps, dt)
        t_off, b_off = _timed(build, path, False, a.steps, dt)
        on.append(t_on)
        off.append(t_off)
        ratios.append(t_on / t_off)
    print(f"ms per step: with {1e3 * statistics.median(on):.2f}, without {1e3 * statistics.median(off):.2f}; "
          f"ratio median {statistics.median(ratios):.3f} (runs {', '.join(f'{r:.3f}' for r in ratios)})")
    print(f"stable step on this mesh: with the springs {b_on:.3g} s, free faces {b_off:.3g} s "
          f"(ratio {b_on / b_off:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
