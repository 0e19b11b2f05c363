"""The rules of the run pictures that can be measured on the PNG and on the colour choice.

Bounds declared before anything is measured, with their reasons:

* **Crop.** The picture is cropped to what is drawn plus a 6 px pad: every
  side's white margin is at most 8 px (the pad plus anti-aliased edges that
  read as white). The uncropped picture of a
  1 x 0.2 x 0.1 m bar had a third of its rows and columns white on each
  axis (56 % of the area outside the drawing).
* **Aspect.** The box of a 1 x 0.2 x 0.1 m bar is drawn wide: the picture is
  at least twice as wide as high (a 3D box seen at 22 degrees of elevation
  along -y, orthographic, is about 1 : 0.35 for this bar).
* **Tick labels.** No two visible tick labels of the 3D axes overlap (their
  rendered extents, as matplotlib lays them out).
* **Noise floor.** A field of 1e-8 Pa (round-off at rest) under a floor of
  1e-2 Pa is drawn in the colour of zero only: a single face colour before
  shading, so at most as many distinct colours as shading levels of a
  box's faces.
* **Fragments.** The two largest fragments differ by at least 0.3 in RGB
  (Euclidean in [0, 1]^3; two shades of tab20's blue differ by 0.44 in
  lightness but share the hue, tab10's blue and orange differ by 1.1), and
  every pair of touching fragments gets two different colours.
"""

from __future__ import annotations

import numpy as np
import pytest

from ductile.meshing import box
from ductile.output.render import (PALETTE, _declutter, fragment_colors, render_surface, stress_noise_floor,
                                   surface_triangles)

mpimg = pytest.importorskip("matplotlib.image")

MARGIN_PX = 8


@pytest.fixture(scope="module")
def bar():
    m = box((1.0, 0.2, 0.1), h=0.05)
    return np.asarray(m.points, dtype=np.float64), np.asarray(m.tets, dtype=np.int64)


def _white_margins(png) -> tuple[int, int, int, int]:
    a = mpimg.imread(png)[..., :3]
    ink = (a < 250 / 255).any(axis=-1)
    rows, cols = np.nonzero(ink.any(axis=1))[0], np.nonzero(ink.any(axis=0))[0]
    return rows[0], ink.shape[0] - 1 - rows[-1], cols[0], ink.shape[1] - 1 - cols[-1]


def test_picture_is_cropped_and_wide(bar, tmp_path):
    x, tets = bar
    p = render_surface(x, tets, tmp_path / "a.png", scalar=x[tets].mean(axis=1)[:, 0] * 1e5,
                       scalar_label="stress [Pa]", title="bar")
    assert max(_white_margins(p)) <= MARGIN_PX, _white_margins(p)
    h, w = mpimg.imread(p).shape[:2]
    assert w >= 2 * h, (w, h)


def test_no_tick_labels_overlap(bar):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ductile.output.render import _view

    x, tets = bar
    fig = plt.figure(figsize=(8, 6), dpi=130)
    ax = fig.add_subplot(projection="3d")
    _view(ax, x.min(axis=0), x.max(axis=0))
    _declutter(fig, ax)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    boxes = []
    for a in (ax.xaxis, ax.yaxis, ax.zaxis):  # the labels drawn: ticks inside the axis' limits
        lo, hi = sorted(a.get_view_interval())
        boxes += [t.label1.get_window_extent(r) for t in a.get_major_ticks()
                  if t.label1.get_visible() and t.label1.get_text() and lo - 1e-9 <= t.get_loc() <= hi + 1e-9]
    plt.close(fig)
    assert len(boxes) >= 6  # every axis keeps labels
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (i, j, boxes[i], boxes[j])


def test_noise_below_the_floor_is_drawn_as_zero(bar, tmp_path):
    x, tets = bar
    rng = np.random.default_rng(1)
    noise = 1e-8 * rng.random(len(tets))
    quiet = render_surface(x, tets, tmp_path / "q.png", scalar=noise, scalar_label="s [Pa]", noise_floor=1e-2)
    loud = render_surface(x, tets, tmp_path / "l.png", scalar=noise, scalar_label="s [Pa]")
    # the body's own pixels: crop to the middle of the bar's front face and count distinct colours
    def colours(png):
        a = (mpimg.imread(png)[..., :3] * 255).round().astype(int)
        h, w = a.shape[:2]
        patch = a[int(0.25 * h):int(0.45 * h), int(0.3 * w):int(0.6 * w)].reshape(-1, 3)
        return len({tuple(c) for c in patch})
    assert colours(quiet) < colours(loud) / 4, (colours(quiet), colours(loud))


def test_noise_floor_is_the_stress_of_the_stated_strain():
    # 1e-9 times the P-wave modulus lam + 2 mu
    assert stress_noise_floor(1.0e9, 2.0e9) == pytest.approx(5.0)


def _split_bar(x, tets, cuts):
    """The bar cut into slabs at the given x: each slab's elements get their own copy of its nodes."""
    xc = x[tets].mean(axis=1)[:, 0]
    labels = np.searchsorted(np.asarray(cuts), xc)
    nodes, new_tets = [], np.empty_like(tets)
    off = 0
    for f in range(len(cuts) + 1):
        sel = labels == f
        used, inv = np.unique(tets[sel], return_inverse=True)
        nodes.append(x[used])
        new_tets[sel] = inv.reshape(-1, 4) + off
        off += len(used)
    return np.vstack(nodes), new_tets, labels


def test_fragment_colours_distinct_for_neighbours_and_the_largest(bar):
    x, tets = bar
    cuts = np.linspace(0.07, 0.93, 12)  # 13 slabs: more than the palette, so colours must repeat
    xs, ts, labels = _split_bar(x, tets, cuts)
    colours, order = fragment_colors(xs, ts, labels)
    assert np.linalg.norm(colours[order[0]] - colours[order[1]]) >= 0.3
    slab = np.array([np.searchsorted(cuts, xs[ts[labels == f]].mean(axis=(0, 1))[0]) for f in range(len(colours))])
    for f in range(len(colours)):  # slab k touches slabs k - 1 and k + 1
        for g in range(len(colours)):
            if abs(slab[f] - slab[g]) == 1:
                assert not np.allclose(colours[f], colours[g]), (f, g)
    assert len({tuple(c) for c in colours[order[:len(PALETTE)]]}) == len(PALETTE)


def test_fragment_picture_has_a_legend_colour_per_largest_fragment(bar, tmp_path):
    x, tets = bar
    xs, ts, labels = _split_bar(x, tets, [0.5])
    p = render_surface(xs, ts, tmp_path / "f.png", fragments=labels, title="two pieces")
    a = (mpimg.imread(p)[..., :3] * 255).round().astype(int)
    flat = {tuple(c) for c in a.reshape(-1, 3)}
    # the legend's patches carry the unshaded palette colours of both pieces
    for c in PALETTE[:2]:
        rgb = tuple(int(c[i:i + 2], 16) for i in (1, 3, 5))
        assert any(max(abs(u - v) for u, v in zip(rgb, q)) <= 2 for q in flat), c
    assert max(_white_margins(p)) <= MARGIN_PX


def test_surface_triangles_cover_the_box_area(bar):
    # the boundary of a 1 x 0.2 x 0.1 box has area 2 (0.02 + 0.1 + 0.2) = 0.64 m^2
    x, tets = bar
    tri, _ = surface_triangles(tets)
    P = x[tri]
    area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum()
    assert area == pytest.approx(0.64, rel=1e-12)


def test_every_sweep_column_has_a_unit():
    # every column a sweep table can have: override keys of the parameter tables, the mesh and
    # material keys of a scene, the derived results and the table's own columns
    from ductile.params import TABLES
    from ductile.sweep.plot import axis_label, column_unit
    from ductile.sweep.spec import DERIVED

    keys = [f"{t}.{f}" for t, cls in TABLES.items() for f in cls.__dataclass_fields__]
    keys += ["mesh.box.h", "mesh.box.size", "mesh.cylinder.radius", "mesh.sphere.h", "mesh.geo.h"]
    keys += [f"material.{k}" for k in ("lambda", "mu", "young", "poisson", "phi", "psi", "density", "toughness",
                                       "fracture_stress", "elastic_limit", "plastic_limit")]
    keys += list(DERIVED) + ["case", "case_wall_time", "steps", "dt", "energies.final.kinetic",
                             "energies.initial.elastic", "fracture.crack.area", "fracture.min_quality"]
    missing = [k for k in keys if column_unit(k) is None]
    assert not missing, missing
    # the documented units (docs/scenes.md, docs/sweeps.md)
    expected = {"mesh.box.h": "m", "material.young": "Pa", "material.density": "kg/m^3", "time.dt": "s",
                "obstacle.stiffness": "Pa/m", "energies.final.kinetic": "J", "crack_area": "m^2",
                "first_fracture_time": "s", "steps": "-", "fracture.crack.area": "m^2", "physics.gravity": "m/s^2"}
    assert {k: column_unit(k) for k in expected} == expected
    assert axis_label("mesh.box.h") == "mesh.box.h [m]"


def test_view_holds_a_sphere_above_the_body(bar, tmp_path):
    # a sphere of radius 0.05 m centred 0.4 m above a 0.1 m high bar: the view's z range grows from
    # 0.1 m to 0.55 m (equal aspect), so the picture grows taller by far more than 1.5x
    x, tets = bar
    plain = render_surface(x, tets, tmp_path / "p.png")
    ball = render_surface(x, tets, tmp_path / "s.png", spheres=[(np.array([0.5, 0.1, 0.5]), 0.05)])
    hp, hs = mpimg.imread(plain).shape[0], mpimg.imread(ball).shape[0]
    assert hs > 1.5 * hp, (hp, hs)


def test_energy_plot_is_cropped(tmp_path):
    from ductile.output.render import plot_energy
    from ductile.simulation import ENERGY_TERMS

    t = np.linspace(0.0, 1.0, 50)
    hist = {k: np.zeros_like(t) for k in ENERGY_TERMS}
    hist.update(t=t, kinetic=np.sin(t), elastic=np.cos(t), external_work=t)
    p = plot_energy(hist, tmp_path / "e.png", title="energy")
    assert max(_white_margins(p)) <= MARGIN_PX, _white_margins(p)
