"""The trace as a step protocol (docs/oracle-conform.md, "The trace"): ductile's trace oracle reproduces the
golden trace and conforms through ``ductile oracle conform``; a trace 1 % off in the forces of step 5, or with
the events of step 12 swapped, fails at that step and field; a renumbered one passes; the replay confines
an error of one step to that step; the floors are the separation and force floors of the other oracles."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ductile.oracle._schema import load_schema, validate
from ductile.oracle._trace_compare import compare_trace, replay_cases, trace_tolerance
from ductile.oracle.compare import separation_floors
from ductile.oracle.conform import golden_dir, run_case
from ductile.oracle.trace import trace_oracle

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import trace_mutant  # noqa: E402

GOLDEN = json.loads((golden_dir() / "trace_thesis_cube.json").read_text())
INP, EXP, TOL = GOLDEN["input"], GOLDEN["expected"], GOLDEN["tolerance"]
MUTANT = [sys.executable, str(HERE / "trace_mutant.py")]


@pytest.fixture(scope="module")
def ours():
    return trace_oracle(json.loads(json.dumps(INP)))


def test_golden_trace_and_our_output_follow_the_schemas(ours):
    validate(INP, load_schema("trace_oracle_input"), "input")
    validate(EXP, load_schema("trace_oracle_output"), "expected")
    validate(ours, load_schema("trace_oracle_output"), "output")


def test_ductile_reproduces_the_golden_trace(ours):
    # today's kernels sum in another order than the ones that wrote the file: differences of a few 1e-13
    # relative (step 12's velocities, after the event), so at most 1e-3 of the allowed (rtol 1e-9)
    problems, worst = compare_trace(EXP, ours, TOL)
    assert problems == [] and worst <= 1e-3


def test_forces_one_percent_off_at_step_5_fail_there(ours):
    g = copy.deepcopy(ours)
    g["steps"][4]["forces"] = (1.01 * np.asarray(g["steps"][4]["forces"])).tolist()
    problems, worst = compare_trace(EXP, g, TOL)
    # 1 % of forces of ~36 N is ~0.36 N against a floor of ~1e-5 N: every node but none elsewhere
    assert len(problems) == 1 and problems[0].startswith("step 5: field 'forces' node 0:")
    assert worst > 1e3


def test_swapped_events_fail_at_step_12(ours):
    g = copy.deepcopy(ours)
    g["steps"][11]["events"].reverse()
    problems, _ = compare_trace(EXP, g, TOL)
    assert problems and problems[0].startswith("step 12: field 'events': kinds ['fragment', 'fracture']")


def test_renumbered_trace_agrees(ours):
    g = copy.deepcopy(ours)
    n_before = [len(INP["points"])] + [s["n_nodes"] for s in g["steps"][:-1]]
    trace_mutant.renumber(g, n_before)
    assert g["steps"][-1]["tets"] != ours["steps"][-1]["tets"]        # the renumbering changed something
    assert g["steps"][-1]["events"][0]["copy"] != ours["steps"][-1]["events"][0]["copy"]
    # the same numbers paired otherwise: the same worst as unrenumbered (rounding only, see above)
    problems, worst = compare_trace(EXP, g, TOL)
    assert problems == [] and worst == compare_trace(EXP, ours, TOL)[1]


def test_a_wrong_copy_or_a_moved_created_node_is_found(ours):
    g = copy.deepcopy(ours)
    ev = g["steps"][11]["events"][0]
    ev["copy"] = ev["copy"] - 1                     # another created node
    assert compare_trace(EXP, g, TOL)[0][0].startswith("step 12: field 'events' event 0 'copy'")
    g = copy.deepcopy(ours)
    g["steps"][11]["rest"][-1][0] += 1e-3           # a created node elsewhere: paired by connectivity, reported
    assert compare_trace(EXP, g, TOL)[0][0].startswith("step 12: field 'rest' node 14:")
    g = copy.deepcopy(ours)
    t = g["steps"][11]["tets"][3]
    t[0], t[1] = t[1], t[0]                         # one element turned inside out (an odd permutation)
    assert compare_trace(EXP, g, TOL)[0][0].startswith("step 12: field 'tets': 1 expected elements missing")
    g = copy.deepcopy(ours)
    g["steps"][11]["tets"][0][0] = -1               # malformed: refused by the schema, a finding
    assert compare_trace(EXP, g, TOL)[0][0].startswith("ACTUAL is not a valid trace output")


def test_step_floors_are_the_separation_floors_of_the_other_oracles():
    # step 1's detection sees the input at rest: its floors must be separation_floors of that state, the
    # documented rule of the separation files (one float64 evaluation each way: 1e-14 relative)
    mat = {k: v for k, v in INP["material"].items() if k not in ("name", "sources")}
    want = np.asarray(separation_floors({"points": INP["points"], "tets": INP["initial_tets"],
                                         "material": mat})["eigenvalues"])
    got = np.asarray(TOL["atol_steps"][0]["largest_eigenvalues"])
    assert np.abs(got - want).max() <= 1e-14 * want.max()
    # one floor per node, not the file's maximum: the nodes' floors differ by more than a factor 2
    assert got.max() > 2 * got.min() > 0
    # the committed floors are those of the committed expected output (the rule, recomputed)
    again = trace_tolerance(INP, EXP)["atol_steps"]
    for a, b in zip(again, TOL["atol_steps"]):
        assert np.allclose(a["forces"], b["forces"], rtol=1e-12, atol=0)
        assert np.allclose(a["largest_eigenvalues"], b["largest_eigenvalues"], rtol=1e-12, atol=0)


def test_step_one_rounding_noise_passes_a_one_percent_error_later_fails():
    # step 1's eigenvalues are rounding (~1e-12 N; the state has no strain): another summation order gave
    # differences 7.8e8 times rtol * max |step 1|, which the floor (~3e-5 N) must accept
    g = copy.deepcopy(EXP)
    s1 = np.asarray(g["steps"][0]["largest_eigenvalues"])
    assert np.abs(s1).max() < 1e-3 * min(TOL["atol_steps"][0]["largest_eigenvalues"])
    g["steps"][0]["largest_eigenvalues"] = (s1 + 7.8e8 * TOL["rtol"] * np.abs(s1).max()).tolist()
    assert compare_trace(EXP, g, TOL)[0] == []
    for k in ("x", "v", "rest", "forces", "largest_eigenvalues"):
        for step in (1, 5, 11):                     # steps 2, 6 and 12 (the event step)
            g = copy.deepcopy(EXP)
            a = np.asarray(g["steps"][step][k])
            i = np.unravel_index(np.argmax(np.abs(a)), a.shape)[0]
            a[i] *= 1.01                            # one node (the largest entry: 4 nodes have zeta = 0), 1 %
            g["steps"][step][k] = a.tolist()
            p = compare_trace(EXP, g, TOL)[0]
            assert p and p[0].startswith(f"step {step + 1}: field '{k}'"), (k, step, p)
    for key in ("eigenvalue", "normal"):
        g = copy.deepcopy(EXP)
        ev = g["steps"][11]["events"][0]
        ev[key] = (np.asarray(ev[key]) * 1.01).tolist()
        assert compare_trace(EXP, g, TOL)[0][0].startswith(f"step 12: field 'events' event 0 '{key}'")


def test_a_tenth_of_the_allowed_everywhere_passes():
    # every entry of x, v, forces and eigenvalues moved by 0.1 of its allowed difference: agreement, worst 0.1
    g = copy.deepcopy(EXP)
    for st, fl in zip(g["steps"], TOL["atol_steps"]):
        for k in ("x", "v", "forces", "largest_eigenvalues"):
            a = np.asarray(st[k])
            floor = np.asarray(fl.get(k, 0.0)).reshape(-1, *([1] * (a.ndim - 1)))
            allowed = TOL["rtol"] * np.abs(a).max() + floor
            st[k] = (a + 0.1 * allowed).tolist()
    problems, worst = compare_trace(EXP, g, TOL)
    assert problems == [] and 0.09 <= worst <= 0.11


def test_replay_cases_start_from_the_expected_state():
    reps = replay_cases(INP, EXP, TOL)
    # every step of the shipped trace starts on the input mesh (the only event is at the last step)
    assert [k for k, *_ in reps] == list(range(1, 13))
    k, inp, exp, tol = reps[6]
    assert inp["steps"] == 1 and inp["start"]["step"] == 6 and inp["start"]["x"] == EXP["steps"][5]["x"]
    assert exp["steps"] == [EXP["steps"][6]] and tol["atol_steps"] == [TOL["atol_steps"][6]]


def test_conform_runs_ductile_as_a_conforming_trace_command(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ductile", "oracle", "conform", "--quick", "--oracle", "trace",
                          "--trace-must-pass", "--json", str(tmp_path / "r.json"), "--",
                          sys.executable, "-m", "ductile", "oracle"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    names = [c["case"] for c in rep["cases"]]
    assert names == ["trace_thesis_cube.json", "trace_thesis_cube.json/replay-01", "trace_thesis_cube.json/replay-12"]
    assert all(c["passed"] is True and c["tier"] == "must-pass" and c["worst"] <= 1e-3 for c in rep["cases"])


def test_replay_confines_an_error_to_its_step():
    # a step 5 one percent too long: from the start, steps 5 to 12 differ (time and positions inherit it);
    # replayed from the expected state, only step 5 does
    full = run_case([*MUTANT, "dt5"], "trace_thesis_cube.json", "trace", INP, EXP, TOL, 120)
    assert full.passed is False and full.first_failure.startswith("step 5: field 't'")
    assert full.findings >= 8
    reps = {k: (i, e, t) for k, i, e, t in replay_cases(INP, EXP, TOL)}
    r5 = run_case([*MUTANT, "dt5"], "replay-05", "trace", *reps[5], 120)
    r6 = run_case([*MUTANT, "dt5"], "replay-06", "trace", *reps[6], 120)
    assert r5.passed is False and r5.first_failure.startswith("step 5: field 't'")
    assert r6.passed is True, r6.first_failure


def test_compare_cli_takes_a_golden_trace(tmp_path, ours):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(ours))
    g = copy.deepcopy(ours)
    g["steps"][4]["forces"][2][1] *= 1.01
    bad.write_text(json.dumps(g))
    golden = str(golden_dir() / "trace_thesis_cube.json")
    run = [sys.executable, "-m", "ductile", "oracle", "compare", golden]
    a = subprocess.run([*run, str(good)], capture_output=True, text=True)
    b = subprocess.run([*run, str(bad)], capture_output=True, text=True)
    assert a.returncode == 0 and a.stdout.startswith("trace outputs agree"), a.stdout + a.stderr
    assert b.returncode == 1 and "step 5: field 'forces' node 2" in b.stdout, b.stdout + b.stderr
