"""A trace command with one deliberate error, for tests/test_oracle_trace.py: ``python tests/trace_mutant.py
MODE trace`` answers the trace protocol (docs/oracle-conform.md) with ductile's own trace, changed by MODE:

- ``dt5``: step 5 takes a step 1 % too long, and the error propagates as it would in a simulation (time
  and positions of every later step are off by that much more), except in a replay that starts after
  step 5 (a replay from ductile's state does not inherit the error);
- ``forces5``: the forces of step 5 are 1 % too large (all nodes are driven until step 12, so nothing
  else changes);
- ``swap12``: the events of step 12 are written in the other order;
- ``renumber``: created nodes and elements numbered otherwise, each element's nodes rotated (an even
  permutation): a conforming answer.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from ductile.oracle.trace import trace_oracle


def _dt5(first: int, steps: list) -> None:
    """Step 5 (if this answer holds it) 1 % too long; later steps inherit the time and position error."""
    if not first <= 5 < first + len(steps):
        return
    st5 = steps[5 - first]
    extra, v5 = 0.01 * st5["dt"], np.asarray(st5["v"])
    st5["dt"] *= 1.01
    for st in steps[5 - first:]:
        st["t"] += extra
        x = np.asarray(st["x"])
        x[:len(v5)] += extra * v5
        st["x"] = x.tolist()


def renumber(out: dict, n_before: list[int]) -> None:
    """Reverse the created nodes of every step and the element order, rotate each element's nodes."""
    perm = np.arange(max(st["n_nodes"] for st in out["steps"]))
    for st, n0 in zip(out["steps"], n_before):
        n = st["n_nodes"]
        if n > n0:
            perm[n0:n] = perm[n0:n][::-1]
        p = perm[:n]
        inv = np.empty(n, int)
        inv[p] = np.arange(n)
        for key in ("rest", "x", "v", "forces"):
            st[key] = np.asarray(st[key])[p].tolist()
        tets = inv[np.asarray(st["tets"])][::-1]
        st["tets"] = tets[:, [1, 2, 0, 3]].tolist()             # (0 1 2) -> (1 2 0): even
        for ev in st["events"]:
            if ev.get("copy") is not None:
                ev["copy"] = int(inv[ev["copy"]])


def main(argv: list[str]) -> int:
    mode, oracle = argv
    assert oracle == "trace", oracle
    inp = json.load(sys.stdin)
    out = trace_oracle(inp)
    steps = out["steps"]
    first = int(inp.get("start", {}).get("step", 0)) + 1       # the step number of steps[0]
    if mode == "dt5":
        _dt5(first, steps)
    elif mode == "forces5" and first <= 5 < first + len(steps):
        st = steps[5 - first]
        st["forces"] = (1.01 * np.asarray(st["forces"])).tolist()
    elif mode == "swap12" and first <= 12 < first + len(steps):
        steps[12 - first]["events"].reverse()
    elif mode == "renumber":
        renumber(out, [len(inp["points"])] + [st["n_nodes"] for st in steps[:-1]])
    json.dump(out, sys.stdout, allow_nan=False)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
