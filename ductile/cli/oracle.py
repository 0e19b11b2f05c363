"""``ductile oracle element|fracture|separation [FILE|-]`` and ``ductile oracle compare``.

An oracle reads one JSON document (a file, or ``-`` for stdin), computes with
the library's own functions and writes one JSON document to stdout. Bad input
ends with exit code 2 and a one-line message that says what is wrong and
where, never a traceback.

The oracles come from a small table, :data:`ORACLES`: each entry names the
module and function that turns the parsed input ``dict`` into the output
``dict``. The module is imported only when its oracle runs, so an oracle
whose module is missing from a build says so (exit 2) instead of breaking
the whole command line.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from typing import Any, Callable

from ..errors import OracleInputError
from ..oracle._json import golden_input, read_json, to_json

__all__ = ["ORACLES", "register"]



#: name -> (module, function, help). A function takes the parsed input and
#: returns the output dict; it raises ValueError (e.g. OracleInputError) for
#: bad input.
ORACLES: dict[str, tuple[str, str, str]] = {
    "element": ("ductile.oracle.element", "element_oracle",
                "per-element F, strain, strain rate, stress, split and nodal forces"),
    "fracture": ("ductile.oracle.fracture", "fracture_oracle",
                 "one fracture event at a node with a given plane (local remeshing, node replication)"),
    "separation": ("ductile.oracle.separation", "separation_oracle",
                   "per-node separation tensor, eigenvalues and the direction of the largest"),
    "trace": ("ductile.oracle.trace", "trace_oracle",
              "a step-level trace of a small simulation (the step protocol of conform; docs/oracle-conform.md)"),
    "cohesive": ("ductile.oracle.cohesive", "cohesive_oracle",
                 "per face pair of a crack: the cohesive law at each Gauss point and the nodal forces"),
}


def _load(name: str) -> Callable[[Any], dict]:
    module, func, _ = ORACLES[name]
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name == module:
            raise OracleInputError(f"the {name} oracle is not available in this build "
                                   f"(module {module} is missing)") from None
        raise
    return getattr(mod, func)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``oracle`` subcommand with one sub-subcommand per entry of :data:`ORACLES`."""
    p = sub.add_parser("oracle", help="JSON in, JSON out: reference numbers for other implementations",
                       description="Read a JSON document (FILE, or - for stdin) and write the "
                                   "library's answer as JSON to stdout.")
    kinds = p.add_subparsers(dest="oracle", metavar="ORACLE", required=True)
    for name, (_, _, help_) in ORACLES.items():
        k = kinds.add_parser(name, help=help_, description=help_)
        k.add_argument("file", nargs="?", default="-", metavar="FILE|-",
                       help="input JSON file, or - (default) for stdin; a golden file "
                            "(verification/golden/*.json) is read through its 'input'")
        k.add_argument("--compact", action="store_true", help="write the JSON on one line")
        k.set_defaults(func=_run)
    c = kinds.add_parser("compare", help="compare two oracle outputs under the documented tolerance rule",
                         description="Compare ACTUAL with EXPECTED (an oracle output, or a golden file whose "
                                     "'expected', 'tolerance' and 'input' are used) and print what differs. "
                                     "Fracture outputs are compared canonically (any numbering). "
                                     "Exit 0: agree, 1: differ, 2: bad input.")
    c.add_argument("expected", metavar="EXPECTED", help="golden file or oracle output (JSON)")
    c.add_argument("actual", metavar="ACTUAL", help="oracle output (JSON; a golden file's 'expected' is used)")
    c.add_argument("--input", metavar="FILE", help="the oracle input, for the absolute floors of a bare EXPECTED "
                   "(ductile's oracle must give EXPECTED from it); with a golden EXPECTED it must be its 'input'")
    c.add_argument("--rtol", type=float, default=None, help="relative tolerance, finite and >= 0 (default: the "
                   "golden file's, else 1e-12)")
    c.set_defaults(func=_compare)
    f = kinds.add_parser("conform", help="run another implementation over every golden file and seeded "
                         "generated cases; print a conformance report",
                         description="Run COMMAND ORACLE (oracle input JSON on stdin, output JSON on stdout; "
                                     "docs/oracle-conform.md) over every golden file and seeded generated "
                                     "cases per oracle, compare each under the tolerance rule and print a "
                                     "report. Exit 0: every must-pass case passes, 1: some fail, 2: bad usage.")
    f.add_argument("--quick", action="store_true", help="a subset: 9 golden files and 2 generated cases "
                   "per oracle")
    f.add_argument("--generated", type=int, default=None, metavar="N",
                   help="generated cases per oracle (default 8, 2 with --quick)")
    f.add_argument("--seed", type=int, default=2026, help="seed of the generated cases (default 2026)")
    f.add_argument("--timeout", type=float, default=120.0, help="seconds per case (default 120)")
    f.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE")
    f.add_argument("--oracle", action="append", choices=("element", "separation", "fracture", "cohesive", "trace"),
                   dest="oracles", metavar="ORACLE", help="only the cases of this oracle (repeatable; default all: "
                   "element, separation, fracture, cohesive, trace)")
    f.add_argument("--trace-must-pass", action="store_true", help="the trace's cases (from the start and the "
                   "replay of each step) are must-pass instead of informative")
    f.add_argument("command", nargs=argparse.REMAINDER, metavar="-- COMMAND...",
                   help="the implementation under test; ORACLE is appended as its last argument")
    f.set_defaults(func=_conform)


def _run(args: argparse.Namespace) -> int:
    prefix = f"ductile oracle {args.oracle}: error:"
    try:
        fn = _load(args.oracle)
        data = golden_input(read_json(args.file), args.oracle, "FILE" if args.file == "-" else args.file)
        out = fn(data)
        text = json.dumps(to_json(out), indent=None if args.compact else 1, allow_nan=False)
    except RecursionError:
        print(f"{prefix} input: nested too deeply to be oracle input", file=sys.stderr)
        return 2
    except OverflowError as e:  # e.g. an integer beyond int64 where node indices go
        print(f"{prefix} input: a number is out of range ({e})", file=sys.stderr)
        return 2
    except (ValueError, TypeError, KeyError, IndexError) as e:
        # ValueError covers OracleInputError, MeshError, Material errors and the
        # fracture oracle's own input errors; one line, what and where.
        msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        msg = msg.splitlines()[0] if msg.strip() else ""
        if not isinstance(e, ValueError):
            msg = f"{type(e).__name__}: {msg}"
        print(f"{prefix} {msg}", file=sys.stderr)
        return 2
    sys.stdout.write(text + "\n")
    return 0


def _tolerance_and_input(args: argparse.Namespace, exp: dict, kind: str, expected: dict) -> dict[str, Any]:
    """The tolerance of the comparison; ``--input`` must be EXPECTED's input (see ``_compare``)."""
    from ..oracle._json import is_golden
    from ..oracle.compare import DEFAULT_RTOL, compare_documents, default_tolerance

    golden = is_golden(exp)
    inp = golden_input(read_json(args.input), kind, "--input") if args.input else None
    if golden and inp is not None and inp != exp["input"]:
        raise OracleInputError(f"--input {args.input}: not the input of the golden file EXPECTED "
                               "(leave --input out: the golden file's own 'input' is used)")
    if golden and args.rtol is None:
        return dict(exp["tolerance"])
    if golden:
        inp = exp["input"]
    from ..oracle._trace_compare import TRACE_RTOL

    default = TRACE_RTOL if kind == "trace" else DEFAULT_RTOL
    tol = default_tolerance(kind, inp, expected, default if args.rtol is None else args.rtol)
    if inp is not None and not golden:
        # a bare EXPECTED carries no input: the one given must produce it, else its floors are not EXPECTED's
        problems, _ = compare_documents(kind, expected, json.loads(json.dumps(to_json(_load(kind)(inp)))), tol)
        if problems:
            raise OracleInputError(f"--input {args.input}: ductile's {kind} oracle on it does not give EXPECTED "
                                   f"({problems[0]}); the floors would not be EXPECTED's")
    return tol


def _compare(args: argparse.Namespace) -> int:
    from ..oracle._json import is_golden
    from ..oracle.compare import compare_documents, guess_oracle

    prefix = "ductile oracle compare: error:"
    try:
        exp, act = read_json(args.expected), read_json(args.actual)
        for name, doc in (("EXPECTED", exp), ("ACTUAL", act)):
            if not isinstance(doc, dict):
                raise OracleInputError(f"{name}: expected a JSON object")
        expected = exp["expected"] if is_golden(exp) else exp
        actual = act["expected"] if is_golden(act) else act
        kind = exp["oracle"] if is_golden(exp) else guess_oracle(expected)
        if kind not in ORACLES:
            raise OracleInputError(f"EXPECTED: a golden file of the {kind!r} oracle ('compare' takes element, "
                                   "separation, fracture, cohesive and trace outputs)")
        if args.rtol is not None and not (math.isfinite(args.rtol) and args.rtol >= 0):
            raise OracleInputError(f"--rtol: must be a finite number >= 0, got {args.rtol}")
        tol = _tolerance_and_input(args, exp, kind, expected)
        problems, worst = compare_documents(kind, expected, actual, tol)
    except (ValueError, TypeError, KeyError, IndexError) as e:
        msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        if isinstance(e, (KeyError, IndexError, TypeError)):
            msg = f"malformed document ({type(e).__name__}: {msg})"
        print(f"{prefix} {msg.splitlines()[0] if msg.strip() else type(e).__name__}", file=sys.stderr)
        return 2
    if problems:
        print(f"{kind} outputs differ ({len(problems)} findings):")
        for p in problems:
            print(f"  {p}")
        return 1
    print(f"{kind} outputs agree (largest difference {worst:.3g} of the allowed)")
    return 0


def _conform(args: argparse.Namespace) -> int:
    from ..oracle.conform import conform, report_json, report_lines

    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        print("ductile oracle conform: error: no COMMAND given (ductile oracle conform -- python my_oracle.py)",
              file=sys.stderr)
        return 2
    if args.generated is not None and args.generated < 0 or not args.timeout > 0:
        print("ductile oracle conform: error: --generated must be >= 0 and --timeout > 0", file=sys.stderr)
        return 2
    from ..oracle.conform import ORACLE_NAMES

    results = conform(command, quick=args.quick, generated=args.generated, seed=args.seed, timeout=args.timeout,
                      oracles=tuple(args.oracles or ORACLE_NAMES), trace_must_pass=args.trace_must_pass)
    for line in report_lines(results, command):
        print(line)
    doc = report_json(results, command)
    if args.json:
        try:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=1, allow_nan=False)
                fh.write("\n")
        except OSError as e:
            print(f"ductile oracle conform: error: cannot write {args.json}: {e}", file=sys.stderr)
            return 2
    return 0 if doc["conforms"] else 1
