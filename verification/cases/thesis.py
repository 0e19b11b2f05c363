"""The thesis case study: a 5-tet cuboid loaded until it fractures repeatedly.

The thesis (seed, section 4) timed a cuboid of 5 tetrahedra and 8 nodes (the
standard 5-tet decomposition of a cube: one central regular tet on the four
even-parity corners and four corner tets) dragged by the mouse until it
broke again and again, in Unity on a Ryzen 7 1800X at 10 fixed updates per
second:

    tets/nodes   5/8: 1800 FPS   17/15: 1000 FPS   65/44: 300 FPS   386/137: 2 FPS

The 2 FPS at 386 elements came from rebuilding all neighbour relations with
an O(t^2) loop after every crack (thesis 4.3). Here the same cube (edge
0.1 m, ``demo_brittle`` with a low toughness) has its eight corners driven
radially outward at ``STAGES_RATE`` (a uniform expansion, so every element is in tension and
keeps being loaded after each crack: copies of a driven corner stay
driven) and is stepped with the full physics: forces with viscosity, the
tensile/compressive split, separation tensors, fracture events with local
remeshing and the fragment pass. At every new fracture stage (element/node
count) a copy of the simulation is stepped ``STAGE_STEPS`` more times with
detection on but the toughness raised to infinity (so the timed mesh is the
stage's) and the median wall time per step is recorded; the steps of the
main run that contained fracture events are timed as well. Beside it, gmsh boxes of about
the thesis' largest count and beyond (1k, 10k, 100k elements) are timed
with the same physics (detection on, toughness infinite so that nothing
breaks) to show how a step scales.
"""

from __future__ import annotations

import copy
import math
import platform
import time
from pathlib import Path

import numpy as np

from ductile.loads import Box, PrescribedVelocity
from ductile.material import preset
from ductile.mesh import TetMesh
from ductile.simulation import Simulation

from ..common import box_mesh, fit_rate
from ..registry import Check, Context, Outcome, case

#: The thesis table (tets, nodes, frames per second) and its machine.
THESIS = [(5, 8, 1800.0), (17, 15, 1000.0), (65, 44, 300.0), (386, 137, 2.0)]
THESIS_MACHINE = "AMD Ryzen 7 1800X, Unity, 10 fixed updates/s"
EDGE = 0.1
TOUGHNESS = 25.0
EXPANSION_RATE = 1.0  # corner velocity = rate x (corner - centre) [1/s] (the golden trace uses it)
#: The timed stage run expands faster: after the first cascade the slivers hold dt near 5e-6 s, and
#: at 1/s the pieces fly apart before the cube passes the thesis' 386 elements.
STAGES_RATE = 5.0
STAGE_STEPS = 20


def five_tet_cube(a: float = EDGE) -> TetMesh:
    """The standard 5-tet decomposition of a cube of edge ``a`` (8 nodes, node ``i + 2j + 4k``)."""
    P = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], float) * a

    def idx(i: int, j: int, k: int) -> int:
        return i + 2 * j + 4 * k

    tets = [[idx(0, 0, 0), idx(1, 0, 1), idx(1, 1, 0), idx(0, 1, 1)]]  # the central (even-parity) tet
    for i, j, k in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)]:          # one corner tet per odd corner
        tets.append([idx(i, j, k), idx(1 - i, j, k), idx(i, 1 - j, k), idx(i, j, 1 - k)])
    T = np.array(tets)
    # orient positively (det of the edge matrix > 0) so TetMesh has nothing to fix
    d = np.linalg.det(np.stack([P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]], P[T[:, 3]] - P[T[:, 0]]], 1))
    T[d < 0] = T[d < 0][:, [0, 2, 1, 3]]
    return TetMesh(P, T, node_sets={})


def machine() -> str:
    """CPU model name (``/proc/cpuinfo``, as ``lscpu`` shows it) and core count."""
    name = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{name}, {os.cpu_count()} cores (shared), Python {platform.python_version()}, numpy {np.__version__}"


def expanding_cube(toughness: float = TOUGHNESS, rate: float = EXPANSION_RATE) -> Simulation:
    """The 5-tet cube with its corners driven radially outward, fracture on."""
    mesh = five_tet_cube()
    c = mesh.points.mean(axis=0)
    conds = [PrescribedVelocity(Box(p - 1e-9, p + 1e-9), value=tuple(rate * (p - c)), name=f"corner{i}")
             for i, p in enumerate(mesh.points)]
    return Simulation(mesh, preset("demo_brittle", toughness=toughness), conditions=conds,
                      fracture={"enabled": True})


def median_step_time(sim: Simulation, n: int) -> tuple[float, int]:
    """Median wall time of ``n`` steps [s] and the element count after them."""
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        sim.step()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), sim.state.n_elements


def fracture_stages(max_elements: int, max_steps: int) -> tuple[list[dict], dict]:
    """Run the expanding cube; time every new (elements, nodes) stage.

    At each stage a deep copy of the simulation, with the toughness raised to
    infinity (detection runs in full, nothing more breaks, so the timed mesh
    is the stage's mesh), is stepped ``STAGE_STEPS`` times after one warm-up
    step. The main run's steps that contained fracture events are timed as
    they happen (remeshing, topology, fragment pass, dt update included).
    """
    sim = expanding_cube(rate=STAGES_RATE)
    stages = []
    event_steps = []

    def time_stage(step: int) -> None:
        probe = copy.deepcopy(sim)
        probe.model.material = probe.model.material.with_(toughness=math.inf)
        probe.step()
        med, m_after = median_step_time(probe, STAGE_STEPS)
        assert m_after == sim.state.n_elements
        stages.append({"tets": sim.state.n_elements, "nodes": sim.state.n_nodes, "step": step,
                       "t": sim.state.t, "median_step_s": med, "fps": 1.0 / med,
                       "fragments": sim.model.fragments(sim.state)["count"], "dt": sim.dt,
                       "events_so_far": len(sim.events)})

    time_stage(0)
    key = (sim.state.n_elements, sim.state.n_nodes)
    while sim.state.step < max_steps and sim.state.n_elements < max_elements:
        n_ev = len(sim.events)
        t0 = time.perf_counter()
        sim.step()
        wall = time.perf_counter() - t0
        k = (sim.state.n_elements, sim.state.n_nodes)
        if len(sim.events) > n_ev:
            event_steps.append({"step": sim.state.step, "wall_s": wall, "events": len(sim.events) - n_ev,
                                "tets_after": k[0]})
        if k != key:
            key = k
            time_stage(sim.state.step)
    frag = sim.model.fragments(sim.state)["count"]
    walls = [e["wall_s"] for e in event_steps]
    per_event = [e["wall_s"] / e["events"] for e in event_steps]
    return stages, {"steps": sim.state.step, "t": sim.state.t, "events": len(sim.events), "fragments": frag,
                    "final_tets": sim.state.n_elements, "final_nodes": sim.state.n_nodes, "dt_final": sim.dt,
                    "dt_initial": stages[0]["dt"], "steps_with_events": len(event_steps),
                    "median_event_step_s": float(np.median(walls)) if walls else math.nan,
                    "median_s_per_event": float(np.median(per_event)) if per_event else math.nan}


#: gmsh boxes for the scaling table: (size, h) -> about 390, 1.1k, 5k (quick); 12k, 100k (full).
SCALING_QUICK = [((0.1, 0.1, 0.1), 0.05), ((0.1, 0.1, 0.1), 0.03), ((0.2, 0.2, 0.2), 0.02)]
SCALING_FULL = SCALING_QUICK + [((0.2, 0.2, 0.2), 0.015), ((0.4, 0.2, 0.2), 0.009)]


def scaling_row(size, h, workdir: str, steps: int) -> dict:
    """Median step time of a gmsh box, full physics, detection on, nothing breaking."""
    mesh = box_mesh(size, h, workdir)
    mat = preset("demo_brittle", toughness=math.inf)
    c = np.asarray(size) / 2
    sim = Simulation(mesh, mat, fracture={"enabled": True})
    sim.state.v[:] = 0.5 * (sim.state.rest - c)  # a uniform expansion: every element stressed
    sim.step()  # warm-up (first evaluation allocates)
    med, _ = median_step_time(sim, steps)
    return {"tets": mesh.n_elements, "nodes": mesh.n_nodes, "size": list(size), "h": h, "median_step_s": med,
            "fps": 1.0 / med, "steps_timed": steps}


@case("thesis_case_study", "thesis 5-tet cuboid fractured repeatedly: time per step per stage, scaling to 100k",
      checks=[Check("stages", 4.0, "the cube must fracture repeatedly: at least four stages beyond the "
                                   "initial 5 tets / 8 nodes", op=">="),
              Check("step_s_at_386", 0.5,
                    "the thesis ran 386 elements at 2 FPS (0.5 s per frame, its O(t^2) neighbour rebuild); "
                    "a step here (forces, split, separation tensors, fracture detection) on the gmsh box of "
                    "387 elements must beat that"),
              Check("scaling_exponent", 1.2,
                    "a step is O(m) (batched kernels, sparse scatter, one eigen-decomposition per "
                    "element and node): the exponent of step time against element count between the "
                    "two largest boxes (full: 12.6k and 106k elements, both past a 4 MB cache's worth "
                    "of element state) stays at or below 1 plus a margin for cache effects; above 1.2 "
                    "something is superlinear (quick: 386 and 5k elements, where the fixed cost per "
                    "step lowers the slope: a guard against gross superlinearity only)"),
              ], quick=True)
def thesis_case_study(ctx: Context) -> Outcome:
    max_tets, max_steps = (80, 400) if ctx.quick else (600, 3000)
    stages, run = fracture_stages(max_tets, max_steps)
    scaling = [scaling_row(s, h, str(ctx.workdir), 30 if i < 3 else 15)  # medians of 15: this machine scatters
               for i, (s, h) in enumerate(SCALING_QUICK if ctx.quick else SCALING_FULL)]
    at386 = min(scaling, key=lambda r: abs(r["tets"] - 386))
    # the two largest boxes: a slope from two points (a fit through a single point, as quick mode had
    # with 'from 1k elements up', is meaningless), past the fixed cost per step of the small ones
    big = sorted(scaling, key=lambda r: r["tets"])[-2:]
    k = fit_rate(np.array([r["tets"] for r in big], float), np.array([r["median_step_s"] for r in big]))[0]

    # ours at the thesis' counts: the fracture stage nearest each thesis count
    beside = []
    for tt, nn, fps in THESIS:
        ours = min(stages + [dict(r, step=None) for r in scaling], key=lambda r: abs(r["tets"] - tt))
        beside.append({"thesis_tets": tt, "thesis_nodes": nn, "thesis_fps": fps, "thesis_step_s": 1.0 / fps,
                       "ours_tets": ours["tets"], "ours_nodes": ours["nodes"], "ours_step_s": ours["median_step_s"],
                       "ours_fps": ours["fps"], "from": "fracture stage" if ours.get("step") is not None
                       else "gmsh box"})

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog([s["tets"] for s in stages], [s["median_step_s"] for s in stages], "o", ms=4,
              label="ours: fracture stages of the 5-tet cube")
    ax.loglog([r["tets"] for r in scaling], [r["median_step_s"] for r in scaling], "s-", label="ours: gmsh boxes")
    ax.loglog([t for t, _, _ in THESIS], [1 / f for _, _, f in THESIS], "^--", color="red",
              label="thesis (Unity, Ryzen 7 1800X)")
    ax.set_xlabel("tetrahedra")
    ax.set_ylabel("wall time per step [s]")
    ax.set_title("thesis case study: time per step")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    measured = {"stages": float(len(stages) - 1), "step_s_at_386": at386["median_step_s"],
                "scaling_exponent": k}
    return Outcome(measured, {"machine": machine(), "thesis_machine": THESIS_MACHINE, "thesis": THESIS,
                              "edge": EDGE, "toughness": TOUGHNESS, "expansion_rate": STAGES_RATE,
                              "stage_steps_timed": STAGE_STEPS, "stages": stages, "run": run,
                              "scaling": scaling, "scaling_exponent": k, "beside_thesis": beside}, fig)
