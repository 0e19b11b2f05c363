"""JSON helpers shared by every oracle, so that every oracle reads, checks
and writes JSON the same way.

Input is parsed strictly (``NaN`` and ``Infinity`` are not numbers); a bad
value raises :class:`ductile.errors.OracleInputError` with a one-line
message that says what is wrong and where (``elements[3].rest: expected 4x3
numbers, got 4x2``). Output floats are written with Python's shortest
round-trip repr, so a reader that parses them as float64 gets the computed
numbers bit for bit.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, TextIO

import numpy as np

from ..errors import OracleInputError

__all__ = ["parse_json", "read_json", "require", "type_name", "check_keys", "number", "matrix", "index_matrix",
           "to_json", "write_json", "schema_path", "is_golden", "golden_input", "GOLDEN_KEYS"]

#: the keys of a golden file (``verification/golden/*.json``): ``input`` is an oracle input,
#: ``expected`` its output; no oracle input or output has a key ``oracle``
GOLDEN_ORACLES = ("element", "separation", "fracture", "cohesive")
GOLDEN_KEYS = ("oracle", "description", "produced_by", "tolerance", "input", "expected")


def _reject_constant(name: str) -> float:
    raise OracleInputError(f"{name} is not a JSON number")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise OracleInputError(f"duplicate key '{k}' in one object (which one counts would be a guess)")
        out[k] = v
    return out


def parse_json(text: str, where: str = "input") -> Any:
    """Parse JSON text strictly.

    ``NaN``/``Infinity`` are not numbers, a key repeated in one object is
    refused (the standard leaves open which one counts), and nesting too deep
    for the parser is a one-line error, not a recursion traceback.

    Raises
    ------
    OracleInputError
        ``input: invalid JSON at line L column C: ...``.
    """
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as e:
        raise OracleInputError(f"{where}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except OracleInputError as e:
        raise OracleInputError(f"{where}: invalid JSON: {e}") from None
    except RecursionError:
        raise OracleInputError(f"{where}: invalid JSON: arrays or objects nested too deeply") from None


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


def type_name(v: Any) -> str:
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
    if isinstance(v, (int, float)):
        t = repr(v)
        return f"a number ({t if len(t) <= 20 else t[:17] + '...'})"
    return type(v).__name__


def require(obj: Any, key: str, where: str) -> Any:
    """``obj[key]``, with an error naming ``where`` if ``obj`` is no object or lacks ``key``."""
    if not isinstance(obj, Mapping):
        raise OracleInputError(f"{where}: expected an object, got {type_name(obj)}")
    if key not in obj:
        raise OracleInputError(f"{where}: missing key '{key}'")
    return obj[key]


def check_keys(obj: Any, allowed: Iterable[str], where: str) -> None:
    """Fail on keys of ``obj`` outside ``allowed`` (typos must not pass silently)."""
    if not isinstance(obj, Mapping):
        raise OracleInputError(f"{where}: expected an object, got {type_name(obj)}")
    allowed = list(allowed)
    extra = [k for k in obj if k not in allowed]
    if extra:
        raise OracleInputError(f"{where}: unknown key '{extra[0]}' (allowed: {', '.join(allowed)})")


def number(v: Any, where: str) -> float:
    """A finite JSON number as float (booleans, strings, null, NaN are errors)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise OracleInputError(f"{where}: expected a number, got {type_name(v)}")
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
        return type_name(v)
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


def point_rows(data: Mapping[str, Any], key: str, n: int | None = None) -> np.ndarray:
    """``data[key]`` as an ``n x 3`` table of finite numbers (``n`` = its length when not given, >= 1).

    Raises
    ------
    OracleInputError
        ``key: expected n x 3 numbers (n >= 1), got ...`` or as :func:`matrix`.
    """
    v = data[key]
    if n is None:
        if not (isinstance(v, list) and v and all(isinstance(r, list) and len(r) == 3 for r in v)):
            raise OracleInputError(f"{key}: expected n x 3 numbers (n >= 1), got {_shape_of(v)}")
        n = len(v)
    return matrix(v, n, 3, key)


def index_matrix(v: Any, cols: int, n: int, where: str) -> np.ndarray:
    """Validate an ``m x cols`` nested list of node indices in ``[0, n)``; return an int64 array.

    Integers may be written as ``3`` or ``3.0`` (JSON Schema's ``integer``); a
    huge value such as ``1e30`` is reported as out of range, not converted.
    """
    if not (isinstance(v, list) and v and all(isinstance(r, list) and len(r) == cols for r in v)):
        raise OracleInputError(f"{where}: expected m x {cols} integers (m >= 1), got {_shape_of(v)}")
    out = np.empty((len(v), cols), dtype=np.int64)
    for i, r in enumerate(v):
        for j, x in enumerate(r):
            w = f"{where}[{i}][{j}]"
            f = number(x, w)
            if not f.is_integer():
                raise OracleInputError(f"{w}: expected an integer, got {x!r}")
            if not 0 <= f < n:
                raise OracleInputError(f"{w}: node index {x!r} is outside [0, {n})")
            out[i, j] = int(f)
    return out


def is_golden(doc: Any) -> bool:
    """Whether ``doc`` is a golden file (an object with ``oracle`` and ``input``) rather than an oracle document."""
    return isinstance(doc, Mapping) and "oracle" in doc and "input" in doc


def golden_input(doc: Any, oracle: str, where: str = "input") -> Any:
    """The oracle input of ``doc``: its ``input`` when it is a golden file of ``oracle``, else ``doc`` itself.

    Raises
    ------
    OracleInputError
        A golden file of another oracle (``where: a golden file of the trace oracle, not of element``)
        or with keys outside :data:`GOLDEN_KEYS`.
    """
    if not is_golden(doc):
        return doc
    check_keys(doc, GOLDEN_KEYS, where)
    if doc["oracle"] != oracle:
        hint = f" (run 'ductile oracle {doc['oracle']}' on it)" if doc["oracle"] in GOLDEN_ORACLES else ""
        raise OracleInputError(f"{where}: a golden file of the {doc['oracle']!r} oracle, not of {oracle!r}{hint}")
    return doc["input"]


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
    return Path(__file__).parent.parent / "schemas" / f"{name}.json"


