"""The package's shape: an import graph without cycles, the command line
confined to ``ductile/cli``, one exception hierarchy, and a verification
reference layer that knows nothing of the library it checks.

The graph is read from the source (every ``import``, including the lazy
ones inside functions), so a cycle hidden behind a function-level import is
found too.
"""

from __future__ import annotations

import ast
from pathlib import Path

from ductile_verification.studies.import_graph import argparse_outside_cli, cycles, layers, module_graph, modules

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "ductile"


def _modules() -> dict[str, Path]:
    return modules(PKG)


def test_import_graph_has_no_cycles():
    graph = module_graph(PKG)
    assert len(graph) > 40  # every module of the package was read (52 source files)
    found = cycles(graph)
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_imports_by_name_are_edges():
    # the command line imports its command modules by name (importlib): expected edges cli -> cli.run
    # and cli.oracle -> the oracle modules its table names
    graph = module_graph(PKG)
    assert {"ductile.cli.run", "ductile.cli.verify", "ductile.cli.bench"} <= graph["ductile.cli"]
    assert "ductile.oracle.separation" in graph["ductile.cli.oracle"]


def test_cycle_finder_finds_a_cycle():
    # the finder itself, on graphs whose answer is known: one cycle of three, one self-contained chain
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    assert layers({"a": {"b"}, "b": {"c"}, "c": set()}) == {"a": 2, "b": 1, "c": 0}


def test_argparse_only_in_the_command_line_package():
    offenders = argparse_outside_cli(PKG)
    assert not offenders, offenders


def test_every_exception_class_lives_in_errors():
    offenders = []
    for name, path in _modules().items():
        if name == "ductile.errors":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                bases = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases}
                if any(b.endswith(("Error", "Exception", "Warning")) for b in bases):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
    assert not offenders, offenders


def test_errors_form_one_hierarchy():
    import ductile.errors as E

    for name in E.__all__:
        cls = getattr(E, name)
        if issubclass(cls, Warning):
            continue
        assert issubclass(cls, E.DuctileError), name
    assert not issubclass(E.TopologyError, AssertionError)  # not silenced by python -O


def test_verification_references_import_nothing_of_ductile():
    refs = ROOT / "verification" / "references"
    files = sorted(refs.rglob("*.py"))
    assert files, "verification/references/ is empty"
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            for n in names:
                assert n.split(".")[0] not in ("ductile", "ductile_verification", "verification"), f"{f}: {n}"
