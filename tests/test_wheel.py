"""The built wheel works outside the checkout.

A green run inside the repository can hide a file the wheel leaves out
(meshes, golden files, schemas, scenes, a subpackage): here the wheel is
built from ``pyproject.toml``, installed into a fresh folder with
``pip --target`` and run from an empty working directory. The interpreter
runs with ``-S`` (no ``.pth`` processing), so an editable install of the
checkout cannot lend a missing module; ``PYTHONPATH`` holds the wheel's
folder and, after it, the environment's site-packages for the
dependencies. The wheel is built once, with ``pip wheel -v``, so that the
build's own warnings (a deprecated ``pyproject.toml`` form, a file the
build refuses) are read from its log.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

from plain_install import blocked_modules, blocker_prelude

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    base = tmp_path_factory.mktemp("wheel")
    dist, target, cwd = base / "dist", base / "site", base / "cwd"
    cwd.mkdir()
    # PYTHONDONTWRITEBYTECODE (set in some shells) only makes setuptools say it skips byte-compiling
    build_env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w", str(dist), str(ROOT)],
                       capture_output=True, text=True, timeout=600, env=build_env)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = dist.glob("ductile_fracture-*.whl")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                        str(wheel)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    site = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    env["PYTHONPATH"] = os.pathsep.join([str(target), *site])
    return {"wheel": wheel, "target": target, "cwd": cwd, "env": env, "build_log": r.stdout + r.stderr}


def _run(installed: dict, *args: str, stdin: str | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-S", *args], cwd=installed["cwd"], env=installed["env"], input=stdin,
                          capture_output=True, text=True, timeout=timeout)


def test_wheel_holds_one_library_and_its_data(installed):
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    # Exactly the library and its verification suite: no generic top-level name.
    assert tops == {"ductile", "ductile_verification"}
    for needed in ("ductile_verification/meshes/bar.msh", "ductile_verification/meshes/cube_coarse.msh",
                   "ductile_verification/golden/element_uniaxial.json", "ductile/schemas/element_oracle_input.json",
                   "ductile/scenes/bar_break.toml", "ductile/scenes/notched_bar.geo"):
        assert needed in names, needed


# pip's own notes about the index locations configured on this machine are not the build's
PIP_INDEX_NOTE = re.compile(r"WARNING: Location '[^']*' is ignored")


def test_the_build_gives_no_warning(installed):
    # setuptools announces deprecations (e.g. the `project.license` table form, unsupported after
    # 2027-02-18) as SetuptoolsDeprecationWarning and other problems as "warning:" lines
    lines = [ln for ln in installed["build_log"].splitlines()
             if re.search(r"warn|deprecat", ln, re.I) and not PIP_INDEX_NOTE.search(ln)]
    assert not lines, lines[:10]


def test_wheel_metadata_license_and_name(installed):
    z = zipfile.ZipFile(installed["wheel"])
    names = z.namelist()
    (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    fields = [ln for ln in z.read(meta).decode().splitlines() if ": " in ln]
    assert "Name: ductile-fracture" in fields
    assert "License-Expression: MIT" in fields and "License-File: LICENSE" in fields
    requires_python = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    assert f"Requires-Python: {requires_python}" in fields
    (lic,) = [n for n in names if n.endswith(".dist-info/licenses/LICENSE")]
    assert z.read(lic).decode() == (ROOT / "LICENSE").read_text()


def test_installed_version_is_the_package_version(installed):
    r = _run(installed, "-c", "import importlib.metadata as m, ductile; "
                              "print(m.version('ductile-fracture'), ductile.__version__)")
    assert r.returncode == 0, r.stderr
    installed_version, package_version = r.stdout.split()
    assert installed_version == package_version


def test_data_command_points_into_the_wheel(installed):
    for kind, member in (("golden", "element_uniaxial.json"), ("sweeps", "mesh_convergence.toml"),
                         ("meshes", "bar.msh"), ("validation", "torsion.toml")):
        r = _run(installed, "-m", "ductile", "data", kind)
        assert r.returncode == 0, r.stderr
        folder = Path(r.stdout.strip())
        assert folder == installed["target"] / "ductile_verification" / kind, folder
        assert (folder / member).is_file(), member


def test_every_package_of_the_source_is_in_the_wheel(installed):
    # Every folder with an __init__.py under ductile/ and verification/ is a
    # package the explicit list in pyproject.toml must name.
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for top, name in (("ductile", "ductile"), ("verification", "ductile_verification")):
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top).parts
            found.add(".".join((name, *rel)))
    assert found <= listed, sorted(found - listed)
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    for pkg in found:
        assert pkg.replace(".", "/") + "/__init__.py" in names, pkg


def test_installed_package_is_the_wheel_not_the_checkout(installed):
    r = _run(installed, "-c", "import ductile, ductile_verification as v; print(ductile.__file__); print(v.__file__)")
    assert r.returncode == 0, r.stderr
    for line in r.stdout.split():
        assert Path(line).is_relative_to(installed["target"]), line


def test_run_default_scene_from_wheel(installed):
    r = _run(installed, "-m", "ductile", "run", "bar_pull", "-o", "run", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((installed["cwd"] / "run" / "summary.json").read_text())
    assert summary["status"] == "ok"


def test_both_oracles_from_wheel(installed):
    golden = installed["target"] / "ductile_verification" / "golden"
    for kind, name in (("element", "element_uniaxial.json"), ("fracture", "fracture_one_tet_two_cuts.json")):
        case = json.loads((golden / name).read_text())
        r = _run(installed, "-m", "ductile", "oracle", kind, "-", stdin=json.dumps(case["input"]))
        assert r.returncode == 0, r.stderr[-2000:]
        assert json.loads(r.stdout)  # a JSON document came back


def test_oracle_reads_a_shipped_golden_file_as_it_is(installed):
    # ductile oracle element "$(ductile data golden)/element_uniaxial.json", as the README shows it
    folder = _run(installed, "-m", "ductile", "data", "golden").stdout.strip()
    r = _run(installed, "-m", "ductile", "oracle", "element", f"{folder}/element_uniaxial.json")
    assert r.returncode == 0, r.stderr[-2000:]
    expected = json.loads((Path(folder) / "element_uniaxial.json").read_text())["expected"]
    assert len(json.loads(r.stdout)["elements"]) == len(expected["elements"])


def _verify_plain(installed: dict, *args: str) -> subprocess.CompletedProcess:
    """``ductile verify ARGS`` as from ``pip install ductile-fracture`` alone: no extra (pytest,
    dask, numba, ...) importable."""
    code = blocker_prelude(blocked_modules()) + "from ductile.cli import main\nsys.exit(main(sys.argv[1:]))\n"
    return _run(installed, "-c", code, "verify", *args)


def test_verify_runs_a_case_from_the_wheel(installed):
    # the runner, a case on a shipped mesh, its result file and summary, from the plain wheel; that
    # every quick case imports and derives with the core dependencies is test_distribution's
    # test_quick_cases_import_and_derive_with_the_core_dependencies_only, that they all pass is
    # test_verification_quick (the whole quick run from the wheel is the slow test below)
    r = _verify_plain(installed, "--only", "internal_forces_momentum", "--no-progress", "--out", "v")
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    assert "1/1 cases passed" in r.stdout, r.stdout
    result = json.loads((installed["cwd"] / "v" / "results" / "internal_forces_momentum.json").read_text())
    assert result["passed"] and [k["name"] for k in result["checks"]] == ["net_force", "net_torque"], result


@pytest.mark.slow  # the quick suite again (minutes); its parts are covered in CI, see the test above
def test_verify_quick_from_wheel(installed):
    r = _verify_plain(installed, "--quick")
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    assert "cases passed" in r.stdout
