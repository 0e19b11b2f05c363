"""Pictures with matplotlib (Agg): the energy plot and shaded surface views.

* :func:`plot_energy` - kinetic, elastic, dissipated, external work (and
  the fracture kinetic-energy change and the bookkeeping balance);
* :func:`render_surface` - the boundary triangles of the current
  configuration, Lambert-shaded, coloured by a per-element scalar (or by
  fragment when ``fragments`` is given).

The surface pictures are meant for a report as they are: equal aspect (one
metre is as long on every axis), the picture cropped to what is drawn, a
few ticks per axis in proportion to its length (a 0.1 m side of a 1 m bar
gets its two end values, so tick labels do not run into each other), the
colour bar or the fragment legend below the view, clear of the axis labels.
Scalar values whose magnitude is below a stated noise floor are drawn as
zero (:func:`stress_noise_floor`: the run pictures use the stress of a
strain of 1e-9), and the floor is printed under the colour bar. Fragments
get a qualitative palette (:func:`fragment_colors`): the largest ones each
their own colour, touching fragments never the same one.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["NOISE_STRAIN", "PALETTE", "fragment_colors", "plot_energy", "render_surface", "stress_noise_floor",
           "surface_triangles"]

#: Strain whose stress is the noise floor of the run pictures: an element at rest carries a
#: round-off strain of ~1e-16 (F^T F - I at F = I), whose stress (~1e-8 Pa for the built-in
#: materials) would otherwise fill the colour map; 1e-9 is seven orders above that and far below any
#: strain a colour map can tell apart from zero in a loaded run (a 256-level map resolves 1/256 of its maximum).
NOISE_STRAIN = 1e-9

#: White border [px] left around what a surface picture draws.
PAD_PX = 6

#: Qualitative palette of the fragment pictures: matplotlib's tab10 without its grey (grey is the
#: ground plane's colour). Neighbours in the list differ in hue (blue, orange, green, red, ...).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")



def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_energy(history: Mapping[str, np.ndarray], path: str | os.PathLike, title: str = "") -> Path:
    """Plot the energy terms over time.

    Parameters
    ----------
    history : dict of arrays
        ``t`` and the terms of :data:`ductile.simulation.ENERGY_TERMS`.
    path : path
        PNG file to write.
    """
    plt = _plt()
    t = np.asarray(history["t"])
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    dissipated = history["viscous_dissipation"] + history["plastic_dissipation"] + history["damping_dissipation"]
    work = history["external_work"] + history["contact_work"] + history["constraint_work"]
    curves = [("kinetic", history["kinetic"]), ("elastic", history["elastic"]), ("dissipated", dissipated),
              ("external work (loads, contact, constraints)", work)]
    if np.any(history["fracture_kinetic_change"] != 0):
        curves.append(("fracture kinetic change", history["fracture_kinetic_change"]))
    curves.append(("balance (should stay ~0)", history["balance"]))
    for label, y in curves:
        ax.plot(t, y, label=label, lw=1.4 if "balance" not in label else 0.9,
                ls="-" if "balance" not in label else "--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title(title or "energy")
    ax.grid(alpha=0.3)
    # the legend under the plot, not over the curves
    legend = ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    path = Path(path)
    _save_cropped(fig, path, [legend])
    plt.close(fig)
    return path


def surface_triangles(tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boundary triangles ``(k, 3)`` (outward) and the element each belongs to ``(k,)``."""
    from ..mesh import LOCAL_FACES, face_adjacency

    adj = face_adjacency(tets)
    e, k = np.nonzero(adj < 0)
    return np.asarray(tets)[e[:, None], LOCAL_FACES[k]], e


def stress_noise_floor(lam: float, mu: float) -> float:
    """The stress below which a run picture shows zero: the stress of a strain of :data:`NOISE_STRAIN`.

    Parameters
    ----------
    lam, mu : float
        Lame constants [Pa]; the floor is ``NOISE_STRAIN * (lam + 2 mu)`` (the P-wave modulus, the
        largest stiffness of the material) [Pa].

    Examples
    --------
    >>> from ductile.output.render import stress_noise_floor
    >>> stress_noise_floor(0.0, 5e8)
    1.0
    """
    return NOISE_STRAIN * (float(lam) + 2.0 * float(mu))


def _fragment_neighbours(x: np.ndarray, tets: np.ndarray, labels: np.ndarray) -> set[tuple[int, int]]:
    """Pairs of fragments (a < b) that touch: a surface node of each within one mean edge length."""
    from scipy.spatial import cKDTree

    tri, owner = surface_triangles(tets)
    nodes = np.unique(tri)
    node_label = np.empty(len(x), dtype=np.int64)
    node_label[np.asarray(tets).ravel()] = np.repeat(labels, 4)  # fragments share no node
    edges = x[tri[:, [1, 2, 0]]] - x[tri]
    r = float(np.linalg.norm(edges, axis=2).mean())
    pairs = cKDTree(x[nodes]).query_pairs(r, output_type="ndarray")
    a, b = node_label[nodes[pairs[:, 0]]], node_label[nodes[pairs[:, 1]]]
    keep = a != b
    return {(int(min(i, j)), int(max(i, j))) for i, j in zip(a[keep], b[keep])}


def fragment_colors(x: np.ndarray, tets: np.ndarray, fragments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A colour per fragment from :data:`PALETTE`, and the fragments ordered by world volume.

    The ``len(PALETTE)`` largest fragments get one colour each (the largest
    the first colour, blue, the next orange, ...); each smaller one the first
    colour that no fragment touching it has (touching: a surface node of
    each within one mean surface edge length), so that neighbours always
    differ while the palette lasts.

    Parameters
    ----------
    x : (n, 3) array
        World positions.
    tets : (m, 4) int array
    fragments : (m,) int array
        Fragment label per element, ``0 .. count - 1``.

    Returns
    -------
    colors : (count, 3) array
        RGB in [0, 1] per fragment label.
    order : (count,) int array
        Fragment labels by decreasing world volume.
    """
    import matplotlib.colors as mcolors

    labels = np.asarray(fragments, dtype=np.int64)
    count = int(labels.max()) + 1 if len(labels) else 0
    P = np.asarray(x, dtype=np.float64)[np.asarray(tets)]
    vol = np.abs(np.linalg.det(P[:, 1:] - P[:, :1])) / 6.0
    volume = np.bincount(labels, weights=vol, minlength=count)
    order = np.argsort(-volume, kind="stable")
    palette = np.array([mcolors.to_rgb(c) for c in PALETTE])
    neighbours: dict[int, set[int]] = {i: set() for i in range(count)}
    for a, b in _fragment_neighbours(np.asarray(x, dtype=np.float64), np.asarray(tets), labels):
        neighbours[a].add(b)
        neighbours[b].add(a)
    colour = np.full(count, -1, dtype=np.int64)
    for rank, f in enumerate(order):
        if rank < len(palette):
            colour[f] = rank
            continue
        taken = {int(colour[g]) for g in neighbours[int(f)] if colour[g] >= 0}
        free = [c for c in range(len(palette)) if c not in taken]
        colour[f] = free[0] if free else rank % len(palette)
    return palette[colour], order


def _ticks(ax, ext: np.ndarray) -> None:
    """Ticks in proportion to each axis' length: 2 on a side under a quarter of the longest, up to 6."""
    from matplotlib.ticker import MaxNLocator

    for axis, e in zip((ax.xaxis, ax.yaxis, ax.zaxis), ext):
        nbins = int(np.clip(round(5 * e / ext.max()), 1, 5))
        axis.set_major_locator(MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10], min_n_ticks=2))
        axis.set_tick_params(labelsize=8, pad=1)
    ax.set_xlabel("x [m]", labelpad=8)
    ax.set_ylabel("y [m]", labelpad=8)
    ax.set_zlabel("z [m]", labelpad=8)
    if hasattr(ax.zaxis, "set_ticks_position"):  # matplotlib >= 3.8: z on the left edge, clear of y's end
        ax.zaxis.set_ticks_position("lower")
        ax.zaxis.set_label_position("lower")


def _view(ax, lo: np.ndarray, hi: np.ndarray) -> None:
    """Equal-aspect limits around ``lo .. hi`` and a view that shows the longest side across."""
    ext = np.maximum(hi - lo, 0.05 * float((hi - lo).max()) + 1e-12)  # keep thin bodies visible
    mid = (lo + hi) / 2
    for setlim, m, e in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, ext):
        setlim(m - e / 2, m + e / 2)
    ax.set_box_aspect(tuple(ext))
    ax.set_proj_type("ortho")
    # look from -y (x across) unless y is the longer horizontal side (then from +x, y across)
    ax.view_init(elev=25, azim=-62 if ext[0] >= ext[1] else -28)
    _ticks(ax, ext)


def _ink(rgb: np.ndarray) -> tuple[int, int, int, int] | None:
    """Rows ``r0 .. r1`` and columns ``c0 .. c1`` (inclusive) holding the image's non-white pixels (0-1 RGB)."""
    ink: np.ndarray = np.asarray(rgb)[..., :3].min(axis=-1) < 250 / 255
    rows, cols = np.nonzero(np.max(ink, axis=1))[0], np.nonzero(np.max(ink, axis=0))[0]
    if not len(rows):
        return None
    return int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])


def _content_box(fig) -> tuple[float, float, float, float]:
    """Figure-fraction extents ``(x0, y0, x1, y1)`` of the pixels that are not white, as drawn now."""
    fig.canvas.draw()
    a = np.asarray(fig.canvas.buffer_rgba(), dtype=np.float64) / 255.0
    box = _ink(a)
    if box is None:
        return 0.0, 0.0, 1.0, 1.0
    (r0, r1, c0, c1), (H, W) = box, a.shape[:2]
    return c0 / W, 1 - (r1 + 1) / H, (c1 + 1) / W, 1 - r0 / H


def _declutter(fig, ax) -> None:
    """Drop the tick labels that would touch one drawn before them (x's, then y's, then z's).

    Where two axes of a 3D box meet, the last label of one and the first of
    the next can land on the same spot: the one of the axis with more labels
    goes (its axis keeps its other ticks, and the axis label says what it
    measures). A tick label under an axis label (``x [m]``) goes too.
    """
    from matplotlib.ticker import FixedLocator

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    # an axis label is rotated along its axis: its upright box's corners are empty, so it counts at 85 %
    kept: list = [a.label.get_window_extent(renderer).expanded(0.85, 0.85) for a in (ax.xaxis, ax.yaxis, ax.zaxis)]
    for axis in sorted((ax.xaxis, ax.yaxis, ax.zaxis), key=lambda a: len(a.get_major_locator()())):
        lo, hi = sorted(axis.get_view_interval())
        values, drop = [], False
        for tick in axis.get_major_ticks():
            v, label = tick.get_loc(), tick.label1
            if not lo - 1e-9 * (hi - lo) <= v <= hi + 1e-9 * (hi - lo):
                continue
            if not label.get_text():
                values.append(v)
                continue
            bb = label.get_window_extent(renderer).padded(2.0)  # [px]
            if any(bb.overlaps(k) for k in kept):
                drop = True
                continue
            kept.append(bb)
            values.append(v)
        if drop:
            axis.set_major_locator(FixedLocator(values))


def _below(fig, height: float) -> list[float]:
    """Figure rectangle ``[left, bottom, width, height]`` under everything drawn so far."""
    x0, y0, x1, _ = _content_box(fig)
    w = x1 - x0
    return [x0 + 0.15 * w, y0 - 0.015 - height, 0.7 * w, height]


def _save_cropped(fig, path: Path, extra: Sequence = ()) -> None:
    """Save cropped to the drawn pixels, the ``extra`` artists (which may lie outside the canvas) included.

    The picture is saved around the drawn box and the extra artists' boxes,
    then cut to its non-white pixels plus :data:`PAD_PX` (artists' boxes
    carry their own padding).
    """
    from matplotlib.image import imread, imsave
    from matplotlib.transforms import Bbox

    x0, y0, x1, y1 = _content_box(fig)
    W, H = fig.get_size_inches()
    boxes = [Bbox.from_extents(x0 * W, y0 * H, x1 * W, y1 * H)]
    renderer = fig.canvas.get_renderer()
    for a in extra:
        boxes.append(a.get_tightbbox(renderer).transformed(fig.dpi_scale_trans.inverted()))
    fig.savefig(path, bbox_inches=Bbox.union(boxes).padded(0.1))
    a = imread(path)
    box = _ink(a)
    if box is not None:
        r0, r1, c0, c1 = box
        imsave(path, a[max(r0 - PAD_PX, 0):r1 + 1 + PAD_PX, max(c0 - PAD_PX, 0):c1 + 1 + PAD_PX], dpi=fig.dpi)


def _obstacles(ax, x: np.ndarray, spheres: Sequence[tuple], planes: Sequence[tuple]) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for p0, nv in planes:
        nv = np.asarray(nv, float) / np.linalg.norm(nv)
        t1 = np.cross(nv, [1.0, 0, 0] if abs(nv[0]) < 0.9 else [0, 1.0, 0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(nv, t1)
        c = x.mean(axis=0)
        c = c - ((c - np.asarray(p0, float)) @ nv) * nv
        r = 0.7 * float((x.max(axis=0) - x.min(axis=0)).max())
        quad = [c + r * (a * t1 + b * t2) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_collection3d(Poly3DCollection([quad], facecolors=(0.5, 0.5, 0.5, 0.25), edgecolors="0.5", zorder=0))
    for c, r in spheres:
        u, v = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
        ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                          c[2] + r * np.cos(v), color="0.4", linewidth=0.4, zorder=3)


def _scalar_colors(s: np.ndarray, noise_floor: float):
    """Colours of a scalar with ``|s| < noise_floor`` set to 0; the mappable for the colour bar."""
    import matplotlib as mpl

    s = np.where(np.abs(s) < noise_floor, 0.0, s)
    lo, hi = float(np.nanmin(s)), float(np.nanmax(s))
    lo, hi = min(lo, 0.0), max(hi, 0.0)
    if hi <= lo:  # everything below the floor: the bar spans 0 .. floor
        hi = lo + (noise_floor if noise_floor > 0 else 1.0)
    norm = mpl.colors.Normalize(lo, hi)
    cmap = mpl.colormaps["viridis"]
    return cmap(norm(s))[:, :3], mpl.cm.ScalarMappable(norm=norm, cmap=cmap)


def _fragment_legend(fig, colors: np.ndarray, order: np.ndarray, share: np.ndarray):
    from matplotlib.patches import Patch

    shown = order[:min(len(order), len(PALETTE), 8)]
    def pct(v: float) -> str:
        return f"{v:.0%}" if v >= 0.005 else "< 1%"

    handles = [Patch(facecolor=colors[f], edgecolor="0.3", label=f"fragment {int(f)}: {pct(share[f])}")
               for f in shown]
    if len(order) > len(shown):
        handles.append(Patch(facecolor="none", edgecolor="none", label=f"+ {len(order) - len(shown)} smaller"))
    rect = _below(fig, 0.0)
    return fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(rect[0] + rect[2] / 2, rect[1] + 0.01),
               ncol=min(len(handles), 4), fontsize=8, frameon=False, title="share of the volume",
               title_fontsize=8)


def render_surface(x: np.ndarray, tets: np.ndarray, path: str | os.PathLike, scalar: np.ndarray | None = None,
                   scalar_label: str = "", title: str = "", fragments: np.ndarray | None = None,
                   bounds: Sequence[np.ndarray] | None = None, spheres: Sequence[tuple] = (),
                   planes: Sequence[tuple] = (), noise_floor: float = 0.0) -> Path:
    """Render the body's surface, shaded, to a PNG.

    Parameters
    ----------
    x : (n, 3) array
        World positions.
    tets : (m, 4) int array
        Elements.
    path : path
        PNG file to write.
    scalar : (m,) array, optional
        Per-element value to colour the surface with (colour bar shown under the view).
    scalar_label : str
        Colour-bar label, with the unit (``"von Mises stress [Pa]"``).
    title : str
        Picture title.
    fragments : (m,) int array, optional
        Fragment label per element: colours from :func:`fragment_colors`
        and a legend with each fragment's share of the volume (overrides
        ``scalar``).
    bounds : (lo, hi), optional
        Fixed axis limits (so that several pictures share a view).
    spheres : sequence of (center, radius)
        Rigid spheres to draw as wireframes.
    planes : sequence of (point, normal)
        Ground planes to draw as translucent squares under the body.
    noise_floor : float
        Values of ``scalar`` with a magnitude below it are drawn as 0; the
        colour bar says so (the run pictures pass :func:`stress_noise_floor`).

    Returns
    -------
    Path
        The PNG written, cropped to what is drawn.
    """
    plt = _plt()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    x = np.asarray(x, dtype=np.float64)
    tri, owner = surface_triangles(tets)
    P = x[tri]
    nrm = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    light = np.array([0.4, -0.5, 0.77])
    shade = 0.35 + 0.65 * np.abs(nrm @ (light / np.linalg.norm(light)))
    fig = plt.figure(figsize=(8, 6), dpi=130)
    # fixed drawing order: ground planes first (under the body: seen from above, always behind it),
    # then the body, then the spheres' wireframes (matplotlib's depth sort per collection drew a
    # ground plane across the body)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    mappable, legend = None, None
    if fragments is not None:
        labels = np.asarray(fragments, dtype=np.int64)
        fcol, order = fragment_colors(x, tets, labels)
        base = fcol[labels[owner]]
        vol = np.abs(np.linalg.det(x[np.asarray(tets)][:, 1:] - x[np.asarray(tets)][:, :1])) / 6.0
        share = np.bincount(labels, weights=vol, minlength=len(fcol)) / vol.sum()
        legend = (fcol, order, share)
    elif scalar is not None:
        base, mappable = _scalar_colors(np.asarray(scalar, dtype=np.float64)[owner], noise_floor)
    else:
        base = np.tile([0.55, 0.7, 0.9], (len(tri), 1))
    colors = np.clip(base * shade[:, None], 0, 1)
    ax.add_collection3d(Poly3DCollection(P, facecolors=colors, edgecolors=(0, 0, 0, 0.15), linewidths=0.2, zorder=2))
    _obstacles(ax, x, spheres, planes)
    lo, hi = (x.min(axis=0), x.max(axis=0)) if bounds is None else (np.asarray(bounds[0]), np.asarray(bounds[1]))
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    for c, r in spheres:  # the view holds the spheres too (the axes clip what lies outside them)
        lo, hi = np.minimum(lo, np.asarray(c) - r), np.maximum(hi, np.asarray(c) + r)
    _view(ax, lo, hi)
    _declutter(fig, ax)
    extra = []
    if title:  # just above the drawn box (an axes title would sit at the top of the empty axes area)
        x0, _, x1, y1 = _content_box(fig)
        extra.append(fig.text((x0 + x1) / 2, y1 + 0.01, title, ha="center", va="bottom", fontsize=10))
    if mappable is not None:
        cax = fig.add_axes(_below(fig, 0.025))
        label = scalar_label + (f"  (|value| < {noise_floor:.2g} shown as 0)" if noise_floor > 0 else "")
        fig.colorbar(mappable, cax=cax, orientation="horizontal", label=label)
        cax.tick_params(labelsize=8)
        extra.append(cax)
    if legend is not None:
        extra.append(_fragment_legend(fig, *legend))
    path = Path(path)
    _save_cropped(fig, path, extra)
    plt.close(fig)
    return path
