"""The documentation: the examples gallery runs and its numbers hold; the Sphinx site builds with
warnings as errors, shows every example's figure and renders the method's equations; the examples
the site documents pass as doctests.

Each example runs once (into a folder of this module) and the docs are built from those figures
(``DUCTILE_GALLERY_DIR``), so the suite runs each script once. Tolerances, declared before any
number is measured, with their reasons:

* convergence_energy: the fitted log-log slope of the energy error is 2 +- 0.5 (linear elements:
  the energy of the interpolant is off by O(h^2); four unstructured gmsh meshes scatter a fitted
  slope by a few tenths), and the error falls from each mesh to the next finer one;
* report_figure: the balance column equals its recomputation from the other columns to 1e-12 of
  the largest energy term (the same sums, rounding only), stays within 5 % of that term
  (tests/test_examples.py, same ledger), and the event log and summary.json count the same splits;
* oracle_roundtrip: the independent implementation agrees with the oracle within the documented
  rule on every field (ratio <= 1), and the Green-strain slip is caught in strain, stress and
  forces (ratio > 1) but not in volume, F and strain rate, which it does not touch;
* sweep_mesh: every case ok, the kinetic energy left falls with h, fitted slope 4 +- 1 (the
  asymptotic rate is 4, twice the frequency's 2; on meshes 3 to 6 elements across the 0.1 m side
  the higher-order terms move a three-point fit by up to about 1).
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ("convergence_energy", "report_figure", "oracle_roundtrip", "sweep_mesh")


@pytest.fixture(scope="module")
def gallery_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("gallery")


@lru_cache(maxsize=None)
def _run(name: str, folder: str) -> dict:
    """Import ``examples/NAME.py`` and run its ``main`` into ``folder`` (once per test session)."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main(folder)


def _png_ok(path: Path) -> None:
    import matplotlib.image as mpimg

    a = mpimg.imread(path)
    assert a.shape[0] >= 200 and a.shape[1] >= 300, a.shape


def test_example_convergence_energy(gallery_dir):
    r = _run("convergence_energy", str(gallery_dir))
    errors = r["errors"]
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert abs(r["slope"] - 2.0) <= 0.5, r
    _png_ok(gallery_dir / "convergence_energy.png")


def test_example_report_figure(gallery_dir):
    r = _run("report_figure", str(gallery_dir))
    assert r["balance_recomputed_diff"] <= 1e-12, r
    assert r["balance_max"] <= 0.05, r
    assert r["splits_in_log"] == r["splits_in_summary"] >= 1, r
    assert 0.0 < r["first_fracture_time"] < 0.025, r
    _png_ok(gallery_dir / "report_figure.png")


def test_example_oracle_roundtrip(gallery_dir):
    r = _run("oracle_roundtrip", str(gallery_dir))
    assert all(v <= 1.0 for v in r["correct"].values()), r["correct"]
    slip = r["green_strain_slip"]
    assert all(slip[k] > 1.0 for k in ("strain", "stress", "forces")), slip
    assert all(slip[k] <= 1.0 for k in ("volume", "F", "strain_rate")), slip
    _png_ok(gallery_dir / "oracle_roundtrip.png")


def test_example_sweep_mesh(gallery_dir):
    r = _run("sweep_mesh", str(gallery_dir))
    rows = sorted(r["rows"], key=lambda row: -row["mesh.box.h"])
    assert [row["status"] for row in rows] == ["ok"] * 3
    k = [row["energies.final.kinetic"] for row in rows]
    assert all(a > b for a, b in zip(k, k[1:])), k
    assert abs(r["slope"] - 4.0) <= 1.0, r["slope"]
    _png_ok(gallery_dir / "sweep_mesh.png")


@pytest.fixture(scope="module")
def doctrees(tmp_path_factory) -> Path:
    """The parsed pages, shared by the html and the doctest build (as Sphinx's own Makefile shares
    them): the doctest build reads the pages the html build parsed, with every module autodoc
    imported, instead of parsing them again. Either build alone parses them itself."""
    return tmp_path_factory.mktemp("doctrees")


def _sphinx(builder: str, out: Path, doctrees: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    pytest.importorskip("sphinx", reason="the docs extra (sphinx, myst-parser) is not installed")
    pytest.importorskip("myst_parser", reason="the docs extra (sphinx, myst-parser) is not installed")
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", builder,
                           "-d", str(doctrees), "docs", str(out)], cwd=ROOT, capture_output=True, text=True,
                          timeout=1800, env={**os.environ, **(env or {})})


def test_docs_build_without_warnings_and_show_every_example(gallery_dir, doctrees, tmp_path):
    for name in EXAMPLES:  # the figures the build shows (each example runs once per session)
        _run(name, str(gallery_dir))
    out = tmp_path / "html"
    r = _sphinx("html", out, doctrees, {"DUCTILE_GALLERY_DIR": str(gallery_dir)})
    assert r.returncode == 0, r.stderr[-6000:]  # -W: any Sphinx warning fails the build
    page = (out / "gallery.html").read_text()
    for name in EXAMPLES:
        assert f'src="_images/{name}.png"' in page, name
        assert (out / "_images" / f"{name}.png").read_bytes() == (gallery_dir / f"{name}.png").read_bytes()
    # the method's display equations: one MathJax block per $$ ... $$ of docs/method.md
    src = (ROOT / "docs" / "method.md").read_text()
    display = len(re.findall(r"\$\$(.+?)\$\$", src, flags=re.S))
    html = (out / "method.html").read_text()
    assert display > 20
    assert html.count('<div class="math notranslate nohighlight">') == display
    assert "$$" not in re.sub(r"<script.*?</script>", "", html, flags=re.S)
    api = (out / "api.html").read_text()
    for obj in ("ductile.scene.build_simulation", "ductile.simulation.Simulation", "ductile.sweep.plot.plot_table",
                "ductile.output.render.render_surface", "ductile.oracle.compare.compare_documents"):
        assert f'id="{obj}"' in api, obj


def test_documented_examples_pass_as_doctests(doctrees, tmp_path):
    r = _sphinx("doctest", tmp_path / "doctest", doctrees)
    report = (tmp_path / "doctest" / "output.txt").read_text() if (tmp_path / "doctest" / "output.txt").exists() else ""
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:] + report[-4000:]
    m = re.search(r"^\s*(\d+) tests\s*$", report, flags=re.M)
    assert m and int(m.group(1)) >= 3, report[-2000:]
    assert re.search(r"^\s*0 failures in tests\s*$", report, flags=re.M), report[-2000:]
