"""The oracles read the golden files as they ship: ``ductile oracle element|separation|fracture
GOLDEN`` computes from the file's ``input``, and ``ductile oracle compare GOLDEN ACTUAL`` compares
with its ``expected`` under its ``tolerance``."""

import json
from pathlib import Path

import pytest

from ductile.cli import main
from ductile.oracle.compare import compare_documents
from ductile_verification.golden.generate import HERE

GOLDEN = sorted(p for p in HERE.glob("*.json") if not p.name.startswith("trace_"))


def _run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize("path", GOLDEN, ids=lambda p: p.stem)
def test_oracle_reads_a_golden_file_and_compare_takes_it_as_expected(path, capsys, tmp_path):
    d = json.loads(path.read_text())
    rc, out, err = _run(capsys, "oracle", d["oracle"], str(path))
    assert rc == 0, err
    got = json.loads(out)
    # the oracle's own output for its own golden input: the committed numbers to the file's tolerance
    # (they agree bit for bit unless a kernel changed; the tolerance is what the contract promises)
    assert compare_documents(d["oracle"], d["expected"], got, d["tolerance"])[0] == []
    actual = tmp_path / "actual.json"
    actual.write_text(out)
    rc, out, err = _run(capsys, "oracle", "compare", str(path), str(actual))
    assert rc == 0 and "agree" in out, out + err


def test_golden_file_of_another_oracle_is_refused(capsys):
    rc, out, err = _run(capsys, "oracle", "element", str(HERE / "fracture_one_tet_two_cuts.json"))
    assert rc == 2 and out == ""
    assert "a golden file of the 'fracture' oracle, not of 'element' (run 'ductile oracle fracture'" in err
    rc, _, err = _run(capsys, "oracle", "fracture", str(HERE / "trace_thesis_cube.json"))
    assert rc == 2 and "a golden file of the 'trace' oracle, not of 'fracture'" in err
    assert len(err.strip().splitlines()) == 1


def test_golden_wrapper_with_an_unknown_key_is_refused(capsys, tmp_path):
    d = json.loads((HERE / "element_uniaxial.json").read_text())
    d["inputs"] = d["input"]
    p = tmp_path / "g.json"
    p.write_text(json.dumps(d))
    rc, _, err = _run(capsys, "oracle", "element", str(p))
    assert rc == 2 and "unknown key 'inputs'" in err, err


def test_golden_file_on_stdin(capsys, monkeypatch):
    import io

    text = Path(HERE / "element_uniaxial.json").read_text()
    monkeypatch.setattr("sys.stdin", io.StringIO(text))
    rc, out, err = _run(capsys, "oracle", "element", "-")
    assert rc == 0, err
    assert json.loads(out)["elements"][0]["strain"][0][0] == 1.25   # 1.5^2 - 1, exact in binary
