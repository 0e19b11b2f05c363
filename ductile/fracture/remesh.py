"""One fracture event: edge bisection plus replication of the failing node.

The event at node ``n`` with a world-space plane through ``x[n]`` with unit
normal ``normal`` (docs/method.md §7) uses a single primitive, edge bisection
(project rule, docs/method.md §7.2):

1. **Signs.** Every other node of the elements around ``n`` (the *star*)
   gets the sign of ``d_j = (x_j - x_n) . normal``; ``|d_j|`` at most
   ``PLANE_RTOL`` times the star's size (the largest side of its bounding
   box) counts as 0 (rounding).
2. **Candidate edges** are the edges of star elements that do not touch
   ``n``. An edge is *cut* when its ends have strictly opposite signs; its
   edge parameter is ``s = d_a / (d_a - d_b)`` measured from the lower node
   id ``a`` (``t = d_b / (d_b - d_a)``, the same cut measured from ``b``, is
   recorded too). Each ``d_j`` is the same three-term expression for every
   node, so two nodes at the same world position (the copies on the two
   sides of a crack) get bitwise equal distances and parameters.
3. **Snapping** (project rule, thresholds below): an end node whose cut
   point lies within ``snap`` (edge parameter) of it counts as on the plane
   (sign 0) *for all its edges*. All decisions come from the node signs, so
   cuts and sides are consistent across edges and nodes never move.
4. **Quality bound.** The bisections are planned on a local copy first. An
   element a bisection creates must have rest quality
   (:func:`ductile.element.quality`, 1 for the regular tetrahedron) of at
   least ``min_quality``, positive rest volume, a world volume of its
   parent's sign, and must not be degenerate in rest or world space
   (:func:`ductile.mesh.degenerate`, the one definition that mesh validation
   and state loading use too: this holds whatever ``snap`` and
   ``min_quality`` say, so the remesher never makes an element that
   :class:`~ductile.mesh.TetMesh` refuses); otherwise the near end of the
   responsible cut edge is snapped (decided per edge, never per element)
   and the plan is redone. Snapping only removes cuts, so this terminates.
   The size bound (``min_size``, optional) is enforced the same way: a
   created element whose smallest rest height is below ``min_size`` times
   the local initial element size snaps its responsible edge.
5. **Bisection.** Each cut edge ``(a, b)`` (ordered by the rest, then world,
   coordinates of its ends, so that the result does not depend on the node
   numbering) gets a new
   node at ``(1 - s) a + s b`` in rest, world and velocity space, and every
   element around the edge is split in two (the mesh stays conforming; the
   2- and 3-tet cases of the thesis come out of it). Children keep the
   parent's orientation and inherit its plastic strain.
6. **Sides.** Every element around ``n`` now has all its nonzero node signs
   equal: positive elements keep ``n``, negative ones get a copy ``n'``.
   An element whose three other nodes all have sign 0 goes by the sign of
   ``sum_j d_j`` (its centroid's side), and to the positive side on an exact
   tie (project rule). If one side would be empty, nothing changes.
7. **Commit.** State and :class:`~ductile.fracture.topology.Topology` are changed only
   after the plan passed every check; masses are recomputed for the touched
   nodes only; the faces between the two sides become crack faces (listed
   once for each side, outward for their element).

Everything is local to the star of ``n`` and the elements around the cut
edges: no work proportional to the mesh size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .. import element as el
from ..errors import ElementError, InputError, NonFiniteError, TopologyError
from ..mesh import LOCAL_FACES, degenerate_quality
from ..params import FractureParams
from ..state import State
from .topology import Topology, face_key

__all__ = ["DEFAULT_SNAP", "DEFAULT_MIN_QUALITY", "DEFAULT_MIN_SIZE", "PLANE_RTOL", "Event", "split_node"]

#: Default snapping threshold (edge parameter): a cut within 10 % of an edge's
#: length from a node moves to that node. Children of a bisection then have at
#: least 10 % of their parent's volume. Project choice, a scene parameter
#: (:class:`ductile.params.FractureParams`, where its range is).
DEFAULT_SNAP = FractureParams.snap
#: Default quality bound for elements a bisection creates (regular tet = 1;
#: gmsh meshes of this project have minimum quality about 0.17, and a cut at
#: s = 0.1 of such an element gives about 0.02). Project choice, a scene parameter.
DEFAULT_MIN_QUALITY = FractureParams.min_quality
#: Default size bound: elements a bisection creates keep a smallest rest height
#: of at least this fraction of the local initial element size (the smallest
#: height of the initial element they descend from). Project choice, a scene
#: parameter (:class:`ductile.params.FractureParams`).
DEFAULT_MIN_SIZE = FractureParams.min_size
#: Signed distances below this fraction of the star's size (largest side of its bounding box) are 0
#: (rounding tolerance, not a modelling parameter).
PLANE_RTOL = 1e-12


@dataclass
class Event:
    """Result of one fracture event (see :func:`split_node`).

    Attributes
    ----------
    status : str
        ``"split"``, ``"unchanged"`` (the plane does not separate the
        elements at the node) or ``"refused"`` (a cap binds).
    reason : str
        Human-readable explanation.
    node : int
        The failing node.
    normal : (3,) array
        Unit plane normal (world space).
    copy : int or None
        Index of the replica of ``node`` (``None`` unless split).
    new_nodes : (k,) int array
        Nodes created on cut edges, with ``edge_a``, ``edge_b``, ``edge_s``
        their edge ends and parameters (measured from ``edge_a``, the lower
        id); ``edge_t`` is the same cut measured from ``edge_b``, computed
        from the distances in the same way (not ``1 - edge_s``, which may
        differ in the last bit), so callers can key a cut by either end.
    elements_split : list of int
        Existing elements a bisection changed.
    elements_created : list of int
        New element ids.
    elements_moved : list of int
        Elements that now use the copy (negative side).
    snapped : list of int
        Nodes treated as on the plane because of ``snap`` or ``min_quality``.
    crack_faces : (c, 3) int array
        Triangles on the crack, once for each side, outward for their element.
    touched_nodes : list of int
        ``node``, its copy and every node of an element split or created
        (docs/method.md §6.2: they wait for the next force evaluation).
    fragment_candidates : list of int
        The nodes of the elements moved to the copy, plus ``node`` and the
        copy: the only nodes whose elements can have fallen into several
        face-connected groups (bisection keeps every node's star
        face-connected), i.e. what the fragment pass must look at.
    kinetic_energy_change : float
        Lumped kinetic energy after minus before [J] (the lumped masses change).
    """

    status: str
    reason: str
    node: int
    normal: np.ndarray
    copy: int | None = None
    new_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edge_a: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edge_b: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edge_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    edge_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    elements_split: list[int] = field(default_factory=list)
    elements_created: list[int] = field(default_factory=list)
    elements_moved: list[int] = field(default_factory=list)
    snapped: list[int] = field(default_factory=list)
    crack_faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    touched_nodes: list[int] = field(default_factory=list)
    kinetic_energy_change: float = 0.0
    fragment_candidates: list[int] = field(default_factory=list)
    signs: dict[int, int] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (lists and floats)."""
        return {
            "status": self.status, "reason": self.reason, "node": int(self.node),
            "normal": [float(v) for v in self.normal],
            "copy": None if self.copy is None else int(self.copy),
            "nodes_created": len(self.new_nodes) + (self.copy is not None),
            "elements_split": len(self.elements_split),
            "elements_created": len(self.elements_created),
            "elements_moved": len(self.elements_moved),
            "snapped": [int(v) for v in self.snapped],
            "refused": self.status == "refused",
            "crack_faces": int(len(self.crack_faces)),
            "kinetic_energy_change": float(self.kinetic_energy_change),
        }


@dataclass
class _Plan:
    """A planned event on a local overlay of the mesh (nothing committed)."""

    cuts: list[tuple[int, int, float]]
    cuts_t: list[float]                 # each cut's parameter measured from its upper end b
    tets: dict[int, list[int]]          # final connectivity of changed/new elements
    original: dict[int, list[int]]      # connectivity before the event (existing elements)
    parent: dict[int, int]              # new element -> existing element it inherits from
    new_ids: list[int]
    split: list[int]
    moved: list[int]
    copy: int
    crack: list[list[int]]
    positive: bool
    negative: bool


def _unit(normal: np.ndarray) -> np.ndarray:
    nrm = np.asarray(normal, dtype=np.float64).reshape(3)
    big = float(np.abs(nrm).max())
    if not np.isfinite(big) or big == 0.0:
        raise InputError(f"plane normal must be a finite nonzero 3-vector, got {nrm.tolist()}")
    nrm = nrm / big                       # scale first: the norm of tiny or huge components under/overflows
    return nrm / np.linalg.norm(nrm)


def _check_star_finite(state: State, node: int, nodes: np.ndarray) -> None:
    """Raise :class:`~ductile.physics.NonFiniteError` naming the first star node with a non-finite value.

    Only the star's rows are read (every cut edge has both ends in the star, so these are all the
    values an event interpolates): NaN must not turn into a silent ``unchanged`` or travel into
    new edge nodes (project rule: detect, stop, say where).
    """
    for name, table in (("world position", state.x), ("velocity", state.v), ("rest position", state.rest)):
        bad = ~np.isfinite(table[nodes]).all(axis=1)
        if bad.any():
            raise NonFiniteError(f"non-finite {name} at node {int(nodes[bad][0])} in the star of failing "
                                 f"node {node} ({int(bad.sum())} star nodes affected); no fracture event made")


@dataclass
class _Geometry:
    """Signed distances and signs of the star's nodes (step 1)."""

    star: list[int]
    d: dict[int, float]                 # signed distance to the plane per star node
    sign: dict[int, int]                # -1, 0, 1 per star node (changed by snapping)
    scale: float                        # longest star extent (world); world coordinates are divided by it
    edges: list[tuple[int, int]]        # candidate edges (a < b), in no particular order
    key: Callable[[int], tuple[float, ...]]  # a node's rest-then-world coordinates (the geometric order)

    def order(self, e: tuple[int, int]) -> tuple[Any, ...]:
        """Sort key of an edge: its ends' keys, the smaller first, then the edge (ties only between copies)."""
        ka, kb = self.key(e[0]), self.key(e[1])
        return (min(ka, kb), max(ka, kb), e)

    def first(self, e: tuple[int, int]) -> int:
        """The end of edge ``e`` with the smaller rest-then-world key."""
        return e[0] if self.key(e[0]) <= self.key(e[1]) else e[1]


@dataclass
class _Overlay:
    """Bisections simulated on a local copy of the mesh (step 5, nothing committed)."""

    cuts: list[tuple[int, int, float]]
    tets: dict[int, list[int]] = field(default_factory=dict)
    original: dict[int, list[int]] = field(default_factory=dict)
    inc: dict[int, set[int]] = field(default_factory=dict)
    parent: dict[int, int] = field(default_factory=dict)
    last_cut: dict[int, int] = field(default_factory=dict)
    new_ids: list[int] = field(default_factory=list)
    coords_r: dict[int, np.ndarray] = field(default_factory=dict)
    coords_x: dict[int, np.ndarray] = field(default_factory=dict)


def _xw(state: State, idx: Any) -> np.ndarray:
    """World positions as float64 (rows are cast only where indexed: no O(mesh) copy)."""
    return np.asarray(state.x[idx], dtype=np.float64)


def _geometry(state: State, topo: Topology, node: int, nrm: np.ndarray, star: list[int]) -> _Geometry:
    """Steps 1-2: distances, signs (with the rounding tolerance) and candidate edges."""
    tets_all = state.tets
    star_tets = tets_all[star].tolist()
    others = sorted({v for t in star_tets for v in t} - {node})
    dx = _xw(state, others) - _xw(state, node)
    # written out (not a BLAS product, whose summation order may depend on the row): equal positions
    # give bitwise equal distances
    d_arr = dx[:, 0] * nrm[0] + dx[:, 1] * nrm[1] + dx[:, 2] * nrm[2]
    pts = _xw(state, tets_all[star]).reshape(-1, 3)
    scale = float(np.ptp(pts, axis=0).max())       # no squares: finite for any finite coordinates
    if not (np.isfinite(scale) and np.all(np.isfinite(d_arr))):
        raise ElementError(f"non-finite world positions or distances around node {node} "
                         f"(coordinates too large or not finite)")
    tol = PLANE_RTOL * scale
    d = dict(zip(others, d_arr.tolist()))
    d[node] = 0.0
    sign = {v: (0 if abs(dv) <= tol else (1 if dv > 0 else -1)) for v, dv in d.items()}
    edges: set[tuple[int, int]] = set()
    for t in star_tets:
        opp = [v for v in t if v != node]
        for i in range(3):
            for j in range(i + 1, 3):
                a, b = opp[i], opp[j]
                edges.add((a, b) if a < b else (b, a))
    # bisection order by geometry, not by labels (project rule): the triangulation a sequence of
    # bisections leaves depends on the order, and a renumbered mesh must give the same triangulation.
    # Key: the ends' rest then world coordinates, lexicographically smaller end first; index last (ties
    # only between coincident copies). Computed only for the nodes of edges that are cut: most events
    # at crack faces cut nothing.
    keys: dict[int, tuple[float, ...]] = {}

    def _geo(v: int) -> tuple[float, ...]:
        k = keys.get(v)
        if k is None:
            k = keys[v] = tuple(np.asarray(state.rest[v], dtype=np.float64).tolist()) + tuple(_xw(state, v).tolist())
        return k

    return _Geometry(star, d, sign, scale, list(edges), _geo)


def _cuts(g: _Geometry) -> list[tuple[int, int, float]]:
    """Edges whose ends have strictly opposite signs, in the geometric order, with their parameter from the lower end.

    Sorting the cut edges alone gives the order the sorted candidate list would: the key is a total order.
    """
    d, sign = g.d, g.sign
    cut = sorted(((a, b) for a, b in g.edges if sign[a] * sign[b] < 0), key=g.order)
    return [(a, b, d[a] / (d[a] - d[b])) for a, b in cut]


def _snap_initial(g: _Geometry, snap: float) -> list[int]:
    """Step 3: snapping, decided from the original signs in one pass (docs/method.md §7.5); returns the snapped nodes."""
    snap_now = set()
    for a, b, s in _cuts(g):
        if s < snap:
            snap_now.add(a)
        elif s > 1.0 - snap:
            snap_now.add(b)
    for v in sorted(snap_now):
        g.sign[v] = 0
    return sorted(snap_now)


def _bisect(state: State, topo: Topology, cuts: list[tuple[int, int, float]]) -> _Overlay:
    """Step 5 on an overlay: every element around each cut edge split in two, in cut order."""
    ov = _Overlay(cuts)
    tets_all, rest = state.tets, state.rest
    n0, m0 = state.n_nodes, state.n_elements

    def get_tet(e: int) -> list[int]:
        t = ov.tets.get(e)
        if t is None:
            t = tets_all[e].tolist()
            ov.original[e] = list(t)
            ov.tets[e] = t
        return t

    def get_inc(v: int) -> set[int]:
        s_ = ov.inc.get(v)
        if s_ is None:
            s_ = set(topo.incident[v]) if v < n0 else set()
            ov.inc[v] = s_
        return s_

    for ci, (a, b, s) in enumerate(cuts):
        q = n0 + ci
        ov.coords_r[q] = (1.0 - s) * rest[a] + s * rest[b]
        ov.coords_x[q] = (1.0 - s) * _xw(state, a) + s * _xw(state, b)
        for e in sorted(get_inc(a) & get_inc(b)):
            t = get_tet(e)
            ia, ib = t.index(a), t.index(b)
            t2 = list(t)
            t2[ia] = q
            t[ib] = q
            f = m0 + len(ov.new_ids)
            ov.new_ids.append(f)
            ov.tets[f] = t2
            ov.parent[f] = ov.parent.get(e, e)
            ov.last_cut[e] = ci
            ov.last_cut[f] = ci
            get_inc(b).discard(e)
            get_inc(q).add(e)
            for v in t2:
                get_inc(v).add(f)
    return ov


def _element_coords(ov: _Overlay, table: np.ndarray, extra: dict[int, np.ndarray], n0: int,
                    elems: list[int]) -> np.ndarray:
    """``(k, 4, 3)`` coordinates of overlay elements (new nodes from ``extra``)."""
    return np.array([[extra[v] if v >= n0 else np.asarray(table[v], dtype=np.float64) for v in ov.tets[e]]
                     for e in elems], dtype=np.float64)


def _bad_cuts(state: State, ov: _Overlay, scale: float, min_quality: float, min_size: float = 0.0,
              size_ref: np.ndarray | None = None) -> set[int]:
    """Step 4: the cuts responsible for a created element that fails a bound.

    An element a bisection made fails when it is degenerate in rest or world
    space (:func:`ductile.mesh.degenerate`, whatever ``min_quality`` says),
    has rest quality below ``min_quality``, a world volume of another sign
    than its parent's, or (with ``min_size > 0``) a smallest rest height
    below ``min_size`` times its parent's local initial size ``size_ref``.
    """
    made = sorted(ov.last_cut)
    if not made:
        return set()
    n0 = state.n_nodes
    R = _element_coords(ov, state.rest, ov.coords_r, n0, made)
    X = _element_coords(ov, state.x, ov.coords_x, n0, made) / scale
    qual = el.quality(R)
    vol_w, qual_w = el.volumes_and_quality(X)
    par = [ov.parent.get(e, e) for e in made]
    vol_w_parent = el.signed_volumes(_xw(state, state.tets[par]) / scale)
    ok = ((qual >= min_quality) & (qual > 0) & ~degenerate_quality(qual) & ~degenerate_quality(qual_w)
          & (np.sign(vol_w) == np.sign(vol_w_parent)) & (vol_w != 0))
    if min_size > 0 and size_ref is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            ok &= el.min_heights(R) >= min_size * np.asarray(size_ref)[par]
    return {ov.last_cut[e] for e, good in zip(made, ok.tolist()) if not good}


def _snap_bad(g: _Geometry, cuts: list[tuple[int, int, float]], bad: set[int]) -> list[int]:
    """Snap the near end of every responsible cut edge (decided per edge); returns the new snaps.

    The near end is the end ``p`` with the smaller rest-then-world key when the parameter measured
    from it is at most 1/2, else the other one: numbering-free, also at a cut exactly at the middle
    (where "the lower index" would make the result depend on the labels)."""
    out = []
    for ci in sorted(bad):
        a, b, _ = cuts[ci]
        p = g.first((a, b))
        q = b if p == a else a
        v = p if g.d[p] / (g.d[p] - g.d[q]) <= 0.5 else q
        if g.sign[v] != 0:
            g.sign[v] = 0
            out.append(v)
    return out


def _sides(state: State, topo: Topology, ov: _Overlay, g: _Geometry, node: int) -> dict[int, int]:
    """Step 6: the side (+1 / -1) of every element around ``node`` after the bisections."""
    side: dict[int, int] = {}
    for e in sorted(ov.inc.get(node, topo.incident[node])):
        t = ov.tets[e] if e in ov.tets else state.tets[e].tolist()
        sg = {g.sign.get(v, 0) for v in t if v != node}
        if 1 in sg and -1 in sg:
            raise TopologyError(f"element {e} still straddles the plane at node {node} after bisection "
                                f"(internal error of the remesher)")
        if 1 in sg:
            side[e] = 1
        elif -1 in sg:
            side[e] = -1
        else:
            c = sum(g.d.get(v, 0.0) for v in t if v != node)
            side[e] = -1 if c < 0 else 1
    return side


def _crack_faces(state: State, ov: _Overlay, side: dict[int, int], moved: list[int], node: int,
                 copy: int) -> list[list[int]]:
    """Faces with ``node`` of positive elements that a moved (negative) element shares, once per side."""
    pos_faces: dict[tuple[int, int, int], list[int]] = {}
    for e, s_ in sorted(side.items()):
        if s_ > 0:
            t = ov.tets[e] if e in ov.tets else state.tets[e].tolist()
            for k in range(4):
                tri = [t[i] for i in LOCAL_FACES[k]]
                if node in tri:
                    pos_faces[face_key(*tri)] = tri
    crack: list[list[int]] = []
    for e in moved:
        t = ov.tets[e]
        for k in range(4):
            tri = [t[i] for i in LOCAL_FACES[k]]
            if copy in tri:
                key = face_key(*[node if v == copy else v for v in tri])
                if key in pos_faces:
                    crack.append(pos_faces[key])
                    crack.append(tri)
    return crack


def _plan(state: State, topo: Topology, node: int, nrm: np.ndarray, snap: float, min_quality: float,
          min_size: float = 0.0, size_ref: np.ndarray | None = None, pinned: Sequence[int] = ()
          ) -> tuple[_Plan | None, str, list[int], dict[int, int], dict[int, float]]:
    """Plan the event; returns (plan or None, reason, snapped nodes, signs, distances)."""
    star = topo.star(node)
    if not star:
        return None, f"node {node} belongs to no element", [], {}, {}
    _check_star_finite(state, node, np.unique(state.tets[star]))
    g = _geometry(state, topo, node, nrm, star)
    snapped = _snap_initial(g, snap)
    for v in pinned:  # on the plane by rule (a crack front's own faces, docs/method.md §18.7)
        if g.sign.get(v, 0):
            g.sign[v] = 0
            snapped.append(v)
    while True:                           # snapping only removes cuts: this terminates
        cuts = _cuts(g)
        ov = _bisect(state, topo, cuts)
        bad = _bad_cuts(state, ov, g.scale, min_quality, min_size, size_ref)
        if not bad:
            break
        snapped += _snap_bad(g, cuts, bad)
    side = _sides(state, topo, ov, g, node)
    positive = any(s_ > 0 for s_ in side.values())
    negative = any(s_ < 0 for s_ in side.values())
    snapped = sorted(set(snapped))
    if not (positive and negative):
        where = "positive" if positive else "negative"
        why = (f"the plane leaves every element at node {node} on the {where} side"
               + (f" (after snapping nodes {snapped})" if snapped else ""))
        return None, why, snapped, g.sign, g.d
    copy = state.n_nodes + len(cuts)
    moved = sorted(e for e, s_ in side.items() if s_ < 0)
    for e in moved:
        if e not in ov.tets:
            ov.tets[e] = state.tets[e].tolist()
            ov.original[e] = list(ov.tets[e])
        t = ov.tets[e]
        t[t.index(node)] = copy
    crack = _crack_faces(state, ov, side, moved, node, copy)
    split = sorted(e for e in ov.original if e < state.n_elements and e in ov.last_cut)
    d = g.d
    cuts_t = [d[b] / (d[b] - d[a]) for a, b, _ in cuts]
    plan = _Plan(cuts=cuts, cuts_t=cuts_t, tets=ov.tets, original=ov.original, parent=ov.parent,
                 new_ids=ov.new_ids, split=split, moved=moved, copy=copy, crack=crack, positive=positive,
                 negative=negative)
    return plan, "", snapped, g.sign, d


def split_node(state: State, topo: Topology, node: int, normal: np.ndarray, snap: float = DEFAULT_SNAP,
               min_quality: float = DEFAULT_MIN_QUALITY, max_elements: int | None = None,
               min_size: float = 0.0, size_ref: np.ndarray | None = None, pinned: Sequence[int] = ()) -> Event:
    """Perform one fracture event at ``node`` with the world plane through ``x[node]``.

    Parameters
    ----------
    state : State
        Changed in place (only if the event splits).
    topo : Topology
        Incremental topology of ``state``; updated in place.
    node : int
        Failing node.
    normal : (3,) array
        Plane normal in world space (normalised here).
    snap : float
        Edge-parameter snapping threshold in ``[0, 0.5)``.
    min_quality : float
        Quality bound for the elements a bisection creates (``>= 0``).
    max_elements : int, optional
        Refuse the event if the element count would exceed this cap.
    min_size : float
        Size bound in ``[0, 1]``: an element a bisection creates must have a
        smallest rest height of at least ``min_size`` times its parent's
        ``size_ref`` (otherwise the responsible edge is snapped, as for the
        quality bound). 0 switches it off.
    size_ref : (m,) array, optional
        Local initial element size per element [m] (the fracture model keeps
        the smallest rest height of each initial element, inherited by its
        children); needed when ``min_size > 0``.
    pinned : sequence of int
        Star nodes put on the plane (sign 0, listed as snapped) before any cut is made: at a cohesive
        crack's front the nodes of the crack faces at ``node``, so the new faces continue the crack from
        its front instead of cutting its flanks (docs/method.md §18.7). Empty: the papers' event.

    Returns
    -------
    Event
        ``status`` says whether the mesh changed; State and topology are
        unchanged unless it is ``"split"``.
    """
    if not (0.0 <= snap < 0.5):
        raise InputError(f"snap must lie in [0, 0.5), got {snap}")
    if not (min_quality >= 0.0 and np.isfinite(min_quality)):
        raise InputError(f"min_quality must be a finite number >= 0, got {min_quality}")
    node = int(node)
    if not (0 <= node < state.n_nodes):
        raise InputError(f"node {node} is outside [0, {state.n_nodes})")
    nrm = _unit(normal)
    if not (0.0 <= min_size <= 1.0):
        raise InputError(f"min_size must lie in [0, 1], got {min_size}")
    if min_size > 0 and size_ref is None:
        raise InputError("min_size > 0 needs size_ref (the local initial element size per element)")
    plan, reason, snapped, sign, _ = _plan(state, topo, node, nrm, snap, min_quality, min_size, size_ref, pinned)
    if plan is None:
        return Event("unchanged", reason, node, nrm, snapped=snapped, signs=sign)
    if max_elements is not None and plan.new_ids and state.n_elements + len(plan.new_ids) > max_elements:
        return Event("refused", f"max_elements cap ({max_elements}) binds: the event would make "
                     f"{state.n_elements + len(plan.new_ids)} elements", node, nrm, snapped=snapped, signs=sign)
    # ---- commit ----
    # nodes whose mass changes: every node of an element changed or created, before and after
    massed = {node, plan.copy}
    for t in plan.tets.values():
        massed.update(t)
    for t in plan.original.values():
        massed.update(t)
    # nodes that wait for the next force evaluation (docs/method.md §6.2): the failing node, its copy and
    # every node of an element split or created
    touched = {node, plan.copy}
    for e in plan.split:
        touched.update(plan.tets[e])
        touched.update(plan.original[e])
    for f in plan.new_ids:
        touched.update(plan.tets[f])
    before = sorted(v for v in massed if v < state.n_nodes)
    changes = []
    existing = sorted(plan.original)
    changes += [(e, plan.original[e], plan.tets[e]) for e in existing]
    changes += [(f, None, plan.tets[f]) for f in plan.new_ids]  # type: ignore[misc]
    topo.validate(changes)                # raises before anything is changed (atomic event)
    ke_before = 0.5 * float(np.sum(state.mass[before] * np.einsum("ij,ij->i", state.v[before], state.v[before])))
    ea = np.array([c[0] for c in plan.cuts], dtype=np.int64)
    eb = np.array([c[1] for c in plan.cuts], dtype=np.int64)
    es = np.array([c[2] for c in plan.cuts], dtype=np.float64)
    et = np.array(plan.cuts_t, dtype=np.float64)
    new_nodes = state.add_nodes(ea, eb, es) if len(ea) else np.zeros(0, np.int64)
    copy = int(state.add_nodes(np.array([node]))[0])
    if copy != plan.copy:
        raise TopologyError(f"event at node {node}: the copy got id {copy}, the plan expected {plan.copy} "
                            f"(internal error of the remesher)")
    topo.add_nodes(len(ea) + 1)
    if existing:
        state.set_element_nodes(np.array(existing), np.array([plan.tets[e] for e in existing]))
    if plan.new_ids:
        ids = state.add_elements(np.array([plan.tets[f] for f in plan.new_ids]),
                                 np.array([plan.parent[f] for f in plan.new_ids]))
        if ids.tolist() != plan.new_ids:
            raise TopologyError(f"event at node {node}: new elements got ids {ids[:3].tolist()}..., the plan "
                                f"expected {plan.new_ids[:3]}... (internal error of the remesher)")
    topo.update(changes)
    massed_sorted = sorted(massed)
    touched_sorted = sorted(touched)
    state.recompute_mass(massed_sorted, topo.incident)
    ke_after = 0.5 * float(np.sum(state.mass[massed_sorted]
                                  * np.einsum("ij,ij->i", state.v[massed_sorted], state.v[massed_sorted])))
    cand = {node, copy}
    for e in plan.moved:
        cand.update(plan.tets[e])
    n_cut = len(plan.cuts)
    reason = (f"{n_cut} cut edge{'s' if n_cut != 1 else ''} bisected, node {node} replicated as {copy}, "
              f"{len(plan.moved)} element{'s' if len(plan.moved) != 1 else ''} moved to the copy")
    return Event("split", reason, node, nrm, copy=copy, new_nodes=new_nodes, edge_a=ea, edge_b=eb, edge_s=es,
                 edge_t=et, elements_split=plan.split, elements_created=list(plan.new_ids), elements_moved=plan.moved,
                 snapped=snapped, crack_faces=np.array(plan.crack, dtype=np.int64).reshape(-1, 3),
                 touched_nodes=touched_sorted, fragment_candidates=sorted(cand), kinetic_energy_change=ke_after - ke_before, signs=sign)
