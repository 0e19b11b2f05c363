"""The oracles and their schemas agree: a strict validator for the schema subset, used by every
oracle on its input; every golden document validates; bad documents give one-line errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ductile.errors import OracleInputError
from ductile.oracle._schema import check_schema, load_schema, validate
from ductile.oracle.cohesive import cohesive_oracle
from ductile.oracle.element import element_oracle
from ductile.oracle.fracture import fracture_oracle
from ductile.oracle.separation import separation_oracle
from ductile_verification.golden.generate import HERE

SCHEMAS = sorted((Path(__file__).resolve().parent.parent / "ductile" / "schemas").glob("*.json"))
ORACLES = {"element": element_oracle, "fracture": fracture_oracle, "separation": separation_oracle,
           "cohesive": cohesive_oracle}
TET = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
GOOD = {
    "element": {"material": {"lambda": 1.0, "mu": 1.0}, "comment": "c",
                "elements": [{"rest": TET, "position": TET, "velocity": [[0, 0, 0]] * 4}]},
    "fracture": {"points": TET, "positions": TET, "velocities": [[0, 0, 0]] * 4, "tets": [[0, 1, 2, 3]],
                 "node": 0, "normal": [1, -0.6, -0.7], "snap": 0.05, "min_quality": 0.0},
    "separation": {"points": TET, "positions": TET, "tets": [[0, 1, 2, 3]],
                   "material": {"lambda": 1.0, "mu": 1.0, "name": "m", "sources": {}}},
    "cohesive": {"law": {"sigma_c": 1e5, "fracture_energy": 100.0, "shear_factor": 0.7, "penalty": 10.0,
                         "young": 5e6, "size": 0.02},
                 "pairs": [{"first": {"rest": TET[:3], "position": TET[:3]},
                            "second": [{"rest": [TET[0], TET[2], TET[1]], "position": [TET[0], TET[2], TET[1]],
                                        "kappa": [0, 0, 0]}]}]},
}


def _refused(v, schema):
    try:
        validate(v, schema)
    except OracleInputError as e:
        return str(e)
    return None


@pytest.mark.parametrize("path", SCHEMAS, ids=lambda p: p.stem)
def test_shipped_schemas_use_only_what_the_validator_implements(path):
    check_schema(json.loads(path.read_text()), path.stem)


def test_validator_keywords_each_refuse():
    s = {"type": "object", "required": ["a"], "additionalProperties": False,
         "properties": {"a": {"type": "array", "minItems": 2, "maxItems": 3,
                              "items": {"type": "integer", "minimum": 0, "exclusiveMaximum": 10}},
                        "b": {"enum": [-1, 0, 1]}, "c": {"type": ["number", "null"], "exclusiveMinimum": 0},
                        "d": {"oneOf": [{"type": "string"}, {"type": "null"}]}, "e": {"type": "boolean"}}}
    assert _refused({"a": [1, 2.0], "b": 0, "c": None, "d": None, "e": True}, s) is None
    cases = {
        "a: expected 2 to 3 entries, got 1": {"a": [1]},
        "a[1]: expected an integer, got a number (2.5)": {"a": [1, 2.5]},
        "a[0]: must be >= 0, got -1": {"a": [-1, 1]},
        "a[0]: must be < 10, got 10": {"a": [10, 1]},
        "a[0]: expected an integer, got a boolean (true)": {"a": [True, 1]},
        "input: missing key 'a'": {},
        "input: unknown key 'z'": {"a": [1, 2], "z": 1},
        "b: expected one of [-1, 0, 1], got 2": {"a": [1, 2], "b": 2},
        "c: must be > 0, got 0": {"a": [1, 2], "c": 0},
        "d: expected a string, got a number (3)": {"a": [1, 2], "d": 3},
        "e: expected a boolean, got null": {"a": [1, 2], "e": None},
    }
    for msg, doc in cases.items():
        got = _refused(doc, s)
        assert got is not None and got.startswith(msg), (msg, got)
    with pytest.raises(ValueError, match="unsupported schema keyword 'pattern'"):
        check_schema({"type": "string", "pattern": "x"})


@pytest.mark.parametrize("path", sorted(p for p in HERE.glob("*.json") if not p.name.startswith("trace")),
                         ids=lambda p: p.stem)
def test_every_golden_document_validates_against_both_schemas(path):
    d = json.loads(path.read_text())
    validate(d["input"], load_schema(f"{d['oracle']}_oracle_input"))
    validate(d["expected"], load_schema(f"{d['oracle']}_oracle_output"), "output")


#: (oracle, path into the document, bad value, message): what each schema forbids and the hand-written
#: checks once let through, plus the values that gave tracebacks
BAD = [
    ("element", ["comment"], 5, "comment: expected a string, got a number (5)"),
    ("element", ["material", "name"], 3, "material.name: expected a string, got a number (3)"),
    ("element", ["material", "sources"], "paper", 'material.sources: expected an object, got a string ("paper")'),
    ("separation", ["material", "name"], 3, "material.name: expected a string"),
    ("separation", ["positions"], None, "positions: expected 4x3 numbers, got null"),
    ("separation", ["tets", 0, 3], 1e30, "tets[0][3]: node index 1e+30 is outside [0, 4)"),
    ("separation", ["plastic_strain"], None, "plastic_strain: expected one 3x3 matrix per element"),
    ("fracture", ["snap"], None, "snap: expected a number, got null"),
    ("fracture", ["positions"], None, "positions: expected 4x3 numbers, got null"),
    ("fracture", ["velocities"], None, "velocities: expected 4x3 numbers, got null"),
    ("fracture", ["min_quality"], None, "min_quality: expected a number, got null"),
    ("fracture", ["tets", 0, 3], 1e30, "tets[0][3]: node index 1e+30 is outside [0, 4)"),
    ("fracture", ["node"], 1e30, "node: index 1e+30 is outside [0, 4)"),
    ("fracture", ["node"], True, "node: expected an integer index, got a boolean (true)"),
]


def _with(doc, path, value):
    d = json.loads(json.dumps(doc))
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return d


@pytest.mark.parametrize("oracle, path, value, msg", BAD, ids=lambda x: str(x)[:30])
def test_what_the_schema_forbids_is_refused_in_one_line(oracle, path, value, msg):
    doc = _with(GOOD[oracle], path, value)
    with pytest.raises(OracleInputError) as e:
        ORACLES[oracle](doc)
    assert str(e.value).startswith(msg), str(e.value)
    # the schema forbids it too, except an index out of range (a fact about the document, not its form)
    assert (_refused(doc, load_schema(f"{oracle}_oracle_input")) is None) == ("outside" in msg)


@pytest.mark.parametrize("oracle", list(GOOD))
def test_oracle_refuses_every_type_mutation_the_schema_refuses(oracle):
    """Each top-level and material key set to a value of every JSON type: the oracle accepts exactly
    when the schema does (semantic checks may refuse more, never less)."""
    schema = load_schema(f"{oracle}_oracle_input")
    base = GOOD[oracle]
    paths = [[k] for k in schema["properties"]]
    for sub in ("material", "law"):
        if sub in schema["properties"]:
            paths += [[sub, k] for k in schema["properties"][sub]["properties"]]
    checked = 0
    for path in paths:
        for value in (None, "x", 3, 0.5, True, [], {}, [[0, 0, 0]] * 4):
            doc = _with(base, path, value) if path[0] in base or len(path) == 1 else None
            if doc is None:
                continue
            schema_says = _refused(doc, schema)
            try:
                ORACLES[oracle](doc)
                oracle_says = None
            except OracleInputError as e:
                oracle_says = str(e)
            if schema_says is not None:
                assert oracle_says is not None, (path, value, schema_says)
            checked += 1
    assert checked >= 40


@pytest.mark.parametrize("oracle, text, msg", [
    ("element", '{"material": {"lambda": 1, "mu": 1, "mu": 2}, "elements": []}', "duplicate key 'mu'"),
    ("fracture", '{"points": [], "node": 0, "node": 1}', "duplicate key 'node'"),
    ("separation", '{"points": [[0,0,0]], "points": [[1,1,1]]}', "duplicate key 'points'"),
    ("element", '{"material": {"lambda": 1, "mu": 1}, "elements": [{"rest": ' + "[" * 3000 + "]" * 3000
     + "}]}", "nested too deeply"),
    ("element", '{"material": {"lambda": 1, "mu": 1}, "elements": [{"rest": ' + "[" * 50 + "]" * 50
     + ', "position": [], "velocity": []}]}', "elements[0].rest: expected 4x3 numbers"),
    ("fracture", json.dumps({**GOOD["fracture"], "tets": [[0, 1, 2, 1e30]]}), "node index 1e+30 is outside"),
])
def test_cli_one_line_no_traceback(oracle, text, msg):
    r = subprocess.run([sys.executable, "-m", "ductile", "oracle", oracle, "-"], input=text,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and msg in lines[0], lines
