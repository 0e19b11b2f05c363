"""A box mesh size that leaves fewer than two elements across the box is warned about, with its numbers."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest

from ductile import meshing
from ductile.errors import CoarseMeshWarning


def test_millimetres_typed_as_metres_are_warned_about():
    # the 1 x 0.2 x 0.1 m bar with h = 20 (meant: 20 mm): 0.1 / 20 = 0.005 element sizes across z
    with pytest.warns(CoarseMeshWarning) as w:
        meshing.box((1.0, 0.2, 0.1), 20.0)
    (msg,) = [str(x.message) for x in w if x.category is CoarseMeshWarning]
    assert msg == ("box mesh size h = 20 m exceeds the smallest box dimension 0.1 m (z): 0.005 element sizes "
                   "across it; lengths are in metres: give h <= 0.05 m for at least two elements across")


def test_one_element_size_across_is_warned_about():
    # 0.1 m / 0.1 m = 1 element size across z: not above the dimension, still fewer than two
    with pytest.warns(CoarseMeshWarning) as w:
        meshing.box((1.0, 0.2, 0.1), 0.1)
    (msg,) = [str(x.message) for x in w if x.category is CoarseMeshWarning]
    assert msg.startswith("box mesh size h = 0.1 m gives 1 element size across the smallest box dimension 0.1 m (z)")


@pytest.mark.parametrize("size, h", [((1.0, 0.2, 0.1), 0.05), ((0.3, 0.3, 0.3), 0.15)])
def test_two_element_sizes_across_are_quiet(size, h):
    # exactly two element sizes across the smallest dimension: the bound itself is accepted
    with warnings.catch_warnings():
        warnings.simplefilter("error", CoarseMeshWarning)
        m = meshing.box(size, h)
    assert m.n_elements > 0


def test_the_run_command_says_it(tmp_path):
    scene = tmp_path / "mm.toml"
    scene.write_text('[mesh]\nbox = { size = [1.0, 0.2, 0.2], h = 20 }\n[material]\npreset = "demo_brittle"\n'
                     '[time]\nduration = 0.01\nframes = 1\n')
    r = subprocess.run([sys.executable, "-m", "ductile", "run", str(scene), "-o", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert ("ductile run: warning: box mesh size h = 20 m exceeds the smallest box dimension 0.2 m (y): "
            "0.01 element sizes across it") in r.stderr
