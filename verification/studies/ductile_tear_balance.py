"""Energy balance of ``ductile_tear`` (toughness halved, as in the violent set) against the time step.

Runs the first ``--duration`` seconds at the default safety factor and at
half of it, and once with fracture off, and prints the ledger: the balance
halving with the step shows a first-order quadrature (plastic dissipation,
constraint work), and the grips' work gives the scale the balance should be
read against (docs/method.md §12 Energies and the energy ledger).

Run: ``python -m ductile_verification.studies.ductile_tear_balance [--duration 0.3]``
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .violent import _scene


def run(duration: float, safety_scale: float = 1.0, fracture: bool = True) -> dict:
    """One run of the scene; the final energy ledger with the step and the step count."""
    sim = _scene("ductile_tear", duration, 0.5 if fracture else math.inf)  # as the violent set builds it
    if safety_scale != 1.0:
        sim.safety *= safety_scale
        sim.update_dt("safety")
    dt0 = sim.dt
    sim.run()
    e = {k: v for k, v in sim.energy().items() if isinstance(v, float)}
    return {"safety": sim.safety, "toughness": "halved" if fracture else "infinite (detection on, nothing breaks)",
            "dt_initial": dt0, "dt_final": sim.dt, "steps": int(sim.state.step),
            "balance_over_constraint_work": e["balance"] / e["constraint_work"], **e}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.3, help="simulated time [s] (default 0.3)")
    args = ap.parse_args(argv)
    for scale, frac in ((1.0, True), (0.5, True), (1.0, False)):
        print(json.dumps(run(args.duration, scale, frac)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
