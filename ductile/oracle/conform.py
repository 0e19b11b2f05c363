"""``ductile oracle conform -- COMMAND...``: certify another implementation against the oracle contract.

The command under test is run once per case as ``COMMAND... ORACLE`` (``ORACLE`` one of
``element``, ``separation``, ``fracture``, ``cohesive``, ``trace``, appended as the last argument), with the oracle input
as JSON on stdin; it must write the oracle's output document as JSON on stdout and exit 0
(``docs/oracle-conform.md``). The cases are every golden file (``verification/golden``) and a
seeded set of generated cases per oracle (:mod:`ductile.oracle.cases`, expected outputs from
ductile's own oracles). Each output is compared under the rule of ``docs/oracle-tolerance.md``
(:func:`ductile.oracle.compare.compare_documents`); the report gives, per case, pass or fail,
the largest difference as a fraction of the allowed and the first finding (field and entry).
The golden trace is run as a step protocol: once from the start, and once per step from the expected
state of the step before (the replay, :func:`ductile.oracle._trace_compare.replay_cases`), compared
step by step (:func:`ductile.oracle._trace_compare.compare_trace`).

Tiers (test262 / Khronos CTS style): a ``must-pass`` case that fails makes the run fail (exit 1);
an ``informative`` case is reported only. :data:`TIERS` states the tier of every case kind.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..errors import OracleInputError
from ._json import parse_json, to_json

__all__ = ["CONTRACT_VERSION", "TIERS", "ORACLE_NAMES", "Result", "golden_dir", "run_case", "conform", "report_lines", "report_json"]

#: Version of the oracle contract the report certifies against (docs, schemas, golden files, tolerance
#: rule). 1.x: element, separation and fracture oracles; 1.2 added the trace's step protocol and replay,
#: and the cohesive oracle with cohesive_pairs.json.
CONTRACT_VERSION = "1.2"
#: tier and reason per case kind (golden file prefix or generated oracle)
TIERS: dict[str, tuple[str, str]] = {
    "element_": ("must-pass", "the element oracle's contract (docs/oracle-element.md)"),
    "separation_": ("must-pass", "the separation oracle's contract (docs/oracle-separation.md)"),
    "fracture_": ("must-pass", "the fracture oracle's contract (docs/oracle-fracture.md)"),
    "cohesive_": ("must-pass", "the cohesive oracle's contract (docs/oracle-cohesive.md)"),
    "trace_": ("informative", "the trace's step protocol (docs/oracle-conform.md, 'The trace'): a whole "
                              "simulation beyond the three oracles, run and reported; --trace-must-pass makes "
                              "it (and its replay) must-pass"),
    "generated/element": ("must-pass", "seeded inputs of the element contract (ductile.oracle.cases)"),
    "generated/separation": ("must-pass", "seeded inputs of the separation contract"),
    "generated/fracture": ("must-pass", "seeded events of the fracture contract"),
}
#: the oracles a conforming command answers (the ``ORACLE`` argument)
ORACLE_NAMES = ("element", "separation", "fracture", "cohesive", "trace")
#: the golden files --quick takes (one or two per oracle, small inputs)
QUICK_GOLDEN = ("element_uniaxial.json", "element_sliver_far.json", "element_plastic.json",
                "separation_cube5_stretched.json", "separation_cube5_rigid.json",
                "fracture_one_tet_two_cuts.json", "fracture_two_tets_node_off_face.json",
                "fracture_one_tet_quality_bound.json",
                "cohesive_pairs.json")


@dataclass
class Result:
    """One case of a conformance run."""

    case: str
    oracle: str
    tier: str
    passed: bool | None                 # None: not run (informative cases without a protocol)
    worst: float | None = None          # largest difference as a fraction of the allowed
    first_failure: str = ""
    findings: int = 0
    seconds: float = 0.0
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def golden_dir() -> Path:
    """The shipped golden files (``verification/golden`` in a checkout, ``ductile_verification/golden``
    in an installed wheel)."""
    here = Path(__file__).resolve().parents[2] / "verification" / "golden"
    if here.is_dir():
        return here
    import importlib.util

    spec = importlib.util.find_spec("ductile_verification.golden")
    if spec is None or spec.origin is None:
        raise OracleInputError("the golden files are not installed (no verification/golden, no "
                               "ductile_verification.golden)")
    return Path(spec.origin).parent


def _tier(case: str, trace_must_pass: bool = False) -> tuple[str, str]:
    if trace_must_pass and case.startswith("trace_"):
        return "must-pass", "--trace-must-pass"
    return next((t for prefix, t in TIERS.items() if case.startswith(prefix)), ("must-pass", "default"))


def run_case(command: Sequence[str], case: str, oracle: str, inp: Any, expected: Any, tolerance: Any,
             timeout: float, tier: str | None = None) -> Result:
    """Run ``command`` on one input and compare its output with ``expected`` (``tier``: the case's, by
    default from :data:`TIERS`)."""
    from .compare import compare_documents

    tier = tier or _tier(case)[0]
    t0 = time.perf_counter()

    def fail(msg: str) -> Result:
        return Result(case, oracle, tier, False, None, msg, 1, time.perf_counter() - t0)

    try:
        p = subprocess.run([*command, oracle], input=json.dumps(inp), capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return fail(f"command: no answer within {timeout:g} s")
    except OSError as e:
        return fail(f"command: cannot run {command[0]!r}: {e}")
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or [""])[-1]
        return fail(f"command: exit status {p.returncode} ({last[:200]})")
    try:
        got = parse_json(p.stdout, "stdout")
    except OracleInputError as e:
        return fail(f"command: {e}")
    if not isinstance(got, dict):
        return fail("command: stdout is not a JSON object")
    try:
        problems, worst = compare_documents(oracle, expected, got, tolerance)
    except (ValueError, TypeError, KeyError, IndexError) as e:
        return fail(f"compare: malformed output ({type(e).__name__}: {e})")
    return Result(case, oracle, tier, not problems, float(worst), problems[0] if problems else "", len(problems),
                  time.perf_counter() - t0)


def _trace_cases(name: str, d: Mapping[str, Any], quick: bool) -> Iterable[tuple[str, str, Any, Any, Any]]:
    """The golden trace from the start, then its replay per step (``--quick``: of the first and last step)."""
    from ._trace_compare import replay_cases

    yield name, "trace", d["input"], d["expected"], d["tolerance"]
    reps = replay_cases(d["input"], d["expected"], d["tolerance"])
    for k, inp, exp, tol in (reps[:1] + reps[-1:] if quick and len(reps) > 2 else reps):
        yield f"{name}/replay-{k:02d}", "trace", inp, exp, tol


def _cases(quick: bool, generated: int, seed: int,
           oracles: Sequence[str] = ORACLE_NAMES) -> Iterable[tuple[str, str, Any, Any, Any]]:
    """(case, oracle, input, expected, tolerance) of every golden file (of ``oracles``), then of the
    generated cases."""
    from .compare import default_tolerance
    from .element import element_oracle
    from .fracture import fracture_oracle
    from .separation import separation_oracle
    from .cases import generated_cases

    for path in sorted(golden_dir().glob("*.json")):
        if quick and path.name not in QUICK_GOLDEN and not path.name.startswith("trace_"):
            continue
        d = json.loads(path.read_text(encoding="utf-8"))
        if d["oracle"] not in oracles:
            continue
        if d["oracle"] == "trace":
            yield from _trace_cases(path.name, d, quick)
            continue
        yield path.name, d["oracle"], d["input"], d["expected"], d["tolerance"]
    ours = {"element": element_oracle, "separation": separation_oracle, "fracture": fracture_oracle}
    for oracle, fn in ours.items():
        if oracle not in oracles:
            continue
        for case, inp, rtol in generated_cases(oracle, generated, seed):
            expected = json.loads(json.dumps(to_json(fn(json.loads(json.dumps(inp))))))
            yield case, oracle, inp, expected, default_tolerance(oracle, inp, expected, rtol)


def conform(command: Sequence[str], quick: bool = False, generated: int | None = None, seed: int = 2026,
            timeout: float = 120.0, oracles: Sequence[str] = ORACLE_NAMES,
            trace_must_pass: bool = False) -> list[Result]:
    """Run ``command`` over the golden files and ``generated`` seeded cases per oracle (default 8,
    2 with ``quick``), restricted to ``oracles``; returns one :class:`Result` per case, in the order of
    the report. ``trace_must_pass`` makes the trace's cases must-pass (default: informative)."""
    n = (2 if quick else 8) if generated is None else generated
    unknown = sorted(set(oracles) - set(ORACLE_NAMES))
    if unknown:
        raise OracleInputError(f"unknown oracle {unknown[0]!r} (one of {', '.join(ORACLE_NAMES)})")
    return [run_case(command, case, oracle, inp, expected, tol, timeout, _tier(case, trace_must_pass)[0])
            for case, oracle, inp, expected, tol in _cases(quick, n, seed, oracles)]


def report_lines(results: Sequence[Result], command: Sequence[str]) -> list[str]:
    """The human-readable report: one line per case, then the verdict."""
    lines = [f"ductile oracle conform, contract {CONTRACT_VERSION}: {' '.join(command)}"]
    for r in results:
        status = "skip" if r.passed is None else ("pass" if r.passed else "FAIL")
        worst = "" if r.worst is None else f"  worst {r.worst:.3g} of allowed"
        tail = f"  {r.first_failure}" if r.first_failure else (f"  ({r.note})" if r.note else "")
        lines.append(f"  {status}  {r.tier:<11}  {r.case}{worst}{tail}")
    must = [r for r in results if r.tier == "must-pass"]
    bad = [r for r in must if not r.passed]
    lines.append(f"{'CONFORMS' if not bad else 'DOES NOT CONFORM'}: {len(must) - len(bad)}/{len(must)} must-pass "
                 f"cases pass; {sum(1 for r in results if r.tier == 'informative')} informative")
    return lines


def report_json(results: Sequence[Result], command: Sequence[str]) -> dict[str, Any]:
    """The JSON version of the report (``--json FILE``)."""
    must = [r for r in results if r.tier == "must-pass"]
    return {"contract_version": CONTRACT_VERSION, "command": list(command),
            "conforms": all(r.passed for r in must), "must_pass": len(must),
            "must_pass_failed": sum(1 for r in must if not r.passed),
            "tiers": {k: {"tier": t, "reason": why} for k, (t, why) in TIERS.items()},
            "cases": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(r).items()}
                      for r in results]}
