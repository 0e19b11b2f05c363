"""The distribution as users meet it: its name, Python range, license, plain-install needs, ``ductile data``.

The wheel itself (its build log, metadata and files, and the commands run
from it) is checked in ``test_wheel.py``; here the checkout's files and the
editable install.
"""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.specifiers import SpecifierSet

from ductile import __version__
from ductile.cli import main
from plain_install import blocked_modules, blocker_prelude

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())

#: ``pip install`` followed, among its arguments (up to a shell separator), by the bare name
#: ``ductile`` (with or without extras or quotes). On the public index that name is an unrelated
#: project. ``pip install -e . && ductile run`` installs the checkout and runs the command.
BARE_INSTALL = re.compile(r"pip install[^`\n&;|]*[\"' ]ductile(\[|[\"' ]|$)", re.M)


def _user_facing_files() -> list[Path]:
    """Everything that can tell a user how to install: docs, README, guides, and the code's hints."""
    files = [ROOT / n for n in ("README.md", "CONTRIBUTING.md", "CHANGELOG.md") if (ROOT / n).is_file()]
    for top, pattern in (("docs", "*.md"), ("docs", "*.rst"), ("examples", "*.py"), ("ductile", "*.py"),
                         ("verification", "*.py"), ("verification", "*.md")):
        files += sorted((ROOT / top).rglob(pattern))
    return files


def test_the_bare_name_pattern_catches_what_it_should():
    # the pattern is only worth something if it finds the forms a doc or a hint could take
    for bad in ('pip install "ductile[sweep]"', "pip install 'ductile[sweep]'", "pip install ductile",
                "python -m pip install -U ductile[fast]"):
        assert BARE_INSTALL.search(bad), bad
    for good in ('pip install "ductile-fracture[sweep]"', "pip install ductile-fracture",
                 'pip install -e ".[sweep]"', "pip install -e . && ductile run -o run"):
        assert not BARE_INSTALL.search(good), good


def test_no_doc_or_hint_installs_the_bare_name():
    files = _user_facing_files()
    assert len(files) > 20  # docs and code were found
    found = [f"{f.relative_to(ROOT)}:{t[:m.start()].count(chr(10)) + 1}: {m.group(0)}"
             for f in files for t in [f.read_text(encoding="utf-8")] for m in BARE_INSTALL.finditer(t)]
    assert not found, found


def test_the_distribution_name_and_the_hints_that_use_it():
    assert PYPROJECT["project"]["name"] == "ductile-fracture"
    assert PYPROJECT["project"]["scripts"] == {"ductile": "ductile.cli:main"}  # the command keeps its name
    for f in ("README.md", "docs/sweeps.md", "ductile/cli/sweep.py", "ductile/backends/__init__.py"):
        assert "ductile-fracture[" in (ROOT / f).read_text(), f


def test_the_numba_hint_names_the_distribution(monkeypatch):
    from ductile.backends import check_backend
    from ductile.backends import registry
    from ductile.errors import InputError

    # as without numba: the numba backend never registered and importing its module fails
    monkeypatch.delitem(registry._REGISTRY, "numba", raising=False)
    monkeypatch.setitem(sys.modules, "ductile.backends.numba_driver", None)
    monkeypatch.setitem(sys.modules, "ductile.backends.numba_backend", None)
    with pytest.raises(InputError, match=r'pip install "ductile-fracture\[fast\]"'):
        check_backend("numba")


def test_requires_python_is_the_range_ci_tests():
    # CI (.ci/run) tests the machine's python3, 3.11; scene and sweep files are read with the
    # standard library's tomllib (3.11+). The declared range starts there, and ruff and mypy
    # check the code for that same version.
    supported = SpecifierSet(PYPROJECT["project"]["requires-python"])
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in supported
    assert "3.10" not in supported and "3.11" in supported
    assert PYPROJECT["tool"]["ruff"]["target-version"] == "py311"
    assert PYPROJECT["tool"]["mypy"]["python_version"] == "3.11"
    assert not any("tomli" in d for d in PYPROJECT["project"]["dependencies"])


def test_license_is_spdx_with_its_file():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and "the ductile developers" in text
    # PEP 639's string form and license-files need setuptools 77
    (req,) = [r for r in PYPROJECT["build-system"]["requires"] if r.startswith("setuptools")]
    assert "77.0" in SpecifierSet(req.removeprefix("setuptools")) and "76.9" not in SpecifierSet(
        req.removeprefix("setuptools"))


def _plain(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", blocker_prelude(blocked_modules()) + code], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_the_blocker_blocks_the_extras_and_keeps_the_core():
    r = _plain("import sympy, numpy, gmsh, tqdm\ntry:\n    import pytest\nexcept ModuleNotFoundError:\n"
               "    print('blocked')\n")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "blocked"
    assert {"pytest", "hypothesis", "dask", "distributed", "numba"} <= set(blocked_modules())


def test_quick_cases_import_and_derive_with_the_core_dependencies_only():
    # the runner's import path (every case module registers), then the symbolic derivation of
    # the manufactured-solution cases, the part that needs sympy; the full quick run from the
    # wheel under the same blocker is in test_wheel.py
    r = _plain("from ductile_verification import select\n"
               "from ductile_verification.cases.mms import manufactured\n"
               "import numpy as np\n"
               "cases = select(quick=True)\n"
               "u, v, b = manufactured()\n"
               "print(len(cases), np.abs(b(np.full((1, 3), 0.5), 0.1)).max())\n")
    assert r.returncode == 0, r.stderr[-3000:]
    n, b_max = r.stdout.split()
    assert int(n) >= 20
    assert float(b_max) > 0  # the body force at the cube's centre is not zero (u'' != 0 there)


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("kind, folder, member", [("golden", "verification/golden", "element_uniaxial.json"),
                                                  ("sweeps", "verification/sweeps", "mesh_convergence.toml"),
                                                  ("meshes", "meshes", "bar.msh"),
                                                  ("validation", "verification/validation", "torsion.toml")])
def test_data_prints_the_folder_of_one_kind(kind, folder, member):
    code, out, err = _cli("data", kind)
    assert code == 0, err
    # the editable install of the checkout: the repository's own folders
    assert Path(out.strip()) == (ROOT / folder).resolve() and out.count("\n") == 1
    assert (Path(out.strip()) / member).is_file()


def test_data_says_what_this_installation_does_not_hold(monkeypatch):
    # an installation without the suite's package (a library-only install): every kind is missing
    import importlib.util

    from ductile.cli import data

    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    assert data.data_path("validation") is None
    assert data._missing("validation") == (f"not in this installation (ductile {__version__} ships no "
                                           "ductile_verification.validation)")


def test_data_lists_every_kind():
    code, out, _ = _cli("data")
    assert code == 0
    lines = out.splitlines()
    assert [ln.split()[0] for ln in lines] == ["golden", "sweeps", "validation", "meshes"]
    assert str((ROOT / "verification" / "golden").resolve()) in lines[0]
    assert str((ROOT / "verification" / "validation").resolve()) in lines[2]


def test_citation_file_matches_the_package_and_names_the_two_papers():
    # validated against the CFF 1.2.0 schema with cffconvert when written; here what can drift:
    # the version, the license, and the references to the papers the method implements
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert {"authors", "message", "title"} <= set(cff)
    assert cff["version"] == __version__ == PYPROJECT["project"]["version"]
    assert cff["license"] == PYPROJECT["project"]["license"]
    refs = {(r["title"], r["year"], r["start"], r["end"]) for r in cff["references"]}
    assert refs == {("Graphical modeling and animation of brittle fracture", 1999, 137, 146),
                    ("Graphical modeling and animation of ductile fracture", 2002, 291, 294)}
    ductile_paper = next(r for r in cff["references"] if r["year"] == 2002)
    assert (ductile_paper["journal"], ductile_paper["volume"], ductile_paper["issue"]) == (
        "ACM Transactions on Graphics", 21, 3)
    assert [a["family-names"] for a in ductile_paper["authors"]] == ["O'Brien", "Bargteil", "Hodgins"]
