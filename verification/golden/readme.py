"""Write ``verification/golden/README.md`` from the golden files themselves.

Usage::

    python -m verification.golden.readme            # rewrite README.md
    python -m verification.golden.readme --check    # exit 1 if README.md is not what the files give

Every count the README states (elements, nodes, status, rtol, steps) is read from the files, so the
README cannot drift from them; ``tests/test_golden_readme.py`` checks both the text and the counts.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent


def _rtol(d: dict[str, Any]) -> str:
    t = d["tolerance"]
    by = t.get("rtol_fields")
    extra = f"; volume, beta {by['beta']:g}" if by else ""
    return f"{t['rtol']:g}{extra}"


def _row(name: str, d: dict[str, Any]) -> str:
    inp, out = d["input"], d["expected"]
    if d["oracle"] == "element":
        counts = f"{len(inp['elements'])} | {_rtol(d)}"
    elif d["oracle"] == "separation":
        counts = f"{len(inp['tets'])}, {len(inp['points'])} | {_rtol(d)}"
    elif d["oracle"] == "cohesive":
        counts = f"{len(inp['pairs'])}, {sum(1 + len(q['second']) for q in inp['pairs'])} | {_rtol(d)}"
    else:
        counts = f"{out['status']}, {len(inp['tets'])} -> {len(out['tets'])}, {len(inp['points'])} -> {len(out['points'])}"
    desc = d["description"].replace("|", "\\|")       # a table cell: a bare | would end it
    return f"| `{name}` | {desc} | {counts} |"


HEADERS = {
    "element": ("`element_<name>.json` (the element oracle, `ductile oracle element`):",
                "| file | what it exercises | elements | rtol |\n|---|---|---|---|"),
    "separation": ("`separation_<name>.json` (the separation oracle, `ductile oracle separation`):",
                   "| file | what it exercises | tets, nodes | rtol |\n|---|---|---|---|"),
    "fracture": ("`fracture_<name>.json` (the fracture oracle, `ductile oracle fracture`), one event each "
                 "(rtol 1e-12):",
                 "| file | what it exercises | status, tets in -> out, nodes in -> out |\n|---|---|---|"),
    "cohesive": ("`cohesive_<name>.json` (the cohesive oracle, `ductile oracle cohesive`), the law of crack face "
                 "pairs:",
                 "| file | what it exercises | pairs, faces | rtol |\n|---|---|---|---|"),
}

INTRO = """# Golden vectors for other implementations

These files let an implementation of O'Brien & Hodgins (1999) / O'Brien,
Bargteil & Hodgins (2002) written in another language check itself against
ductile, element by element, node by node and event by event, without
running Python. The contracts are `docs/oracle-element.md`,
`docs/oracle-separation.md`, `docs/oracle-fracture.md`, `docs/oracle-cohesive.md`, the tolerance rule
`docs/oracle-tolerance.md` and the conformance runner `docs/oracle-conform.md`.
This README is written from the files by `python -m verification.golden.readme`
(every count below is read from them).

## Files ({total})
"""

BODY = """Each element, separation, fracture or cohesive file is one JSON object:

- `oracle`: `"element"`, `"separation"`, `"fracture"` or `"cohesive"` (`"trace"` for the trace);
- `description`: what the case is;
- `input`: a document in exactly the input format of the oracle (schemas
  `ductile/schemas/*_oracle_input.json`); the oracles also read the golden
  file itself (`ductile oracle element element_uniaxial.json` uses its `input`);
- `expected`: the oracle's output document for that input, exactly its
  format (schemas `ductile/schemas/*_oracle_output.json`);
- `tolerance`: `rtol` (and `rtol_fields` where an element is
  ill-conditioned), the absolute floors `atol` per field **with one floor per
  element, node or face pair**, the `rule` and the `reason`;
- `produced_by`: how the numbers were made.

## Conventions you must match

- `strain = F^T F - I` is **twice** the Green-Lagrange strain (the papers' convention);
- `stress` is the papers' sigma, a material-frame stress whose elastic part is
  **twice** the second Piola-Kirchhoff stress of St. Venant-Kirchhoff;
- `forces = -(volume/2) F sigma B^T` with `B = beta[:, 0:3]` (forces *on* the nodes);
- the plastic update runs before the stress of the same evaluation (project
  rule), and `elastic_limit`, `plastic_limit` bound the doubled strain.

## How to use them

1. Make your implementation a conforming command (`docs/oracle-conform.md`)
   and run `ductile oracle conform -- YOUR_COMMAND`: every file below and
   seeded generated cases, one report.
2. Or, per file, feed `input` to your implementation and compare under the
   file's `tolerance` with the rule of `docs/oracle-tolerance.md`: per field
   `k`, entry `e` by entry, `|got - expected| <= rtol_k * max |expected[k]| +
   atol[k][e]`. The floors come from the scale of the terms each field of
   that element or node is summed from, so fields that vanish to rounding
   (rigid motion) are compared against that rounding, not against zero; the
   loss of accuracy of an ill-conditioned element is in the stated `rtol`.
3. Or let ductile compare: `ductile oracle compare element_uniaxial.json
   my_output.json` prints every finding (exit 1) or the largest difference as
   a fraction of the allowed (exit 0). Fracture outputs are compared
   **canonically** (nodes by position and copy side, coincident ones through
   the connectivity; elements and crack faces as oriented simplices; cut
   edges by their ends), so your numbering may differ from ductile's; a
   malformed output is a finding, never an agreement.

In Python: `ductile.oracle.compare.compare_documents(oracle, expected, got,
tolerance)` returns the findings and the largest difference as a fraction of
the allowed.

An implementation written from the documents alone passes every file:
`tests/independent/` (it imports nothing of ductile) is checked against all
of them by `tests/test_independent.py` and through `ductile oracle conform`
by `tests/test_oracle_conform.py`; a direct 4x4 inverse fails
`element_sliver_far.json`.

## How they were produced and how drift is caught

`python -m verification.golden.generate` writes every file from a seeded
random generator (inputs rounded to 12 significant digits) and ductile's own
oracles. `python -m verification.golden.generate --check` regenerates them in
memory, compares them with the committed files under the committed tolerance,
prints a summary (`checked {total} golden files: {total} agree, 0 differ;
largest drift ... of the allowed tolerance`) and exits 1 on any difference
beyond it. `python -m verification.golden.generate --tolerances-only`
rewrites only the tolerances (and descriptions) of the committed files from
their committed inputs and expected outputs, and
`python -m verification.golden.diff_files OLD NEW` shows that nothing else
changed. `tests/test_golden.py` runs the check, compares the elastic parts of
every element file with **exact rational arithmetic**
(`verification/references/exact.py`), checks the plasticity file against the
formulas written out independently, the split identities, every fracture
file's invariants, that the trace repeats bit for bit, and runs the oracles
on every `input`; `tests/test_oracle_tolerance.py` checks that a 1 % error
of any field of any file is caught. Regenerate the files only when a change
of the numbers is intended, and say why in the commit.
"""


def _trace(name: str, d: dict[str, Any]) -> str:
    inp, steps = d["input"], d["expected"]["steps"]
    first = next((s for s in steps if s["events"]), None)
    kinds = sorted({e.get("kind", "?") for s in steps for e in s["events"]})
    when = (f"the first event at step {first['step']} ({', '.join(kinds)})" if first else "no event")
    return f"""`{name}`: a step-level trace of a small deterministic scene, {len(steps)} steps, from
{len(inp['initial_tets'])} tets / {len(inp['points'])} nodes to {steps[-1]['n_elements']} tets /
{steps[-1]['n_nodes']} nodes after {when}. Its description:
"{d['description']}"

`input` (schema `ductile/schemas/trace_oracle_input.json`) holds the rest
points, the initial connectivity (recorded before the run),
`driven_velocities` (despite the name, the velocity of every node in the
state before step 1: the initial velocity, zeros), `prescribed_velocities`
(the velocity each corner, and every copy of it, is driven at: rate times
corner minus centre, the centre the mean of the rest points), the material,
the integrator, the safety factor of the stable step and the fracture
parameters (`snap`, `min_quality`, `min_size`). Rules an implementation must
follow beyond `docs/method.md` (`docs/oracle-conform.md`, "The trace"): each
step evaluates the forces at the start, detects and processes the events,
and when the mesh changed **evaluates the forces again on the split mesh**
(no second plastic update) before the kick, taking the new mesh's stable
step if it is smaller; the prescribed velocities are imposed after the kick.
After every step `expected.steps` holds the time, step size, node and
element counts, rest and world positions, velocities, the nodal forces of
the kick, the connectivity, the largest separation eigenvalue of every node
at that step's detection, and the events (schema
`ductile/schemas/trace_oracle_output.json`). Tolerance: `rtol =
{d['tolerance']['rtol']:g}` of each field's largest value in the step, plus
per-step, per-node floors (`tolerance.atol_steps`) for the forces and the
eigenvalues, the floors of the other oracles in that step's state
(`docs/oracle-tolerance.md`); counts, connectivity (any numbering of created
nodes and elements) and the events' kind, node, status, copy and
`elements_created` exactly. `ductile oracle conform` runs it as a step
protocol, from the start and replayed step by step from the expected state
(informative unless `--trace-must-pass`).
"""


def readme(directory: Path = HERE) -> str:
    """The README text for the golden files in ``directory``."""
    files = sorted(directory.glob("*.json"))
    docs = {p.name: json.loads(p.read_text(encoding="utf-8")) for p in files}
    parts = [INTRO.format(total=len(files))]
    for oracle, (head, table) in HEADERS.items():
        rows = [_row(n, d) for n, d in docs.items() if d["oracle"] == oracle]
        parts.append(f"{head} {len(rows)} files\n\n{table}\n" + "\n".join(rows) + "\n")
    for n, d in docs.items():
        if d["oracle"] == "trace":
            parts.append(_trace(n, d))
    parts.append(BODY.format(total=len(files)))
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) ``README.md``."""
    p = argparse.ArgumentParser(prog="python -m verification.golden.readme")
    p.add_argument("--check", action="store_true", help="exit 1 if README.md differs from the files")
    a = p.parse_args(argv)
    text, path = readme(), HERE / "README.md"
    if a.check:
        ok = path.read_text(encoding="utf-8") == text
        print("README.md is up to date" if ok else "README.md differs from the files: run "
              "python -m verification.golden.readme")
        return 0 if ok else 1
    path.write_text(text, encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
