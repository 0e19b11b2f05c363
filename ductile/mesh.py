"""Tetrahedral meshes: rest geometry, validation, and topology.

:class:`TetMesh` holds the rest (material) coordinates and the connectivity.
It fixes element orientation on construction (negatively oriented elements
have two nodes swapped, and the ids are reported), and refuses zero-volume
elements, unused nodes, out-of-range indices and non-manifold faces (shared
by more than two elements) with an error that names the offending ids.  The one definition of a degenerate element
(:func:`degenerate`, threshold :data:`DEGENERATE_QUALITY`) lives here; mesh
validation, the remesher and state loading all use it.  Topology (node-to-element incidence, face adjacency, boundary
faces) is built once, vectorized, by the pure functions of this module.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import MeshError
from . import element as el

__all__ = [
    "MeshError",
    "DEGENERATE_QUALITY",
    "degenerate",
    "TetMesh",
    "node_incidence",
    "face_keys",
    "face_adjacency",
    "boundary_faces",
    "boundary_faces_and_elements",
    "LOCAL_FACES",
]

#: Local node indices of the four faces of a tetrahedron, ordered so that
#: the face normal (right-hand rule) points outward for a positively
#: oriented element.  Face ``k`` is opposite local node ``k``.
LOCAL_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


#: Rounding-error bound constant ``c`` of the computed determinant: for the
#: edge matrix ``D`` built by :func:`ductile.element.edge_matrix` and its
#: determinant by LU with partial pivoting (``numpy.linalg.det``),
#: ``|fl(det D) - det D| <= c u |e1| |e2| |e3|`` to first order in the unit
#: roundoff ``u = 2^-53``, with ``c = 3 sqrt 2`` (edge subtractions) ``+ 99``
#: (LU backward error, pivot growth at most 4) ``+ 2`` (product of the
#: pivots) ``< 106``, rounded up to 128 for the second-order terms
#: (derivation: docs/method.md §15.2).
DET_ROUNDING_C = 128.0
#: An element is degenerate when ``|quality| <= DEGENERATE_QUALITY``, i.e.
#: when ``|6 V| <= c u lmax^3``: its computed volume lies within the
#: rounding-error bound of the volume computation (relative to the element's
#: own longest edge), so not even its sign is known. About 2.0e-14.
DEGENERATE_QUALITY = float(np.sqrt(2.0) * DET_ROUNDING_C * 2.0**-53)


def degenerate(x: np.ndarray) -> np.ndarray:
    """The one definition of a degenerate tetrahedron.

    Parameters
    ----------
    x : (m, 4, 3) array
        Node coordinates per element (rest or world).

    Returns
    -------
    (m,) bool array
        True where ``|quality| <= DEGENERATE_QUALITY`` (:func:`ductile.element.quality`:
        signed volume over the cube of the longest edge, 1 for the regular
        tetrahedron), or the quality is not finite: the computed volume is
        not distinguishable from zero by its own rounding error.
    """
    return degenerate_quality(el.quality(np.asarray(x, dtype=np.float64)))


def degenerate_quality(q: np.ndarray) -> np.ndarray:
    """:func:`degenerate` from qualities already computed by :func:`ductile.element.quality`."""
    return ~(np.abs(q) > DEGENERATE_QUALITY)


def _ids(a: np.ndarray, limit: int = 10) -> str:
    a = np.asarray(a).ravel()
    s = ", ".join(str(int(v)) for v in a[:limit])
    return s + (f", ... ({a.size} in all)" if a.size > limit else "")


def node_incidence(tets: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Node-to-element incidence in CSR form.

    Parameters
    ----------
    tets : (m, 4) int array
    n_nodes : int

    Returns
    -------
    offsets : (n_nodes + 1,) int array
    elements : (4 m,) int array
        The elements that use node ``i`` are
        ``elements[offsets[i]:offsets[i+1]]``, in increasing order.
    """
    flat = np.asarray(tets).ravel()
    order = np.argsort(flat, kind="stable")
    elements = order // 4
    counts = np.bincount(flat, minlength=n_nodes)
    offsets = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return offsets, elements.astype(np.int64)


def face_keys(tets: np.ndarray) -> np.ndarray:
    """Sorted node triples of every element face, ``(m, 4, 3)``.

    Face ``k`` of element ``e`` is opposite its local node ``k``.
    """
    f = np.asarray(tets)[:, LOCAL_FACES]
    return np.sort(f, axis=-1)


def face_adjacency(tets: np.ndarray) -> np.ndarray:
    """Element across each face, ``(m, 4)``, ``-1`` on the boundary.

    Raises
    ------
    MeshError
        If a face is shared by more than two elements (non-manifold mesh).
    """
    m = len(tets)
    keys = face_keys(tets).reshape(-1, 3)
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))
    k = keys[order]
    same = np.all(k[1:] == k[:-1], axis=1)
    if m and np.any(same[1:] & same[:-1]):
        i = int(np.flatnonzero(same[1:] & same[:-1])[0]) + 1
        j = i - 1
        while j > 0 and same[j - 1]:
            j -= 1
        run = order[j:][np.all(k[j:] == k[i], axis=1)] // 4
        n_bad = int(np.unique(k[1:-1][same[1:] & same[:-1]], axis=0).shape[0])
        raise MeshError(f"non-manifold mesh: face with nodes {k[i].tolist()} is shared by {run.size} elements "
                        f"({_ids(np.sort(run))}); a face may belong to at most two"
                        + (f" ({n_bad} such faces)" if n_bad > 1 else ""))
    adj = np.full(4 * m, -1, dtype=np.int64)
    a, b = order[:-1][same], order[1:][same]
    adj[a] = b // 4
    adj[b] = a // 4
    return adj.reshape(m, 4)


def boundary_faces(tets: np.ndarray, adjacency: np.ndarray | None = None) -> np.ndarray:
    """Boundary triangles, outward oriented for positive elements, ``(k, 3)``."""
    return boundary_faces_and_elements(tets, adjacency)[0]


def boundary_faces_and_elements(tets: np.ndarray, adjacency: np.ndarray | None = None
                                ) -> tuple[np.ndarray, np.ndarray]:
    """The triangles of :func:`boundary_faces` and the element each belongs to, ``(k, 3)`` and ``(k,)``."""
    if adjacency is None:
        adjacency = face_adjacency(tets)
    e, k = np.nonzero(adjacency < 0)
    return np.asarray(tets)[e[:, None], LOCAL_FACES[k]], e


def _check_connectivity(t: np.ndarray, n: int) -> None:
    """Refuse out-of-range indices, repeated nodes and duplicated elements (ids named)."""
    out = np.flatnonzero(((t < 0) | (t >= n)).any(axis=1))
    if out.size:
        raise MeshError(f"elements {_ids(out)} use node indices outside [0, {n})")
    st = np.sort(t, axis=1)
    rep = np.flatnonzero((st[:, 1:] == st[:, :-1]).any(axis=1))
    if rep.size:
        raise MeshError(f"elements {_ids(rep)} repeat a node")
    if len(st) > 1:
        order = np.lexsort(st.T[::-1])
        dup = np.flatnonzero(np.all(st[order[1:]] == st[order[:-1]], axis=1))
        if dup.size:
            pairs = ", ".join(f"{int(order[i])}={int(order[i + 1])}" for i in dup[:10])
            raise MeshError(f"elements repeat the same four nodes (duplicates: {pairs})")


def _checked_volumes(pts: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed element volumes; refuses volumes beyond the float64 range and degenerate elements (MeshError)."""
    with np.errstate(over="ignore", invalid="ignore"):
        vol = el.signed_volumes(pts[t])
        total = np.abs(vol).sum()
    big = np.flatnonzero(~np.isfinite(vol))
    if big.size or not np.isfinite(total):
        what = f"elements {_ids(big)} have volumes" if big.size else "the total volume is"
        raise MeshError(f"{what} beyond the float64 range (coordinates up to {np.abs(pts).max():.3g} m): "
                        f"rescale the mesh")
    with np.errstate(under="ignore", invalid="ignore", divide="ignore"):
        zero = np.flatnonzero(degenerate(pts[t]))
    if zero.size:
        tiny = " (below the float64 range: rescale the mesh)" if total == 0 and np.abs(pts).max() > 0 else ""
        raise MeshError(f"elements {_ids(zero)} have zero volume (degenerate: |quality| <= "
                        f"{DEGENERATE_QUALITY:.3g}, the rounding error of the volume relative to the "
                        f"element's longest edge cubed){tiny}")
    return vol


@dataclass
class TetMesh:
    """A tetrahedral mesh in its rest configuration.

    Parameters
    ----------
    points : (n, 3) array_like
        Rest coordinates (float64).
    tets : (m, 4) array_like of int
        Connectivity.
    node_sets : dict of str to int arrays, optional
        Named node sets (e.g. gmsh physical groups) for boundary conditions.
    element_sets : dict of str to int arrays, optional
        Named element sets.
    fix_orientation : bool
        Swap two nodes of negatively oriented elements (with a warning);
        ``False`` refuses them instead (states, which the simulation always
        writes positively oriented, are never silently repaired).

    Attributes
    ----------
    flipped : int array
        Ids of elements whose orientation was fixed on load.

    Raises
    ------
    MeshError
        Wrong shapes, non-finite coordinates, out-of-range indices, repeated
        nodes in an element, degenerate elements (:func:`degenerate`), volumes
        beyond the float64 range, unused nodes, a face shared by more than two
        elements (non-manifold; the face's nodes and its elements are named),
        or (with ``fix_orientation=False``) negatively oriented elements.
    """

    points: np.ndarray
    tets: np.ndarray
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    element_sets: dict[str, np.ndarray] = field(default_factory=dict)
    fix_orientation: bool = True
    flipped: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:  # noqa: C901  (one guard per validation rule, in the documented order)
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise MeshError(f"points must have shape (n, 3), got {pts.shape}")
        bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
        if bad.size:
            raise MeshError(f"non-finite coordinates at nodes {_ids(bad)}")
        t = np.asarray(self.tets)
        if t.ndim != 2 or t.shape[1] != 4:
            raise MeshError(f"tets must have shape (m, 4), got {t.shape}")
        n = len(pts)
        if t.size and not np.issubdtype(t.dtype, np.integer):
            if not np.issubdtype(t.dtype, np.number) or not np.all(np.isfinite(t) & (t == np.round(t))):
                raise MeshError("tets must hold integer node indices")
            far = np.flatnonzero(((t < 0) | (t >= n)).any(axis=1))  # before the cast, which would wrap them
            if far.size:
                raise MeshError(f"elements {_ids(far)} use node indices outside [0, {n})")
        t = t.astype(np.int64)
        _check_connectivity(t, n)
        vol = _checked_volumes(pts, t)
        used = np.zeros(n, dtype=bool)
        used[t.ravel()] = True
        unused = np.flatnonzero(~used)
        if unused.size:
            raise MeshError(f"nodes {_ids(unused)} are used by no element")
        face_adjacency(t)  # refuses a face shared by more than two elements (non-manifold), naming it
        neg = np.flatnonzero(vol < 0)
        if neg.size and not self.fix_orientation:
            raise MeshError(f"elements {_ids(neg)} are negatively oriented (rest volume < 0)")
        if neg.size:
            t[neg, 2], t[neg, 3] = t[neg, 3].copy(), t[neg, 2].copy()
            warnings.warn(f"fixed the orientation of {neg.size} negatively oriented elements ({_ids(neg)})",
                          stacklevel=3)
        self.points = pts
        self.tets = t
        self.flipped = neg
        self.node_sets = {k: np.asarray(v, dtype=np.int64) for k, v in self.node_sets.items()}
        self.element_sets = {k: np.asarray(v, dtype=np.int64) for k, v in self.element_sets.items()}
        for k, v in self.node_sets.items():
            if v.size and (v.min() < 0 or v.max() >= n):
                raise MeshError(f"node set '{k}' has indices outside [0, {n})")

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.points)

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return len(self.tets)

    def element_points(self, x: np.ndarray | None = None) -> np.ndarray:
        """Per-element coordinates ``(m, 4, 3)`` of ``x`` (default: rest)."""
        return (self.points if x is None else np.asarray(x))[self.tets]

    def volumes(self) -> np.ndarray:
        """Rest volumes of the elements, ``(m,)`` (all positive)."""
        return el.signed_volumes(self.element_points())

    def incidence(self) -> tuple[np.ndarray, np.ndarray]:
        """Node-to-element incidence (see :func:`node_incidence`)."""
        return node_incidence(self.tets, self.n_nodes)

    def adjacency(self) -> np.ndarray:
        """Face adjacency (see :func:`face_adjacency`)."""
        return face_adjacency(self.tets)

    def boundary_faces(self) -> np.ndarray:
        """Outward-oriented boundary triangles (see :func:`boundary_faces`)."""
        return boundary_faces(self.tets)

    def boundary_nodes(self) -> np.ndarray:
        """Sorted ids of nodes on the boundary."""
        return np.unique(self.boundary_faces())

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` corners of the rest configuration."""
        return self.points.min(axis=0), self.points.max(axis=0)

    def quality(self) -> np.ndarray:
        """Element quality in the rest configuration (see :func:`ductile.element.quality`)."""
        return el.quality(self.element_points())
