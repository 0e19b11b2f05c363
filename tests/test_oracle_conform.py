"""``ductile oracle conform -- COMMAND``: the independent implementation (tests/independent/run.py)
conforms; the same command with one deliberate error (every element force 1 % too large) does not,
and the report names the field. Kept cheap: --quick (9 golden files, 2 generated cases per oracle)."""

import json
import subprocess
import sys
from pathlib import Path

from ductile.oracle.conform import CONTRACT_VERSION, TIERS, conform, golden_dir

RUN = [sys.executable, str(Path(__file__).resolve().parent / "independent" / "run.py")]


def test_independent_implementation_conforms(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ductile", "oracle", "conform", "--quick", "--json",
                          str(tmp_path / "r.json"), "--", *RUN], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith(f"ductile oracle conform, contract {CONTRACT_VERSION}:")
    assert lines[-1].startswith("CONFORMS: ")
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["conforms"] is True and rep["contract_version"] == CONTRACT_VERSION
    cases = {c["case"]: c for c in rep["cases"]}
    # every oracle is exercised by golden files and generated cases, each must-pass case passed
    for oracle in ("element", "separation", "fracture"):
        assert any(c["oracle"] == oracle and not c["case"].startswith("generated/") for c in cases.values())
        assert any(c["oracle"] == oracle and c["case"].startswith("generated/") for c in cases.values())
    must = [c for c in cases.values() if c["tier"] == "must-pass"]
    assert must and all(c["passed"] is True and c["worst"] <= 1.0 for c in must)
    # the independent implementation answers the three oracles only: the trace's cases are run, fail and are
    # informative (tests/test_oracle_trace.py runs ductile itself as a conforming trace command)
    trace = [c for c in cases.values() if c["case"].startswith("trace_")]
    assert trace and all(c["tier"] == "informative" and c["passed"] is False
                         and c["first_failure"].startswith("command: exit status 2") for c in trace)


def test_broken_implementation_fails_naming_the_field():
    # the three oracles the independent implementation answers (its trace cases fail: see above)
    results = conform([*RUN, "--broken"], quick=True, generated=1, oracles=("element", "separation", "fracture"))
    failed = [r for r in results if r.passed is False]
    # every element case fails (forces 1 % off: >> rtol, 1.2e-6 for the far sliver, and the floors),
    # nothing else does
    assert failed and {r.oracle for r in failed} == {"element"}
    assert all(r.oracle != "element" or r.passed is False for r in results)
    assert all("field 'forces'" in r.first_failure and r.tier == "must-pass" for r in failed)
    assert all(r.worst > 1 for r in failed)


def test_a_command_that_crashes_or_writes_garbage_fails(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import sys\nprint('not json')\n")
    res = conform([sys.executable, str(bad)], quick=True, generated=0)
    run = [r for r in res if r.passed is not None]
    assert len(run) == len(res) and all(r.passed is False and r.first_failure.startswith("command: stdout: invalid JSON")
                       for r in run)


def test_every_golden_file_has_a_tier():
    for p in golden_dir().glob("*.json"):
        assert any(p.name.startswith(k) for k in TIERS), p.name
