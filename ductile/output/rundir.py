"""Run directories: everything a run writes, in one folder.

Layout (``ductile run`` and :func:`run_scene`)::

    RUN_DIR/
      run.pvd               ParaView index of the frame series
      frames/frame_0000.vtu one VTU per output frame (world positions)
      state.npz             final State (ductile.state.load_state)
      summary.json          scene, version, parameters used, dt, steps,
                            wall time, energies, events, impulses, status
      energy.csv            energy history (t, step, every term)
      energy.png            kinetic, elastic, dissipated, external work
      first_frame.png       shaded surface at t = 0
      last_frame.png        shaded surface at the end

VTU fields - node: ``displacement``, ``velocity``, ``separation_eigenvalue``
(largest eigenvalue of the separation tensor, zero without fracture);
element: ``stress`` (the paper's material-frame sigma, elastic part twice
the second Piola-Kirchhoff stress), ``cauchy_stress``, ``strain`` (paper
convention, twice Green), ``plastic_strain``, ``volume`` (current volume
``det F * rest volume``).

      checkpoint.npz        the last checkpoint while a run is going or after
                            an interruption (removed when a run finishes)
      .ductile-run          the marker: format, version, run id and the
                            manifest of every file and folder the run wrote

A folder is a run directory only when it holds the marker (see
:mod:`ductile.output.ownership`). An existing folder is never written into
unless it is empty or ``overwrite=True``; even then only the files its
manifest lists are removed, and a folder holding anything else is refused.
Every file is written atomically (a temporary file beside it, then
``os.replace``), so an interrupted or killed run never leaves a half-written
file under its final name.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .. import __version__
from .. import element as el
from ..errors import RunInterrupted
from ..params import FIELDS, OutputParams
from ..io import to_jsonable
from .ownership import Ownership

__all__ = ["RunDirectory", "run_scene", "resume_run", "frame_fields"]


def frame_fields(sim, fields: Sequence[str] = FIELDS) -> tuple[dict, dict]:
    """Node and element fields of the current state for output."""
    s = sim.state
    es = sim.evaluate(plastic_update=False, split=("separation_eigenvalue" in fields and sim.model is not None))
    pdata, cdata = {}, {}
    if "displacement" in fields:
        pdata["displacement"] = s.x - s.rest
    if "velocity" in fields:
        pdata["velocity"] = s.v.copy()
    if "separation_eigenvalue" in fields:
        if es.forces_tensile is not None:
            zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, s.tets, s.n_nodes)
            pdata["separation_eigenvalue"] = el.largest_eigenpairs(zeta)[0]
        else:
            pdata["separation_eigenvalue"] = np.zeros(s.n_nodes)
    if "stress" in fields:
        cdata["stress"] = es.stress
    if "cauchy_stress" in fields:
        cdata["cauchy_stress"] = el.cauchy_stress(es.F, es.stress)
    if "strain" in fields:
        cdata["strain"] = es.strain
    if "plastic_strain" in fields:
        cdata["plastic_strain"] = s.plastic_strain.copy()
    if "volume" in fields:
        cdata["volume"] = np.linalg.det(es.F) * s.vol
    if sim.model is not None:
        # fragment id per element (connected components over shared faces); recorded per frame
        cdata["fragment"] = sim.model.fragments(s, record=True)["id"]
    return pdata, cdata


def _von_mises(sig: np.ndarray) -> np.ndarray:
    dev = sig - np.trace(sig, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    return np.sqrt(1.5 * np.einsum("eab,eab->e", dev, dev))




class RunDirectory:
    """Writes a run's frames, checkpoints and final outputs (see the module docstring).

    Parameters
    ----------
    path : path
    overwrite : bool
        Clear an existing run directory first (only what its manifest lists;
        see :func:`ductile.output.ownership.check_target`).
    fields : sequence of str
        VTU fields to write (default: all of :data:`ductile.scene.FIELDS`).
    vtu : bool
        Write VTU frames and the ``.pvd``.
    pictures : bool
        Write ``energy.png``, ``first_frame.png``, ``last_frame.png``.
    resume : bool
        Continue the run directory as it is (its marker and manifest); the
        frames written so far come from :meth:`load_checkpoint_arrays`.
    info : dict, optional
        Recorded in the marker (how the run was started, for ``--resume``).

    Raises
    ------
    FileExistsError
        When ``path`` exists and is not empty, without ``overwrite``.
    CommandError
        When clearing would remove what no run wrote (it names the first entry).
    """

    def __init__(self, path: str | os.PathLike, overwrite: bool = False, fields: Sequence[str] = OutputParams.fields,
                 vtu: bool = OutputParams.vtu, pictures: bool = OutputParams.pictures, resume: bool = False,
                 info: dict | None = None) -> None:
        from .ownership import check_target

        self.path = Path(path)
        self.created = False
        if resume:
            self.owner = Ownership.open(self.path)
            self.owner.sweep()  # temporary files of a killed process
        else:
            todo = check_target(self.path, overwrite)
            self.created = todo == "create"
            if todo == "clear":
                Ownership.open(self.path).clear()
            self.path.mkdir(parents=True, exist_ok=True)
            self.owner = Ownership(self.path)
            if info:
                self.owner.info["run"] = info
                self.owner._save()
        self.fields = list(fields)
        self.vtu = vtu
        self.pictures = pictures
        self.files: list[Path] = []
        self.times: list[float] = []
        self._bounds: tuple[np.ndarray, np.ndarray] | None = None

    def frame(self, sim) -> None:
        """Write the current state as the next frame."""
        k = len(self.times)
        s = sim.state
        if self.vtu:
            from ..io import write_vtu

            pdata, cdata = frame_fields(sim, self.fields)
            f = self.owner.put(f"frames/frame_{k:04d}.vtu", lambda p: write_vtu(p, s.x, s.tets, pdata, cdata))
            self.files.append(f)
        self.times.append(s.t)
        if k == 0 and self.pictures:
            lo, hi = s.x.min(axis=0), s.x.max(axis=0)
            for ob in sim.obstacles:  # keep the ground plane in view
                if hasattr(ob, "normal"):
                    lo = np.minimum(lo, np.asarray(ob.point, float))
            pad = 0.1 * (hi - lo)
            self._bounds = (lo - pad, hi + pad)
            self._picture(sim, "first_frame.png")

    # ---- checkpoints ---------------------------------------------------------------------
    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """The writer's part of a checkpoint: the frames written so far and the picture bounds."""
        out = {"run:frame_times": np.asarray(self.times, dtype=float),
               "run:frame_files": np.array([str(f.relative_to(self.path)) for f in self.files], dtype=str)}
        if self._bounds is not None:
            out["run:bounds"] = np.array(self._bounds, dtype=float)
        return out

    def load_checkpoint_arrays(self, extra: dict) -> None:
        """Take back the frames of :meth:`checkpoint_arrays` (frames written after it are rewritten)."""
        self.times = [float(t) for t in extra["run:frame_times"]]
        self.files = [self.path / str(f) for f in extra["run:frame_files"]]
        if "run:bounds" in extra:
            b = np.asarray(extra["run:bounds"], dtype=float)
            self._bounds = (b[0], b[1])

    def checkpoint(self, sim) -> Path:
        """Write ``checkpoint.npz``: the simulation (:func:`ductile.checkpoint.save`) and the frames so far."""
        from ..checkpoint import save

        extra = self.checkpoint_arrays()
        return self.owner.put("checkpoint.npz", lambda p: save(sim, p, extra=extra, atomic=False))

    def discard(self) -> None:
        """Remove everything this run wrote (a run that failed before its first frame leaves nothing).

        The folder itself goes only when this run created it.
        """
        self.owner.remove_all(remove_folder=self.created)

    # ---- final outputs ---------------------------------------------------------------------
    def _picture(self, sim, name: str) -> None:
        from ..output.render import render_surface, stress_noise_floor

        es = sim.evaluate(plastic_update=False, split=False)
        vm = _von_mises(el.cauchy_stress(es.F, es.stress))
        spheres = [(ob.position(sim.state.t), ob.radius) for ob in sim.obstacles if hasattr(ob, "radius")]
        planes = [(ob.point, ob.normal) for ob in sim.obstacles if hasattr(ob, "normal")]
        s = sim.state
        lo = np.minimum(self._bounds[0], s.x.min(axis=0)) if self._bounds else None
        hi = np.maximum(self._bounds[1], s.x.max(axis=0)) if self._bounds else None
        frag = None
        if sim.model is not None and hasattr(sim.model, "fragments"):
            fr = sim.model.fragments(s)
            if fr["count"] > 1:
                frag = fr["id"]
        title = f"{sim.name}  t = {s.t:.4g} s" + (f"  ({int(frag.max()) + 1} fragments)" if frag is not None else "")
        self.owner.put(name, lambda p: render_surface(
            s.x, s.tets, p, scalar=vm, scalar_label="von Mises (Cauchy) stress [Pa]", title=title,
            bounds=None if lo is None else (lo, hi), spheres=spheres, planes=planes, fragments=frag,  # type: ignore[arg-type]
            noise_floor=stress_noise_floor(sim.material.lam, sim.material.mu)))

    def _fracture(self, sim) -> dict | None:
        """Fracture outputs (event log, fragments, fragment-count plot, fragment picture)."""
        if sim.model is None:
            return None
        from .fracture_files import write_run_outputs

        if not sim.model.fragment_history or sim.model.fragment_history[-1][0] != sim.state.t:
            sim.model.fragments(sim.state, record=True)
        stage = self.owner.staging("fracture")
        block = write_run_outputs(sim.model, sim.state, stage, sim.name)
        self.owner.adopt(stage)
        return block

    def _energy_files(self, sim) -> dict | None:
        hist = sim.energy_arrays() if sim.history else None
        if hist is not None:
            keys = list(hist)
            buf = _io.StringIO(newline="")
            w = csv.writer(buf)
            w.writerow(keys)
            for i in range(len(hist["t"])):
                w.writerow([repr(float(hist[k][i])) for k in keys])
            self.owner.put("energy.csv", lambda p: p.write_text(buf.getvalue(), newline=""))
        if self.pictures:
            if hist is not None and len(hist["t"]) > 1:
                from ..output.render import plot_energy

                self.owner.put("energy.png", lambda p: plot_energy(hist, p, title=f"{sim.name}: energy"))
            try:
                self._picture(sim, "last_frame.png")
            except Exception as e:  # a failed run may not be renderable (NaN); say so
                note = f"last frame not rendered: {e}\n"
                self.owner.put("last_frame.txt", lambda p: p.write_text(note))
        return hist

    def finish(self, sim, status: str = "ok", error: str | None = None) -> dict:
        """Write the ``.pvd``, ``state.npz``, ``summary.json``, energy files and pictures.

        ``checkpoint.npz`` is kept only when the run can be resumed
        (``status == "interrupted"``).
        """
        from ..checkpoint import save
        from ..io import write_pvd
        from ..plasticity import plastic_summary

        if self.vtu and self.files:
            files, times = list(self.files), self.times[: len(self.files)]
            self.owner.put("run.pvd", lambda p: write_pvd(p, files, times))
        self.owner.put("state.npz", lambda p: save(sim, p, atomic=False))
        if status != "interrupted":
            self.owner.disown("checkpoint.npz")
        self._energy_files(sim)
        steps = sim.state.step
        summary = {
            "scene": sim.scene or {"name": sim.name},
            "version": __version__,
            "status": status,
            "error": error,
            "parameters": sim.parameters(),
            "dt": sim.dt,
            "dt_history": sim.dt_history,
            "steps": steps,
            "simulated_time": sim.state.t,
            "wall_time": sim.wall_time,
            "steps_per_second": steps / sim.wall_time if sim.wall_time > 0 else None,
            "frames": len(self.times),
            "energies": {"initial": sim.history[0] if sim.history else None,
                         "final": sim.history[-1] if sim.history else None},
            "events": sim.events,
            "fracture": self._fracture(sim),
            "impulses": sim.impulses(),
            "max_penetration": sim.max_penetration,
            "plastic_strain": (plastic_summary(sim.state.plastic_strain, sim.state.vol, sim.material.plastic_limit)
                               if sim.plasticity else None),
            "warnings": sim.warnings,
            "files": sorted({r for r in self.owner.manifest if not r.endswith("/")} | {"summary.json"}),
        }
        text = json.dumps(to_jsonable(summary), indent=2) + "\n"
        self.owner.put("summary.json", lambda p: p.write_text(text))
        return summary


#: A user step above this multiple of the stable bound is refused unless forced. The
#: default bound carries a Courant factor of 0.5, so twice the bound is the stability
#: estimate itself; beyond it runs blow up (7.9x was measured to end in inverted elements).
MAX_STEP_FACTOR = 2.0

#: Default wall-clock interval between checkpoints [s]: an interrupted or killed run loses at most this.
CHECKPOINT_EVERY = OutputParams.checkpoint_every


class _Controller:
    """Between steps: periodic checkpoints and the stop request of a signal (``Simulation.run``'s hook)."""

    def __init__(self, writer: RunDirectory, every: float) -> None:
        import time

        self.writer, self.every = writer, every
        self._clock = time.monotonic
        self.last = self._clock()
        self.signum: int | None = None

    def request_stop(self, signum, frame) -> None:
        if self.signum is not None:  # a second Ctrl-C: stop now (the last periodic checkpoint remains)
            raise KeyboardInterrupt
        self.signum = signum

    def __call__(self, sim, plan) -> None:
        if self.signum is not None:
            raise RunInterrupted(self.signum)
        if self._clock() - self.last >= self.every:
            self.writer.checkpoint(sim)
            self.last = self._clock()


def _with_signals(controller: _Controller, body: Callable[[], object]) -> object:
    """Run ``body`` with SIGINT and SIGTERM turned into a stop request (main thread only), then restore."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return body()
    old = {s: signal.signal(s, controller.request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return body()
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def check_step(sim, force: bool = False) -> None:
    """Refuse a user step above :data:`MAX_STEP_FACTOR` times the stable bound unless ``force``."""
    from ..errors import InputError

    if sim.user_dt is not None and sim.user_dt > MAX_STEP_FACTOR * sim.stable_dt and not force:
        raise InputError(f"time step {sim.user_dt:.3g} s is {sim.user_dt / sim.stable_dt:.2f} times the stable "
                         f"bound {sim.stable_dt:.3g} s ({sim.bounds['limiting']}; more than {MAX_STEP_FACTOR:g} "
                         f"times is refused): the run would blow up; pass --force (force=True) to run it anyway")


def _execute(sim, writer: RunDirectory, every: float, progress: bool, **run_kw) -> tuple[object, dict]:
    """Run with checkpoints and signal handling; write the outputs whatever the ending."""
    from ..simulation import SimulationError

    ctl = _Controller(writer, every)

    def first_frame_then_checkpoint(s, plan):
        if not getattr(ctl, "started", False):
            ctl.started = True
            writer.checkpoint(s)  # a run killed before its first periodic checkpoint resumes from here
        ctl(s, plan)

    try:
        _with_signals(ctl, lambda: sim.run(writer=writer, progress=progress, between_steps=first_frame_then_checkpoint,
                                           **run_kw))
    except RunInterrupted as e:
        writer.checkpoint(sim)
        summary = writer.finish(sim, status="interrupted", error=str(e))
        summary["signal"] = e.signum
        return sim, summary
    except SimulationError as e:
        if not writer.times:
            writer.discard()
            raise
        writer.finish(sim, status="failed", error=str(e))
        raise
    except BaseException:
        if not writer.times:
            writer.discard()
        raise
    return sim, writer.finish(sim)


def run_scene(scene, run_dir: str | os.PathLike, *, overwrite: bool = False, progress: bool = False,
              duration: float | None = None, frames: int | None = None, force: bool = False,
              checkpoint_every: float | None = None, before_run=None, **overrides) -> tuple[object, dict]:
    """Load (if needed), run and write a scene into ``run_dir``.

    Order of work: the scene is parsed and validated, the mesh read or
    generated and the simulation built (the step checked, see
    :func:`check_step`) before the run directory is created or cleared, so
    a refused scene leaves an existing run intact; a run that fails before
    its first frame leaves nothing behind. A run that fails
    (:class:`ductile.simulation.SimulationError`) later still writes its
    outputs with ``status = "failed"`` and the error message, then
    re-raises. SIGINT or SIGTERM end the run cleanly: outputs with
    ``status = "interrupted"`` and a final ``checkpoint.npz`` for
    :func:`resume_run`; a checkpoint is also written every
    ``checkpoint_every`` wall-clock seconds (default the scene's
    ``[output] checkpoint_every``).

    ``before_run(sim, duration)``, when given, is called with the built
    simulation and the duration to run, before the run directory is
    created; an exception it raises refuses the run (``ductile run`` plans
    the steps there and enforces ``--max-steps``).

    Returns
    -------
    sim : Simulation
    summary : dict
        ``summary["status"]`` is ``"ok"`` or ``"interrupted"``.
    """
    from ..scene import Scene, build_simulation, load_scene
    from .ownership import check_target

    sc = scene if isinstance(scene, Scene) else load_scene(scene)
    out = sc.data["output"]
    check_target(run_dir, overwrite)  # refuse early, change nothing yet
    sim = build_simulation(sc, **overrides)
    check_step(sim, force)
    if before_run is not None:
        before_run(sim, sim.duration if duration is None else float(duration))
    info = {"scene_text": sc.text, "scene_source": str(sc.path) if sc.path else sc.name, "base": sc.data["base"],
            "overrides": {k: v for k, v in overrides.items() if isinstance(v, (int, float, str, bool))},
            "duration": duration, "frames": frames, "force": force}
    writer = RunDirectory(run_dir, overwrite=overwrite, fields=out["fields"], vtu=out["vtu"],
                          pictures=out["pictures"], info=info)
    every = checkpoint_every if checkpoint_every is not None else out.get("checkpoint_every", CHECKPOINT_EVERY)
    return _execute(sim, writer, every, progress, duration=duration, frames=frames)


def resume_run(run_dir: str | os.PathLike, *, progress: bool = False,
               checkpoint_every: float | None = None) -> tuple[object, dict]:
    """Continue an interrupted or killed run from its last ``checkpoint.npz``.

    The scene, overrides and schedule come from the run directory (its
    marker and checkpoint); the result is identical, array for array and
    line for line, to the uninterrupted run's.
    """
    from ..errors import CommandError
    from ..scene import build_simulation, parse_scene
    from ..state import load_state

    run_dir = Path(run_dir)
    owner = Ownership.open(run_dir)
    info = owner.info.get("run")
    ck = run_dir / "checkpoint.npz"
    if info is None or not ck.is_file() or "checkpoint.npz" not in owner.manifest:
        raise CommandError(f"{run_dir}: no checkpoint to resume from (the run finished, or was started by "
                           f"another version)")
    base = Path(info["base"]) if info.get("base") else None
    sc = parse_scene(info["scene_text"], info["scene_source"], base)
    sim = build_simulation(sc, **info["overrides"])
    sim.restore(ck)
    if sim.plan is None:
        raise CommandError(f"{ck}: not a checkpoint of a run (no schedule)")
    out = sc.data["output"]
    writer = RunDirectory(run_dir, fields=out["fields"], vtu=out["vtu"], pictures=out["pictures"], resume=True)
    writer.load_checkpoint_arrays(load_state(ck).extra)
    every = checkpoint_every if checkpoint_every is not None else out.get("checkpoint_every", CHECKPOINT_EVERY)
    return _execute(sim, writer, every, progress, plan=sim.plan)
