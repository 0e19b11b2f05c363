"""A strict validator for the subset of JSON Schema (2020-12) that the oracle schemas use.

Every oracle checks its parsed input against its own schema in
``ductile/schemas/`` with :func:`validate` before it computes anything, so the
schema and the implementation cannot disagree about what is accepted: a
document the oracle accepts is valid under its schema.

Supported keywords (the only ones in the shipped schemas; any other keyword
is refused by :func:`check_schema`, so a schema cannot silently use one the
validator ignores):

==========================  ==================================================
keyword                     meaning
==========================  ==================================================
``type``                    a name or a list of names: ``object``, ``array``,
                            ``string``, ``number``, ``integer`` (a number whose
                            fractional part is zero, as in JSON Schema),
                            ``boolean``, ``null``; booleans are not numbers
``required``                keys that must be present
``properties``              sub-schemas of keys
``additionalProperties``    only ``false`` (unknown keys are errors)
``items``                   one sub-schema for every entry of an array
``minItems``, ``maxItems``  bounds on the length of an array
``minimum``, ``maximum``    inclusive bounds on a number
``exclusiveMinimum``,       exclusive bounds on a number
``exclusiveMaximum``
``enum``                    the value is one of a list
``oneOf``                   exactly one sub-schema matches
``description``, ``title``,  annotations, ignored
``$schema``, ``$id``,
``$comment``, ``default``
==========================  ==================================================

Errors are :class:`ductile.errors.OracleInputError` with the JSON path of the
first violation, in the style of the hand-written checks
(``elements[2].rest[1]: expected 3 entries, got 2``).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import Any, Mapping

from ..errors import OracleInputError, SchemaError
from ._json import schema_path, type_name

__all__ = ["validate", "check_schema", "load_schema", "SUPPORTED"]

SUPPORTED = frozenset({"type", "required", "properties", "additionalProperties", "items", "minItems", "maxItems",
                       "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "enum", "oneOf",
                       "description", "title", "$schema", "$id", "$comment", "default"})
_TYPES = ("object", "array", "string", "number", "integer", "boolean", "null")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _same(v: Any, e: Any) -> bool:
    """JSON equality for ``enum``: ``true`` is not ``1`` (Python's ``True == 1`` is not JSON's)."""
    return isinstance(v, bool) == isinstance(e, bool) and v == e


def _has_type(v: Any, t: str) -> bool:
    if t == "object":
        return isinstance(v, Mapping)
    if t == "array":
        return isinstance(v, list)
    if t == "string":
        return isinstance(v, str)
    if t == "boolean":
        return isinstance(v, bool)
    if t == "null":
        return v is None
    if t == "number":
        return _is_number(v)
    if t == "integer":
        return _is_number(v) and (isinstance(v, int) or (math.isfinite(v) and float(v).is_integer()))
    raise SchemaError(f"unknown schema type {t!r}")


def check_schema(schema: Any, where: str = "schema") -> None:
    """Refuse a schema that uses a keyword or type this validator does not implement."""
    if not isinstance(schema, Mapping):
        raise SchemaError(f"{where}: a schema must be an object")
    extra = sorted(set(schema) - SUPPORTED)
    if extra:
        raise SchemaError(f"{where}: unsupported schema keyword '{extra[0]}'")
    types = schema.get("type", [])
    for t in [types] if isinstance(types, str) else types:
        if t not in _TYPES:
            raise SchemaError(f"{where}: unknown type {t!r}")
    if schema.get("additionalProperties", False) is not False:
        raise SchemaError(f"{where}: only 'additionalProperties: false' is supported")
    for k, sub in schema.get("properties", {}).items():
        check_schema(sub, f"{where}.properties.{k}")
    if "items" in schema:
        check_schema(schema["items"], f"{where}.items")
    for i, sub in enumerate(schema.get("oneOf", [])):
        check_schema(sub, f"{where}.oneOf[{i}]")


@lru_cache(maxsize=None)
def _load(name: str) -> str:
    return schema_path(name).read_text(encoding="utf-8")


def load_schema(name: str) -> dict[str, Any]:
    """The shipped schema ``ductile/schemas/<name>.json``, checked by :func:`check_schema`."""
    schema = json.loads(_load(name))
    check_schema(schema, name)
    return schema


def _type_error(v: Any, types: list[str], where: str) -> OracleInputError:
    names = {"object": "an object", "array": "a list", "string": "a string", "number": "a number",
             "integer": "an integer", "boolean": "a boolean", "null": "null"}
    want = " or ".join(names[t] for t in types)
    return OracleInputError(f"{where}: expected {want}, got {type_name(v)}")


def _check_number(v: float, schema: Mapping[str, Any], where: str) -> None:
    try:
        f = float(v)
    except OverflowError:
        raise OracleInputError(f"{where}: number {v:.6g} is too large for float64") from None
    if not math.isfinite(f):
        raise OracleInputError(f"{where}: expected a finite number, got {v}")
    if "minimum" in schema and not v >= schema["minimum"]:
        raise OracleInputError(f"{where}: must be >= {schema['minimum']}, got {v}")
    if "maximum" in schema and not v <= schema["maximum"]:
        raise OracleInputError(f"{where}: must be <= {schema['maximum']}, got {v}")
    if "exclusiveMinimum" in schema and not v > schema["exclusiveMinimum"]:
        raise OracleInputError(f"{where}: must be > {schema['exclusiveMinimum']}, got {v}")
    if "exclusiveMaximum" in schema and not v < schema["exclusiveMaximum"]:
        raise OracleInputError(f"{where}: must be < {schema['exclusiveMaximum']}, got {v}")


def _check_object(v: Mapping[str, Any], schema: Mapping[str, Any], where: str) -> None:
    props = schema.get("properties", {})
    for k in schema.get("required", []):
        if k not in v:
            raise OracleInputError(f"{where}: missing key '{k}'")
    if schema.get("additionalProperties", True) is False:
        extra = [k for k in v if k not in props]
        if extra:
            raise OracleInputError(f"{where}: unknown key '{extra[0]}' (allowed: {', '.join(props)})")
    for k, sub in props.items():
        if k in v:
            validate(v[k], sub, k if where == "input" else f"{where}.{k}")


def _check_array(v: list, schema: Mapping[str, Any], where: str) -> None:
    lo, hi = schema.get("minItems", 0), schema.get("maxItems", math.inf)
    if not lo <= len(v) <= hi:
        want = f"{lo}" if lo == hi else (f"at least {lo}" if hi == math.inf else f"{lo} to {hi}")
        raise OracleInputError(f"{where}: expected {want} entries, got {len(v)}")
    sub = schema.get("items")
    if sub is not None and not _table_ok(v, sub):
        for i, x in enumerate(v):
            validate(x, sub, f"{where}[{i}]")


_SCALAR_KEYS = frozenset({"type", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "description"})
_ROW_KEYS = frozenset({"type", "minItems", "maxItems", "items", "description"})


def _table_ok(v: list, sub: Mapping[str, Any]) -> bool:
    """Fast path for long arrays of numbers or of fixed-size (nested) rows of numbers (node tables,
    connectivity, triangles): True when every entry certainly satisfies ``sub``; False sends the array
    to the entry-by-entry check, which finds and names the first violation. Same verdict, without a
    Python call per number."""
    import itertools

    import numpy as np

    if len(v) < 64:
        return False
    level, leaf = v, sub
    while isinstance(leaf, Mapping) and leaf.get("type") == "array":       # a row of fixed length
        k = leaf.get("minItems")
        if k is None or leaf.get("maxItems") != k or not set(leaf) <= _ROW_KEYS or \
                set(map(type, level)) != {list} or set(map(len, level)) != {k}:
            return False
        level, leaf = list(itertools.chain.from_iterable(level)), leaf.get("items", {})
    if not isinstance(leaf, Mapping) or not set(map(type, level)) <= {int, float}:  # bool is its own type
        return False
    if set(leaf) <= {"enum", "description"} and all(type(e) in (int, float) for e in leaf.get("enum", [None])):
        return bool(np.isin(np.asarray(level, dtype=np.float64), leaf["enum"]).all())
    if leaf.get("type") not in ("number", "integer") or not set(leaf) <= _SCALAR_KEYS:
        return False
    try:
        a = np.asarray(level, dtype=np.float64)
    except OverflowError:
        return False
    ok = bool(np.isfinite(a).all())
    if leaf["type"] == "integer":
        ok = ok and bool((a == np.round(a)).all())
    for key, op in (("minimum", np.greater_equal), ("maximum", np.less_equal),
                    ("exclusiveMinimum", np.greater), ("exclusiveMaximum", np.less)):
        if key in leaf:
            ok = ok and bool(op(a, leaf[key]).all())
    return ok


def validate(value: Any, schema: Mapping[str, Any], where: str = "input") -> None:
    """Raise :class:`OracleInputError` at the first place where ``value`` violates ``schema``.

    Parameters
    ----------
    value
        A parsed JSON document (dicts, lists, str, int, float, bool, None).
    schema : dict
        A schema using only the keywords of :data:`SUPPORTED`.
    where : str
        JSON path of ``value`` for the message (``input`` for the document;
        top-level keys are then named without a prefix).
    """
    if "oneOf" in schema:
        errors = []
        for sub in schema["oneOf"]:
            try:
                validate(value, sub, where)
            except OracleInputError as e:
                errors.append(str(e))
        if len(errors) != len(schema["oneOf"]) - 1:
            raise OracleInputError(errors[0] if errors else f"{where}: matches more than one alternative")
    types = schema.get("type")
    if types is not None:
        types = [types] if isinstance(types, str) else list(types)
        if not any(_has_type(value, t) for t in types):
            raise _type_error(value, types, where)
    if "enum" in schema and not any(_same(value, e) for e in schema["enum"]):
        raise OracleInputError(f"{where}: expected one of {json.dumps(schema['enum'])}, got {json.dumps(value)}")
    if _is_number(value):
        _check_number(value, schema, where)
    elif isinstance(value, Mapping):
        _check_object(value, schema, where)
    elif isinstance(value, list):
        _check_array(value, schema, where)
