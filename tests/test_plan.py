"""The plan of a run counts its frames: ``frames = 1e7`` no longer slips past ``--max-steps``.

Each frame interval is split into whole sub-steps no longer than the step, at least one, so a
run of many short frames takes ``frames`` steps however large the step; the plan said
``ceil(duration / dt)``. The scene is the bar of ``bar_pull`` at h = 0.1 (83 elements).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from ductile.cli.run import plan_run
from ductile.errors import CommandError
from ductile.output.rundir import run_scene
from ductile.plan import planned_steps
from ductile.scene import build_simulation, load_scene, parse_scene

FAST = load_scene("bar_pull").text.replace("box = { size = [1.0, 0.2, 0.1], h = 0.05 }",
                                           "box = { size = [0.4, 0.1, 0.1], h = 0.1 }")


def _scene(duration: float, frames: int, dt: float):
    text = FAST.replace("duration = 0.2", f"duration = {duration!r}").replace('dt = "auto"', f"dt = {dt!r}").replace(
        "frames = 20", f"frames = {frames}\n[output]\nvtu = false\npictures = false")
    return parse_scene(text, "bar.toml")


@pytest.mark.parametrize("duration, frames, dt, want", [
    (2e-4, 40, 1e-5, 40),    # 5e-6 s per frame, half the step: one step each (ceil(duration / dt) = 20)
    (2e-4, 4, 1e-5, 20),     # 5e-5 s per frame: 5 steps each
    (2e-4, 3, 1e-5, 21),     # 6.67e-5 s per frame: 7 steps each (ceil(duration / dt) = 20)
])
def test_plan_is_the_steps_the_run_takes(tmp_path, duration, frames, dt, want):
    """Independent expectation: the run's own step count (summary.json).

    The step is fixed (a given ``dt`` below the stable bound of about 1.06e-4 s) so that no
    re-evaluation at a frame changes it; the count is exact (integers).
    """
    sc = _scene(duration, frames, dt)
    sim = build_simulation(sc)
    plan = plan_run(sim, sim.duration, 0, quiet=True)
    _, summary = run_scene(sc, tmp_path / "run")
    assert plan["steps"] == summary["steps"] == want == planned_steps(duration, dt, frames)
    assert plan["frames"] == frames


def test_ten_million_frames_are_refused_by_max_steps():
    sim = build_simulation(_scene(2e-4, 10_000_000, 1e-5))
    with pytest.raises(CommandError, match="the run needs 1e[+]07 steps: 10000000 frames of at least one step "
                                           "each .* over --max-steps 1000: give fewer frames"):
        plan_run(sim, sim.duration, 1000, quiet=True)
    assert plan_run(sim, sim.duration, 0, quiet=True)["steps"] == 10_000_000  # planned, not refused, with 0


def test_run_refuses_ten_million_frames(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ductile", "run", "bar_pull", "-o", str(tmp_path / "out"),
                        "--frames", "10000000", "--quiet"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)  # a regression would run for hours: the timeout fails it
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "over --max-steps 2000000: give fewer frames (time.frames or --frames)" in lines[0]
    assert not (tmp_path / "out").exists()
