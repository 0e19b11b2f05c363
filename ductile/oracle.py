"""JSON oracles for other implementations: ``ductile oracle element|fracture``.

An oracle reads one JSON document (a file, or ``-`` for stdin), computes with
the library's own functions and writes one JSON document to stdout. Bad input
ends with exit code 2 and a one-line message that says what is wrong and
where (``elements[3].rest: expected 4x3 numbers, got 4x2``), never a
traceback.

The oracles come from a small table, :data:`ORACLES`: each entry names the
module and function that turns the parsed input ``dict`` into the output
``dict``. The module is imported only when its oracle runs, so an oracle
whose module is missing from a build says so (exit 2) instead of breaking
the whole command line. The JSON helpers here (:func:`read_json`,
:func:`require`, :func:`check_keys`, :func:`matrix`, :func:`number`,
:func:`write_json`) are shared by all oracles so that every oracle reports
bad input the same way.

The element oracle's contract is documented in ``docs/oracle-element.md``
and as JSON Schemas in ``ductile/schemas/element_oracle_input.json`` and
``element_oracle_output.json``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, TextIO

import numpy as np

__all__ = [
    "OracleInputError",
    "ORACLES",
    "read_json",
    "parse_json",
    "require",
    "check_keys",
    "number",
    "matrix",
    "write_json",
    "to_json",
    "element_oracle",
    "schema_path",
    "register",
]


class OracleInputError(ValueError):
    """Bad oracle input; the message says what is wrong and where."""


# --------------------------------------------------------------------------
# shared JSON helpers
# --------------------------------------------------------------------------

def _reject_constant(name: str) -> float:
    raise OracleInputError(f"invalid JSON: {name} is not a JSON number")


def parse_json(text: str, where: str = "input") -> Any:
    """Parse JSON text strictly (``NaN``/``Infinity`` are not numbers).

    Raises
    ------
    OracleInputError
        ``input: invalid JSON at line L column C: ...``.
    """
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise OracleInputError(f"{where}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None


def read_json(source: str | Path | None = "-", stdin: TextIO | None = None) -> Any:
    """Read and parse a JSON document from a file or from stdin (``-``).

    Parameters
    ----------
    source : str or Path or None
        File name; ``"-"`` or None reads ``stdin``.
    stdin : text stream, optional
        Stream to read for ``-`` (default ``sys.stdin``).

    Returns
    -------
    The parsed document.

    Raises
    ------
    OracleInputError
        Missing or unreadable file, invalid JSON.
    """
    if source is None or str(source) == "-":
        text = (stdin or sys.stdin).read()
        where = "stdin"
    else:
        p = Path(source)
        where = str(p)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise OracleInputError(f"no such input file: {p}") from None
        except (OSError, UnicodeDecodeError) as e:
            raise OracleInputError(f"cannot read {p}: {e}") from None
    if not text.strip():
        raise OracleInputError(f"{where}: empty input (expected a JSON object)")
    return parse_json(text, where)


def _type_name(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"a boolean ({json.dumps(v)})"
    if isinstance(v, str):
        s = v if len(v) <= 20 else v[:17] + "..."
        return f"a string ({json.dumps(s)})"
    if isinstance(v, Mapping):
        return "an object"
    if isinstance(v, list):
        return "a list"
    return type(v).__name__


def require(obj: Any, key: str, where: str) -> Any:
    """``obj[key]``, with an error naming ``where`` if ``obj`` is no object or lacks ``key``."""
    if not isinstance(obj, Mapping):
        raise OracleInputError(f"{where}: expected an object, got {_type_name(obj)}")
    if key not in obj:
        raise OracleInputError(f"{where}: missing key '{key}'")
    return obj[key]


def check_keys(obj: Any, allowed: Iterable[str], where: str) -> None:
    """Fail on keys of ``obj`` outside ``allowed`` (typos must not pass silently)."""
    if not isinstance(obj, Mapping):
        raise OracleInputError(f"{where}: expected an object, got {_type_name(obj)}")
    allowed = list(allowed)
    extra = [k for k in obj if k not in allowed]
    if extra:
        raise OracleInputError(f"{where}: unknown key '{extra[0]}' (allowed: {', '.join(allowed)})")


def number(v: Any, where: str) -> float:
    """A finite JSON number as float (booleans, strings, null, NaN are errors)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise OracleInputError(f"{where}: expected a number, got {_type_name(v)}")
    try:
        f = float(v)
    except OverflowError:
        raise OracleInputError(f"{where}: number {v} is too large for float64") from None
    if not math.isfinite(f):
        raise OracleInputError(f"{where}: expected a finite number, got {v}")
    return f


def _shape_of(v: Any) -> str:
    """Describe what a value looks like, for 'expected RxC numbers, got ...'."""
    if not isinstance(v, list):
        return _type_name(v)
    if not v:
        return "an empty list"
    if all(isinstance(r, list) for r in v):
        lens = sorted({len(r) for r in v})
        if len(lens) == 1:
            return f"{len(v)}x{lens[0]}"
        return f"{len(v)} rows of lengths {[len(r) for r in v]}"
    if any(isinstance(r, list) for r in v):
        return "a mix of lists and scalars"
    return f"a flat list of {len(v)}"


def matrix(v: Any, rows: int, cols: int, where: str) -> np.ndarray:
    """Validate a ``rows x cols`` nested list of finite numbers; return float64 array.

    Raises
    ------
    OracleInputError
        ``where: expected 4x3 numbers, got 4x2`` for a wrong shape, or
        ``where[i][j]: expected a number, got ...`` for a bad entry.
    """
    ok = isinstance(v, list) and len(v) == rows and all(isinstance(r, list) and len(r) == cols for r in v)
    if not ok:
        raise OracleInputError(f"{where}: expected {rows}x{cols} numbers, got {_shape_of(v)}")
    out = np.empty((rows, cols), dtype=np.float64)
    for i, r in enumerate(v):
        for j, x in enumerate(r):
            out[i, j] = number(x, f"{where}[{i}][{j}]")
    return out


def to_json(a: Any) -> Any:
    """numpy arrays and scalars to plain lists and floats (exact repr round trip)."""
    if isinstance(a, np.ndarray):
        return a.tolist()
    if isinstance(a, np.generic):
        return a.item()
    if isinstance(a, Mapping):
        return {k: to_json(v) for k, v in a.items()}
    if isinstance(a, (list, tuple)):
        return [to_json(v) for v in a]
    return a


def write_json(obj: Any, stream: TextIO | None = None, indent: int | None = 1) -> None:
    """Write ``obj`` as strict JSON (no NaN/Infinity) followed by a newline.

    Floats are written with Python's shortest round-trip repr, so a reader
    that parses them as float64 gets the computed numbers bit for bit.
    """
    stream = stream or sys.stdout
    stream.write(json.dumps(to_json(obj), indent=indent, allow_nan=False))
    stream.write("\n")


def schema_path(name: str) -> Path:
    """Path of a JSON Schema shipped in ``ductile/schemas`` (e.g. ``element_oracle_input``)."""
    return Path(__file__).with_name("schemas") / f"{name}.json"


# --------------------------------------------------------------------------
# the element oracle
# --------------------------------------------------------------------------

_ELEMENT_KEYS = ("rest", "position", "velocity", "plastic_strain")
_TOP_KEYS = ("material", "elements", "comment")
#: A rest tetrahedron counts as degenerate when |det Dm| is at most this
#: fraction of the product of its three edge lengths from node 1 (the sine
#: of the solid angle at node 1). 1e-13 is a few hundred times the rounding
#: of the determinant itself (~1e-16 relative), so a well-posed element of
#: any size is accepted and only numerically flat ones are refused.
DEGENERATE_RTOL = 1e-13
#: plastic_strain must be symmetric to this relative tolerance.
SYMMETRY_RTOL = 1e-12


def _parse_elements(data: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    elems = require(data, "elements", "input")
    if not isinstance(elems, list):
        raise OracleInputError(f"elements: expected a list of elements, got {_type_name(elems)}")
    m = len(elems)
    rest = np.empty((m, 4, 3))
    pos = np.empty((m, 4, 3))
    vel = np.empty((m, 4, 3))
    eps_p = np.zeros((m, 3, 3))
    for e, item in enumerate(elems):
        w = f"elements[{e}]"
        check_keys(item, _ELEMENT_KEYS, w)
        rest[e] = matrix(require(item, "rest", w), 4, 3, f"{w}.rest")
        pos[e] = matrix(require(item, "position", w), 4, 3, f"{w}.position")
        vel[e] = matrix(require(item, "velocity", w), 4, 3, f"{w}.velocity")
        if item.get("plastic_strain") is not None:
            p = matrix(item["plastic_strain"], 3, 3, f"{w}.plastic_strain")
            if np.abs(p - p.T).max() > SYMMETRY_RTOL * max(1.0, np.abs(p).max()):
                raise OracleInputError(f"{w}.plastic_strain: must be symmetric")
            eps_p[e] = p
    return rest, pos, vel, eps_p


def _check_rest(rest: np.ndarray) -> None:
    from . import element as el

    D = el.edge_matrix(rest)
    det = np.linalg.det(D)
    lengths = np.linalg.norm(D, axis=1).prod(axis=1)
    bad = np.flatnonzero(~(np.abs(det) > DEGENERATE_RTOL * lengths))
    if bad.size:
        e = int(bad[0])
        rel = abs(det[e]) / lengths[e] if lengths[e] > 0 else 0.0
        raise OracleInputError(
            f"elements[{e}].rest: degenerate rest tetrahedron (|det Dm| / product of edge lengths = {rel:.3g}, "
            f"must exceed {DEGENERATE_RTOL:g})")


def _check_finite(m: int, fields: Mapping[str, np.ndarray]) -> None:
    for name, a in fields.items():
        bad = np.flatnonzero(~np.isfinite(np.asarray(a).reshape(m, -1)).all(axis=1))
        if bad.size:
            raise OracleInputError(f"elements[{int(bad[0])}]: {name} overflowed to a non-finite value "
                                   "(input magnitudes too large for float64)")


def element_oracle(data: Any) -> dict[str, Any]:
    """The element oracle: per-element kinematics, stresses and forces.

    Parameters
    ----------
    data : dict
        ``{"material": {...}, "elements": [{"rest": 4x3, "position": 4x3,
        "velocity": 4x3, "plastic_strain": 3x3 (optional)}, ...]}`` (see
        ``docs/oracle-element.md``).

    Returns
    -------
    dict
        ``{"elements": [{"volume", "beta", "F", "strain", "strain_rate",
        "plastic_strain", "elastic_strain", "stress", "stress_tensile",
        "stress_compressive", "forces", "forces_tensile",
        "forces_compressive"}, ...]}``, computed by
        :func:`ductile.physics.evaluate` with viscosity, plasticity and the
        tensile/compressive split on (plastic update first, then the stress
        from ``strain - plastic_strain``).

    Raises
    ------
    OracleInputError
        Bad input, with what and where.
    """
    from . import element as el
    from .material import Material
    from .physics import evaluate

    if not isinstance(data, Mapping):
        raise OracleInputError(f"input: expected a JSON object, got {_type_name(data)}")
    check_keys(data, _TOP_KEYS, "input")
    try:
        material = Material.from_json(require(data, "material", "input"))
    except OracleInputError:
        raise
    except (ValueError, TypeError) as e:
        raise OracleInputError(str(e).splitlines()[0]) from None
    rest, pos, vel, eps_p = _parse_elements(data)
    if len(rest) == 0:
        return {"elements": []}
    _check_rest(rest)
    B, vol = el.shape_gradients(rest)
    beta = el.beta_matrices(rest)
    with np.errstate(all="ignore"):
        # Overflow check before the split: the eigen-decomposition cannot take
        # non-finite stresses, and the message should name the element.
        pre = evaluate(B, vol, pos, vel, material, eps_p, viscosity=True, plasticity=True, split=False)
        nu = el.strain_rate(pre.F, el.deformation_gradient(vel, B))
        _check_finite(len(rest), {"F": pre.F, "strain": pre.strain, "strain_rate": nu,
                                  "plastic_strain": pre.plastic_strain, "stress": pre.stress, "forces": pre.forces})
        es = evaluate(B, vol, pos, vel, material, eps_p, viscosity=True, plasticity=True, split=True)
        if es.strain_rate is not None:  # inviscid materials skip it in evaluate; the oracle reports it anyway
            nu = es.strain_rate
    fields = {
        "volume": vol,
        "beta": beta,
        "F": es.F,
        "strain": es.strain,
        "strain_rate": nu,
        "plastic_strain": es.plastic_strain,
        "elastic_strain": es.elastic_strain,
        "stress": es.stress,
        "stress_tensile": es.stress_tensile,
        "stress_compressive": es.stress_compressive,
        "forces": es.forces,
        "forces_tensile": es.forces_tensile,
        "forces_compressive": es.forces_compressive,
    }
    _check_finite(len(rest), fields)
    return {"elements": [{k: a[e] for k, a in fields.items()} for e in range(len(rest))]}


# --------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------

#: name -> (module, function, help). A function takes the parsed input and
#: returns the output dict; it raises ValueError (e.g. OracleInputError) for
#: bad input.
ORACLES: dict[str, tuple[str, str, str]] = {
    "element": ("ductile.oracle", "element_oracle",
                "per-element F, strain, strain rate, stress, split and nodal forces"),
    "fracture": ("ductile.fracture_oracle", "fracture_oracle",
                 "one fracture event at a node with a given plane (local remeshing, node replication)"),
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
                       help="input JSON file, or - (default) for stdin")
        k.add_argument("--compact", action="store_true", help="write the JSON on one line")
        k.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    prefix = f"ductile oracle {args.oracle}: error:"
    try:
        fn = _load(args.oracle)
        data = read_json(args.file)
        out = fn(data)
        text = json.dumps(to_json(out), indent=None if args.compact else 1, allow_nan=False)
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
