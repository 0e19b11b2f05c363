"""The independent implementation as a conforming command: ``python tests/independent/run.py ORACLE``
reads an oracle input as JSON on stdin and writes the oracle's output as JSON on stdout
(docs/oracle-conform.md). ``ductile oracle conform -- python tests/independent/run.py`` certifies it.

``--broken`` makes it a deliberately wrong implementation that conform must fail: every nodal force
of the element oracle 1 % too large (the separation tensors, computed from the forces, stay right).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from independent import cohesive, element, fracture, separation  # noqa: E402

ORACLES = {"element": element.element_oracle, "separation": separation.separation_oracle,
           "fracture": fracture.fracture_oracle, "cohesive": cohesive.cohesive_oracle}


def main(argv: list[str]) -> int:
    broken = "--broken" in argv
    args = [a for a in argv if a != "--broken"]
    if len(args) != 1 or args[0] not in ORACLES:
        print(f"usage: run.py [--broken] {{{','.join(ORACLES)}}} < input.json", file=sys.stderr)
        return 2
    doc = json.load(sys.stdin)
    out = ORACLES[args[0]](doc)
    if broken and args[0] == "element":
        for e in out["elements"]:
            e["forces"] = [[1.01 * v for v in row] for row in e["forces"]]
    json.dump(out, sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
