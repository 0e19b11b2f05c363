"""Sphinx configuration of the ductile documentation.

Build (warnings are errors, as in CI)::

    python -m pip install -e ".[docs]"
    python -m sphinx -W -b html docs docs/_build/html

The pages are the Markdown files of this folder (MyST), the API reference is
autodoc over the package's numpydoc docstrings (napoleon), and the examples
gallery runs every script of ``examples/`` during the build, each writing its
figure into ``docs/_gallery/`` (git-ignored), which ``gallery.md`` shows.
With ``DUCTILE_GALLERY_DIR`` set the figures are copied from that folder
instead of being made again (the test suite runs the examples once and
builds the docs from their figures).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from ductile import __version__  # noqa: E402

project = "ductile"
author = "the ductile authors"
copyright = "the ductile authors"  # noqa: A001
version = release = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.doctest",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_gallery", "README.md"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
# method.md writes display equations inside paragraphs ("... ([OH99] p. 2):\n$$ ... $$"): parse them as display math
myst_dmath_double_inline = True
myst_heading_anchors = 4
# Warnings left out, each for its reason:
# - myst.xref_missing: the pages link to files of the repository outside docs/ (schemas,
#   golden files, the report), plain links on the built site, not documents;
# - ref.python: a docstring type such as ``path`` or ``MeshError`` names several objects
#   of the package (Scene.path, Sphere.path, ...); the reference is left unlinked;
# - misc.highlighting_failure: the output sketches of the oracle pages are JSON with
#   placeholders (``3x3``, ``...``), shown as plain text.
suppress_warnings = ["myst.xref_missing", "ref.python", "misc.highlighting_failure"]

# Each module documents what it defines (a package's re-exports are documented where
# they are defined, once), the members of its __all__ and its other public names.
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True  # "Attributes" sections as fields: autodoc documents the attributes themselves
nitpicky = False

# Every documented example imports what it uses, as a reader would type it.
doctest_global_setup = ""

html_theme = "furo" if __import__("importlib").util.find_spec("furo") else "alabaster"
html_title = f"ductile {release}"
html_static_path: list[str] = []

#: The examples of the gallery, in the order the page shows them.
EXAMPLES = ("convergence_energy", "report_figure", "oracle_roundtrip", "sweep_mesh")


def _gallery(app) -> None:
    """Make (or copy) each example's figure into ``docs/_gallery/<name>.png``."""
    if app.builder.format != "html":  # the doctest builder needs no figures, and reads no image:
        # gallery.md's missing figures (a clean checkout) must not warn there
        app.config.suppress_warnings = [*app.config.suppress_warnings, "image.not_readable"]
        return
    out = HERE / "_gallery"
    out.mkdir(exist_ok=True)
    given = os.environ.get("DUCTILE_GALLERY_DIR")
    for name in EXAMPLES:
        png = f"{name}.png"
        if given:
            src = Path(given) / png
            if not src.is_file():
                raise RuntimeError(f"DUCTILE_GALLERY_DIR={given}: {png} is missing; run examples/{name}.py there")
            shutil.copyfile(src, out / png)
            continue
        work = out / f"{name}.work"
        r = subprocess.run([sys.executable, str(ROOT / "examples" / f"{name}.py"), str(work)], cwd=ROOT,
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"examples/{name}.py failed (exit {r.returncode}): {r.stderr.strip()[-2000:]}")
        shutil.copyfile(work / png, out / png)
        shutil.rmtree(work, ignore_errors=True)


def setup(app):
    app.connect("builder-inited", _gallery)
    return {"parallel_read_safe": True}
