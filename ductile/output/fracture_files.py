"""The fracture files of a run directory.

``fracture_events.jsonl`` (the event log), ``fragments.json`` (per-fragment
mass, volume, centre of mass, momentum), ``fragment_count.png`` and
``fragments.png``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import element as el
from ..fracture.fragments import crack_orientation, fragments
from ..state import State
from .render import _plt, render_surface

if TYPE_CHECKING:
    from ..fracture.model import FractureModel

__all__ = ["write_run_outputs"]


def write_run_outputs(model: "FractureModel", state: State, path: str | os.PathLike,
                      name: str = "") -> dict[str, Any]:
    """Fracture outputs of a run directory; returns the summary block.

    Writes ``fracture_events.jsonl`` (the event log), ``fragments.json``
    (per-fragment mass, volume, centre of mass, momentum),
    ``fragment_count.png`` (fragment count at each recorded frame) and
    ``fragments.png`` (final state, one colour per fragment; crack faces are
    part of each fragment's surface).
    """
    path = Path(path)
    model.write_event_log(path / "fracture_events.jsonl")
    fr = fragments(state)
    frag = [{"id": i, "mass": float(fr["mass"][i]), "volume": float(fr["volume"][i]),
             "center_of_mass": fr["center_of_mass"][i].tolist(), "momentum": fr["momentum"][i].tolist(),
             "elements": int(np.sum(fr["id"] == i))} for i in range(fr["count"])]
    (path / "fragments.json").write_text(json.dumps(frag, indent=1) + "\n")
    hist: list[tuple[float, int]] = model.fragment_history or [(float(state.t), int(fr["count"]))]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    t = [h[0] for h in hist]
    c = [h[1] for h in hist]
    ax.step(t, c, where="post")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("fragments")
    ax.set_title(f"{name}: fragment count")
    ax.yaxis.get_major_locator().set_params(integer=True)
    fig.tight_layout()
    fig.savefig(path / "fragment_count.png")
    plt.close(fig)
    render_surface(np.asarray(state.x), state.tets, path / "fragments.png", fragments=fr["id"],
                   title=f"{name}  t = {state.t:.4g} s: {fr['count']} fragments")
    events = [e for e in model.events if e.get("kind") == "fracture"]
    q = el.quality(state.element_points("rest"))
    return {
        "events": len(events),
        "splits": sum(e["status"] == "split" for e in events),
        "unchanged": sum(e["status"] == "unchanged" for e in events),
        "refused": sum(e["status"] == "refused" for e in events),
        "caps_binding": sum(e.get("kind") == "cap" for e in model.events),
        "fragments": fr["count"],
        "elements_initial": model.initial_elements,
        "elements_final": int(state.n_elements),
        "nodes_final": int(state.n_nodes),
        "min_volume_ratio": float(state.vol.min() / model.initial_min_volume),
        "min_quality": float(q.min()),
        "kinetic_energy_change": float(model.kinetic_energy_change),
        "crack": crack_orientation(state.rest, model.crack_faces(state), np.array([1.0, 0.0, 0.0])),
        **({"cohesive": {**model.cohesive.summary(),
                         "fragments": fragments(state, bonds=model.cohesive_bonds(state))["count"]}}
           if model.cohesive is not None else {}),
    }
