"""verification/golden/README.md is written from the files, and the counts it states are the files'."""

import json
import re

from ductile_verification.golden.generate import HERE
from ductile_verification.golden.readme import readme

TEXT = (HERE / "README.md").read_text(encoding="utf-8")
FILES = {p.name: json.loads(p.read_text()) for p in sorted(HERE.glob("*.json"))}


def test_readme_is_what_the_files_give():
    assert TEXT == readme(), "run: python -m verification.golden.readme"


def test_every_file_is_listed_once_with_its_counts():
    """Parsed from the README text, checked against the JSON files (not against the generator)."""
    assert f"## Files ({len(FILES)})" in TEXT
    rows = {}
    for line in TEXT.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]   # "\|" inside a cell is text
            rows[cells[0].strip("`")] = " | ".join(cells[2:])
    listed = set(rows) | {n for n in FILES if n.startswith("trace_") and f"`{n}`" in TEXT}
    assert listed == set(FILES)
    for name, d in FILES.items():
        inp, out = d["input"], d["expected"]
        if d["oracle"] == "element":
            assert rows[name].split(" | ")[0] == str(len(inp["elements"])), name
            assert rows[name].split(" | ")[1].startswith(f"{d['tolerance']['rtol']:g}"), name
        elif d["oracle"] == "separation":
            assert rows[name].split(" | ")[0] == f"{len(inp['tets'])}, {len(inp['points'])}", name
        elif d["oracle"] == "fracture":
            assert rows[name] == (f"{out['status']}, {len(inp['tets'])} -> {len(out['tets'])}, "
                                  f"{len(inp['points'])} -> {len(out['points'])}"), name
        elif d["oracle"] == "cohesive":
            faces = sum(1 + len(q["second"]) for q in inp["pairs"])
            assert rows[name].split(" | ")[0] == f"{len(inp['pairs'])}, {faces}", name
        else:
            steps = out["steps"]
            assert (f"{len(steps)} steps, from\n{len(inp['initial_tets'])} tets / {len(inp['points'])} nodes to "
                    f"{steps[-1]['n_elements']} tets /\n{steps[-1]['n_nodes']} nodes") in TEXT
    for oracle in ("element", "separation", "fracture", "cohesive"):
        n = sum(d["oracle"] == oracle for d in FILES.values())
        assert f"`ductile oracle {oracle}`" in TEXT and re.search(rf"{oracle}`\)[^\n]*: {n} files", TEXT), oracle


def test_trace_input_states_what_drives_it():
    """The driven velocities are in the input: rate * (corner - centre), centre the mean rest point
    (the description's rule, recomputed here from the rest points); the initial velocity is zero."""
    from ductile_verification.cases.thesis import EXPANSION_RATE

    inp = FILES["trace_thesis_cube.json"]["input"]
    import numpy as np

    P = np.asarray(inp["points"])
    want = EXPANSION_RATE * (P - P.mean(axis=0))
    got = np.array([inp["prescribed_velocities"][str(i)] for i in range(len(P))])
    assert np.abs(got - want).max() <= 1e-15 * np.abs(want).max() * 10    # one subtraction, one product
    assert np.all(np.asarray(list(inp["driven_velocities"].values())) == 0.0)
    assert set(inp["fracture"]) == {"snap", "min_quality", "min_size"}
