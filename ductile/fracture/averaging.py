"""The nonlocal stress measure of the stress criterion (docs/method.md §16.4).

With ``[fracture] averaging_radius = r > 0`` a node's criterion sees the
volume-weighted average of the elements' Cauchy stress
``sigma_c = F S F^T / J`` over the elements *connected to the node through
uncracked material within the radius*: starting from the node's star, an
element joins when it shares a face with an element already in and its rest
centroid lies within ``r`` of the node's rest position. A crack leaves no
shared face (its two sides have different nodes), so material across a crack
never enters, however close. The node fails when the largest eigenvalue of
the averaged tensor exceeds ``fracture_stress``; the crack normal is its
eigenvector.

* :func:`averaging_operator`: the sparse matrix of the weights for all nodes
  or a subset of rows, built from rest positions and the current
  connectivity (vectorized: a k-d tree for the candidates, sparse products
  for the connectivity);
* :func:`update_rows`: the operator after a mesh change, recomputing only the
  rows of the nodes near the change;
* :func:`averaged_stress`: the averaged tensors of every node.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .. import element as el
from ..mesh import face_adjacency

__all__ = ["averaging_operator", "update_rows", "averaged_stress"]


def averaging_operator(rest: np.ndarray, tets: np.ndarray, vol: np.ndarray, radius: float,
                       rows: np.ndarray | None = None) -> sp.csr_matrix:
    """Weights of the nonlocal average: row ``i`` holds ``V_e / sum V`` over node ``i``'s set.

    Parameters
    ----------
    rest : (n, 3) array
        Rest positions of the nodes.
    tets : (m, 4) int array
        Current connectivity (a crack's two sides share no face).
    vol : (m,) array
        Rest volumes (the weights).
    radius : float
        Averaging radius [m] (rest length), > 0.
    rows : int array, optional
        Compute only these nodes' rows (default: all nodes, in order).

    Returns
    -------
    scipy.sparse.csr_matrix
        ``(len(rows), m)``, each row summing to 1 for a node used by an
        element, empty for an unused node.

    Examples
    --------
    A single element: every node averages over it alone.

    >>> import numpy as np
    >>> from ductile.fracture.averaging import averaging_operator
    >>> W = averaging_operator(np.eye(4, 3), np.array([[3, 0, 1, 2]]), np.array([1 / 6]), 0.5)
    >>> W.toarray().ravel().tolist()
    [1.0, 1.0, 1.0, 1.0]
    """
    tets = np.asarray(tets, dtype=np.int64)
    return _operator(rest, tets, vol, radius, rows, rest[tets].mean(axis=1))


def _operator(rest: np.ndarray, tets: np.ndarray, vol: np.ndarray, radius: float, rows: np.ndarray | None,
              centroids: np.ndarray) -> sp.csr_matrix:
    """:func:`averaging_operator` with the elements' rest ``centroids`` given (``tets`` int64)."""
    n, m = len(rest), len(tets)
    rows = np.arange(n) if rows is None else np.asarray(rows, dtype=np.int64)
    k = len(rows)
    local = np.full(n, -1, dtype=np.int64)
    local[rows] = np.arange(k)
    e_of, i_of = np.nonzero(local[tets] >= 0)  # star entries of the wanted rows
    star = sp.csr_matrix((np.ones(e_of.size), (local[tets[e_of, i_of]], e_of)), shape=(k, m))
    near = cKDTree(rest[rows]).sparse_distance_matrix(cKDTree(centroids), radius, output_type="coo_matrix")
    allowed = (star + sp.csr_matrix((np.ones(near.nnz), (near.row, near.col)), shape=(k, m))) > 0
    adj = face_adjacency(tets)
    e, f = np.nonzero(adj >= 0)
    A = sp.csr_matrix((np.ones(e.size), (e, adj[e, f])), shape=(m, m))
    reach = star > 0
    while True:  # grow each node's set by face neighbours inside the ball: about r/h rounds
        grown = (reach + reach @ A).multiply(allowed) > 0
        if grown.nnz == reach.nnz:
            break
        reach = grown
    W = sp.csr_matrix(reach, dtype=float).multiply(np.asarray(vol, dtype=float)[None, :]).tocsr()
    total = np.asarray(W.sum(axis=1)).ravel()
    scale = np.divide(1.0, total, out=np.zeros_like(total), where=total > 0)
    return sp.csr_matrix(sp.diags(scale) @ W)


def update_rows(W: sp.csr_matrix, rest: np.ndarray, tets: np.ndarray, vol: np.ndarray, radius: float,
                changed_nodes: np.ndarray) -> tuple[sp.csr_matrix, int]:
    """The operator after a mesh change, recomputing only the rows the change can reach.

    A node's set depends only on elements whose centroid lies within the
    radius of it and on the faces between them, so a change of elements that
    use ``changed_nodes`` can reach only nodes within ``radius + d`` of those
    nodes, with ``d`` the largest rest distance from an element's centroid to
    its nodes. Old rows are kept for every other node (element indices of
    unchanged elements are stable: new elements are appended); new nodes and
    new element columns are added.

    Returns
    -------
    (csr_matrix, int)
        The operator ``(n, m)`` and the number of rows recomputed.
    """
    tets = np.asarray(tets, dtype=np.int64)
    n, m = len(rest), len(tets)
    centroids = rest[tets].mean(axis=1)  # computed once: the reach d here, the candidates in _operator
    d = float(np.sqrt(((rest[tets] - centroids[:, None, :]) ** 2).sum(axis=-1)).max())
    src = np.unique(np.asarray(changed_nodes, dtype=np.int64))
    hits = cKDTree(rest).query_ball_point(rest[src], radius + d, return_sorted=False) if src.size else []
    rows = np.unique(np.concatenate([np.arange(W.shape[0], n)] + [np.asarray(h, dtype=np.int64) for h in hits]))
    old = W.copy()
    old.resize((n, m))
    keep = np.ones(n, dtype=bool)
    keep[rows] = False
    old = sp.csr_matrix(sp.diags(keep.astype(float)) @ old)
    new = _operator(rest, tets, vol, radius, rows, centroids)
    P = sp.csr_matrix((np.ones(rows.size), (rows, np.arange(rows.size))), shape=(n, rows.size))
    out = (old + P @ new).tocsr()
    out.eliminate_zeros()
    return out, int(rows.size)


def averaged_stress(W: sp.csr_matrix, F: np.ndarray, stress: np.ndarray) -> np.ndarray:
    """The averaged Cauchy stress ``(n, 3, 3)`` of every node.

    ``sigma_c = F S F^T / J`` per element (:func:`ductile.element.cauchy_stress`
    of the paper's stress ``sigma = 2 S``), averaged with the weights ``W`` of
    :func:`averaging_operator`.
    """
    sc = el.cauchy_stress(F, stress)
    return np.asarray(W @ sc.reshape(len(sc), 9)).reshape(-1, 3, 3)
