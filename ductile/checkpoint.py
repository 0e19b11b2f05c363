"""Saving a :class:`~ductile.simulation.Simulation` and continuing it exactly.

:func:`save` writes one ``.npz``: the state (:meth:`ductile.state.State.save`:
mesh, positions, velocities, node sets, plastic strain, time and step) and,
as extra arrays, everything else the next step depends on:

* the energy ledger (``energy:*``) and the obstacle impulses (``impulse:*``);
* the step control (``sim:dt``, the bound and its history, the step in use,
  the contact areas), the energy history, the event log and the warnings;
* the run schedule (``plan:*``, :class:`RunPlan`) when the
  simulation is inside :meth:`~ductile.simulation.Simulation.run`;
* the end-of-step forces velocity Verlet reuses (``cached:*``);
* the fracture model (``model:*``): the origin of every node, the edge-node
  and support maps of the crack-face test, the initial surface, the event
  log, the fragment history and the detection fields, the averaging
  operator as it stands (its entry order is the average's summation
  order, which a rebuild does not reproduce), and the cohesive
  crack faces (``cohesive:*``: faces, twins, histories). The topology is
  rebuilt from the connectivity (it is a function of it).

:func:`restore` puts all of it back into a simulation built from the same
scene, so that continuing gives, array for array, the state an uninterrupted
run reaches (``docs/scenes.md``, "What a run writes"). Files are
written atomically: a temporary file in the same folder, then ``os.replace``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
import os
from typing import Any
from pathlib import Path

import numpy as np

from .errors import InputError

__all__ = ["RunPlan", "save", "restore", "load", "atomic_path"]


@dataclass
class RunPlan:
    """The schedule of :meth:`Simulation.run`, saved with a checkpoint.

    ``frame`` is the frame being stepped to (1-based; ``frames + 1`` when
    done); ``n`` sub-steps of ``h`` plan the way to it, ``done`` of them taken.
    """

    t_start: float
    duration: float
    frames: int
    every: int
    frame: int = 1
    n: int = 0
    done: int = 0
    h: float = 0.0

    def target(self) -> float:
        """Time of the frame being stepped to [s]."""
        return self.t_start + self.duration * self.frame / self.frames


def atomic_path(path: str | os.PathLike) -> Path:
    """A temporary name beside ``path`` (same folder, so ``os.replace`` is atomic)."""
    path = Path(path)
    return path.with_name(f".tmp-{os.getpid()}-{path.name}")


def _plain(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"cannot save {type(o).__name__} in a checkpoint")


def json_array(obj: Any) -> np.ndarray:
    """``obj`` as plain JSON in a 0-d string array, for a checkpoint (Infinity and NaN round-trip exactly,
    as floats do by repr)."""
    return np.array(json.dumps(obj, default=_plain))


def json_value(a: np.ndarray) -> Any:
    """The object a :func:`json_array` holds."""
    return json.loads(str(a))


def _sim_arrays(sim) -> dict[str, np.ndarray]:
    out = sim.ledger.to_arrays()
    # lumped masses as they are: after fracture they are local sums, which a full
    # recomputation on loading reproduces only to rounding
    out["sim:mass"] = sim.state.mass
    for ob in sim.obstacles:
        out[f"impulse:{ob.name}"] = np.asarray(ob.impulse, dtype=float)
    out["sim:control"] = json_array({"dt": sim.dt, "stable_dt": sim.stable_dt, "h": sim.h, "bounds": sim.bounds,
                                "max_penetration": sim.max_penetration, "warned": sim.control.warned,
                                "dt_history": sim.dt_history, "warnings": sim.warnings})
    out["sim:history"] = json_array(sim.history)
    out["sim:events"] = json_array(sim.events)
    if sim.area is not None:
        out["sim:area"] = np.asarray(sim.area)
    plan = getattr(sim, "plan", None)
    if plan is not None:
        out["plan"] = json_array(dataclasses.asdict(plan))
    f = sim.cached_forces
    if f is not None:
        out["cached:total"], out["cached:external"], out["cached:contact"] = f.total, f.external, f.contact
        out["cached:per_obstacle"] = np.asarray(f.per_obstacle, dtype=float).reshape(len(f.per_obstacle), 3)
        out["cached:scalars"] = np.array([f.viscous_power, f.elastic_energy])
        if f.cohesive is not None:  # its forces are in the total; the energies for the ledger row
            out["cached:cohesive"] = np.array([f.cohesive.elastic, f.cohesive.contact, f.cohesive.dissipation])
    return out


def save(sim, path: str | os.PathLike, extra: dict[str, np.ndarray] | None = None, atomic: bool = True) -> Path:
    """Write ``sim``'s state and bookkeeping to ``path`` (``.npz``), atomically unless ``atomic=False``.

    ``extra`` arrays are saved beside (a run directory's frame list);
    ``atomic=False`` is for a caller that writes to a temporary name itself.
    """
    extra = {**_sim_arrays(sim), **(extra or {})}
    if sim.model is not None:
        extra.update(sim.model.to_arrays())
    path = Path(path)
    if not atomic:
        with open(path, "wb") as fh:
            sim.state.save(fh, **extra)
        return path
    tmp = atomic_path(path)
    try:
        with open(tmp, "wb") as fh:
            sim.state.save(fh, **extra)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _restore_model(sim, ex: dict) -> None:
    # a new model of the simulation's own kind on the restored state (the model saves its own arrays and
    # reads them back: this module never imports the fracture package, which imports it)
    m = type(sim.model)(sim.state, sim.material, sim.fracture_params)
    m.load_arrays(ex, sim.state.rest)
    sim.model = m
    sim.cohesive = m.cohesive


def _restore_control(sim, ex: dict) -> None:
    from .integrate import Forces

    c = json_value(ex["sim:control"])
    sim.control.warned = bool(c["warned"])
    sim.refresh("restore")  # masses, constraint masks, boundary faces (the step is set below)
    sim.dt, sim.stable_dt, sim.h, sim.bounds = c["dt"], c["stable_dt"], c["h"], c["bounds"]
    sim.max_penetration = c["max_penetration"]
    sim.dt_history, sim.warnings = c["dt_history"], c["warnings"]
    sim.history = json_value(ex["sim:history"])
    sim.events = json_value(ex["sim:events"])
    if "sim:area" in ex and sim.area is not None:
        sim.area = np.array(ex["sim:area"])
    sim.plan = RunPlan(**json_value(ex["plan"])) if "plan" in ex else None
    sim.cached_forces = None
    if "cached:total" in ex:
        P, W = ex["cached:scalars"].tolist()
        f = Forces(np.array(ex["cached:total"]), np.array(ex["cached:external"]), np.array(ex["cached:contact"]),
                    list(np.array(ex["cached:per_obstacle"])), None, sim.state.vol, sim.material, P)
        f.elastic = W
        if "cached:cohesive" in ex:
            from .fracture.cohesive import CohesiveForces

            ce, cc, cd = ex["cached:cohesive"].tolist()
            f.cohesive = CohesiveForces(np.zeros_like(f.total), ce, cc, cd)
        sim.cached_forces = f


def load(path: str | os.PathLike):
    """Read a file written by :func:`save` once, as a :class:`~ductile.state.State` with its ``extra`` arrays.

    Raises
    ------
    CommandError
        The file is missing, truncated or not a checkpoint (a bad zip, an
        early end of file, a missing array); the message names the file.
    """
    import zipfile

    from .errors import CommandError, MeshError
    from .state import load_state

    try:
        return load_state(path)
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as e:
        if isinstance(e, MeshError):
            raise
        what = "truncated or corrupt" if isinstance(e, (zipfile.BadZipFile, EOFError)) else "unreadable"
        raise CommandError(f"{path}: {what} checkpoint ({type(e).__name__}: {e}); it cannot be continued: "
                           f"start the run again (--overwrite)") from None


def restore(sim, path) -> None:
    """Continue ``sim`` (built from the same scene) from a file written by :func:`save`.

    ``path`` is the file, or the :class:`~ductile.state.State` :func:`load`
    read from it (so that one reading serves the caller and the restore).

    Restores the mesh, node sets, plastic strain, fracture model (topology,
    origins, event log, fragment history), energy ledger, impulses, step
    control, energy history and, when saved inside a run, the schedule
    (``sim.plan``, for :meth:`~ductile.simulation.Simulation.run`).
    Files of older versions (state and energies only) continue with the step
    re-evaluated.
    """
    from .state import State, load_state

    st = path if isinstance(path, State) else load_state(path)
    missing = [c.mask_name for c in sim.conditions if c.mask_name not in st.mask_names]
    if missing:
        raise InputError(f"{path}: saved state lacks the node sets {missing} of this simulation")
    ex = getattr(st, "extra", {})
    fractured = (st.n_nodes, st.n_elements) != (sim.state.n_nodes, sim.state.n_elements)
    if sim.model is not None and fractured and "model:origin" not in ex:
        raise InputError(f"{path}: a fractured state saved without its fracture model (an older file) "
                         f"cannot be continued")
    if "sim:mass" in ex:
        st.mass[...] = ex["sim:mass"]
    sim.state = st
    for c in sim.conditions:
        c.forget_nodes()
    sim.ledger.load_arrays(ex)
    for ob in sim.obstacles:
        if f"impulse:{ob.name}" in ex:
            ob.impulse = np.asarray(ex[f"impulse:{ob.name}"], dtype=float)
    if sim.model is not None and "model:origin" in ex:
        _restore_model(sim, ex)
    elif sim.model is not None:
        sim.model = type(sim.model)(st, sim.material, sim.fracture_params)
    sim.cached_forces = None
    if "sim:control" in ex:
        _restore_control(sim, ex)
    else:
        sim.refresh("restore")
