"""Element kernels: one pure, batched function per formula of docs/method.md §4-§5.

Every function here works on stacks of elements. Conventions:

* ``rest`` and ``positions`` are ``(m, 4, 3)`` arrays: node ``i`` of element
  ``e`` has rest (material) coordinates ``rest[e, i]`` and world position
  ``positions[e, i]``.  Velocities use the same layout.
* ``B`` is the ``(m, 4, 3)`` shape-gradient block ``beta[:, :, 0:3]``
  (docs/method.md §4.1).  ``F = P @ B`` with ``P`` the 3x4 matrix of positions.
* Tensors are ``(m, 3, 3)``; nodal forces are ``(m, 4, 3)`` (the force element
  ``e`` exerts on its local node ``i``).

Strain follows the papers' convention, ``eps = F^T F - I``, which is **twice**
the Green-Lagrange strain.  ``sigma`` is the paper's material-frame stress;
its elastic part is twice the second Piola-Kirchhoff stress of
St. Venant-Kirchhoff (docs/method.md §3.2).  No function loops over elements in
Python.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix

from .errors import InputError
from .backends.numpy_driver import eigh as _eigh
from .backends.numpy_driver import largest_eigenvalues as _lmax
from .backends.numpy_driver import max_abs
from .backends.numpy_driver import min_heights as _min_heights
from .kernels import eigen as kq
from .kernels import elastic as ke
from .kernels import geometry as kg
from .kernels import ops
from .kernels import separation as ksep

__all__ = [
    "max_abs",
    "largest_eigenvalues",
    "zero_force_tolerance",
    "edge_matrix",
    "signed_volumes",
    "shape_gradients",
    "beta_matrices",
    "deformation_gradient",
    "strain",
    "strain_rate",
    "elastic_stress",
    "viscous_stress",
    "second_piola_kirchhoff",
    "cauchy_stress",
    "elastic_energy_density",
    "elastic_energy",
    "outer_over_norm",
    "split_stress",
    "nodal_forces",
    "scatter",
    "NodeScatter",
    "symmetric_eigh",
    "separation_tensors",
    "largest_eigenpairs",
    "face_area_vectors",
    "projected_star_areas",
    "min_heights",
    "quality",
]

_I3 = np.eye(3)


def edge_matrix(x: np.ndarray) -> np.ndarray:
    """Edge matrices ``D = [x1-x0, x2-x0, x3-x0]`` (edges as columns).

    Parameters
    ----------
    x : (m, 4, 3) array
        Node coordinates per element.

    Returns
    -------
    (m, 3, 3) array
        ``D[e, :, k]`` is the edge from node 0 to node ``k+1``.
    """
    x = np.asarray(x)
    return np.swapaxes(x[:, 1:, :] - x[:, :1, :], 1, 2)


def signed_volumes(x: np.ndarray) -> np.ndarray:
    """Signed volumes ``det(D) / 6`` of a stack of tetrahedra.

    Parameters
    ----------
    x : (m, 4, 3) array
        Node coordinates per element.

    Returns
    -------
    (m,) array
        Positive for positively oriented elements.
    """
    return np.linalg.det(edge_matrix(x)) / 6.0


def shape_gradients(rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape-function gradients ``B = beta[:, 0:3]`` and rest volumes.

    Rows 2-4 of ``B`` are the rows of ``inv(Dm)``, row 1 is minus their sum
    (docs/method.md §4.2): better conditioned than inverting the 4x4 matrix.

    Parameters
    ----------
    rest : (m, 4, 3) array
        Rest (material) coordinates per element.

    Returns
    -------
    B : (m, 4, 3) array
        ``B[e, i, :]`` is the gradient of node ``i``'s barycentric
        coordinate with respect to material coordinates.
    vol : (m,) array
        Rest volume ``|det Dm| / 6``.
    """
    Dm = edge_matrix(rest)
    inv = np.linalg.inv(Dm)
    B = np.empty(rest.shape[:-2] + (4, 3), dtype=inv.dtype)
    B[:, 1:, :] = inv
    B[:, 0, :] = -inv.sum(axis=1)
    vol = np.abs(np.linalg.det(Dm)) / 6.0
    return B, vol


def beta_matrices(rest: np.ndarray) -> np.ndarray:
    """The paper's 4x4 ``beta = inv([[m1 m2 m3 m4], [1 1 1 1]])``.

    Computed from :func:`shape_gradients`; column 4 holds the barycentric
    coordinates of the material origin, so ``beta @ [m; 1] = I``.

    Parameters
    ----------
    rest : (m, 4, 3) array
        Rest coordinates per element.

    Returns
    -------
    (m, 4, 4) array
    """
    B, _ = shape_gradients(rest)
    beta = np.empty(rest.shape[:-2] + (4, 4), dtype=B.dtype)
    beta[:, :, :3] = B
    # lambda_i(a) = B_i . a + c_i with lambda_i(m_j) = delta_ij; sum c_i = 1.
    c = -np.einsum("eij,ej->ei", B[:, 1:, :], rest[:, 0, :])
    beta[:, 1:, 3] = c
    beta[:, 0, 3] = 1.0 - c.sum(axis=1)
    return beta


def deformation_gradient(x: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``F = P @ B`` (or ``Fdot = V @ B`` when given velocities):
    :func:`ductile.kernels.geometry.deformation_gradient` on the stack.

    Parameters
    ----------
    x : (m, 4, 3) array
        World positions (or velocities) per element.
    B : (m, 4, 3) array
        Shape gradients from :func:`shape_gradients`.

    Returns
    -------
    (m, 3, 3) array
        ``F[e, a, b] = sum_i x[e, i, a] B[e, i, b]``.
    """
    dt = _real_or_complex(x, B)
    x, B = np.broadcast_arrays(np.asarray(x, dtype=dt), np.asarray(B, dtype=dt))
    lead = x.shape[:-2]
    xs, Bs = x.reshape(-1, 4, 3), B.reshape(-1, 4, 3)
    out = np.empty((len(xs), 3, 3), dtype=dt)
    with ops.ieee():
        kg.deformation_gradient(xs.transpose(2, 1, 0), _cf(Bs), _cf(out))
    return out.reshape(lead + (3, 3))


def strain(F: np.ndarray) -> np.ndarray:
    """Paper strain ``eps = F^T F - I`` (twice the Green-Lagrange strain): :func:`ductile.kernels.geometry.strain`."""
    lead = np.shape(F)[:-2]
    F, out = _tensors(F)
    with ops.ieee():
        kg.strain(_cf(F), _cf(out))
    return out.reshape(lead + (3, 3))


def strain_rate(F: np.ndarray, Fdot: np.ndarray) -> np.ndarray:
    """Strain rate ``nu = F^T Fdot + Fdot^T F``: :func:`ductile.kernels.geometry.strain_rate`."""
    F, Fd = _tensors(F)[0], _tensors(Fdot)[0]
    out = np.empty(F.shape, dtype=_real_or_complex(F, Fd))
    with ops.ieee():
        kg.strain_rate(_cf(F), _cf(Fd), _cf(out))
    return out


def _real_or_complex(*a: np.ndarray) -> np.dtype:
    """float64, or complex128 when an input is complex (the complex-step derivatives of the tests)."""
    return np.result_type(*a, np.float64)


def _tensors(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``t`` as a float64 (or complex) ``(m, 3, 3)`` stack and an output array of that shape."""
    t = np.asarray(t)
    t = t.astype(_real_or_complex(t), copy=False).reshape(-1, 3, 3)
    return t, np.empty(t.shape, dtype=t.dtype)


def _cf(a: np.ndarray) -> np.ndarray:
    """Component-first view (:func:`ductile.backends.numpy_driver.cf`)."""
    return np.moveaxis(a, 0, -1)


def elastic_stress(eps: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """``sigma_e = lam tr(eps) I + 2 mu eps`` (paper convention): :func:`ductile.kernels.elastic.svk_stress`."""
    e, out = _tensors(eps)
    with ops.ieee():
        ke.svk_stress(_cf(e), lam, mu, _cf(out))
    return out.reshape(np.shape(eps))


def viscous_stress(nu: np.ndarray, phi: float, psi: float) -> np.ndarray:
    """``sigma_v = phi tr(nu) I + 2 psi nu``: :func:`ductile.kernels.elastic.add_viscous_stress` on zero."""
    n, _ = _tensors(nu)
    out = np.zeros(n.shape, dtype=n.dtype)
    with ops.ieee():
        ke.add_viscous_stress(_cf(n), phi, psi, _cf(out))
    return out.reshape(np.shape(nu))


def second_piola_kirchhoff(sigma: np.ndarray) -> np.ndarray:
    """Second Piola-Kirchhoff stress ``S = sigma / 2`` of the paper's sigma."""
    return 0.5 * sigma


def cauchy_stress(F: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Cauchy stress ``F S F^T / det F`` with ``S = sigma / 2``.

    Returns NaN for elements with ``det F <= 0`` (inverted), which callers
    must detect and report rather than display.
    """
    J = np.linalg.det(F)
    S = 0.5 * sigma
    T = np.einsum("eab,ebc,edc->ead", F, S, F)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = T / J[:, None, None]
    out[J <= 0] = np.nan
    return out


def elastic_energy_density(eps: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """Energy per rest volume ``lam/8 tr(eps)^2 + mu/4 eps:eps``: :func:`ductile.kernels.elastic.elastic_energy_density`."""
    e, _ = _tensors(eps)
    with ops.ieee():
        return np.asarray(ke.elastic_energy_density(_cf(e), lam, mu)).reshape(np.shape(eps)[:-2])


def elastic_energy(eps: np.ndarray, vol: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """Element elastic energy ``W = vol (lam/8 tr(eps)^2 + mu/4 eps:eps)``."""
    return vol * elastic_energy_density(eps, lam, mu)


def outer_over_norm(a: np.ndarray, atol: float | np.ndarray = 0.0) -> np.ndarray:
    """``m(a) = a a^T / |a|``, and 0 where ``|a| <= atol`` (a non-finite ``a`` gives non-finite ``m``):
    :func:`ductile.kernels.separation.outer_over_norm`.

    Parameters
    ----------
    a : (..., 3) array
    atol : float or array broadcastable to ``a.shape[:-1]``
        Vectors not longer than this count as zero (pass a tolerance relative
        to the typical magnitude, e.g. ``1e-14 * scale``).

    Returns
    -------
    (..., 3, 3) array
    """
    a = np.asarray(a, dtype=np.float64)
    flat = a.reshape(-1, 3)
    tol = np.broadcast_to(np.asarray(atol, dtype=np.float64), a.shape[:-1]).reshape(-1)
    out = np.empty((len(flat), 3, 3))
    with ops.ieee():
        ksep.outer_over_norm(_cf(flat), tol, _cf(out))
    return out.reshape(a.shape[:-1] + (3, 3))


def symmetric_eigh(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and unit eigenvectors of the symmetric parts of 3x3 blocks.

    The closed form :func:`ductile.kernels.eigen.closed_form_eigh` (docs/method.md §5.2 Tensile
    and compressive stress), with the fallback rule :func:`ductile.kernels.eigen.fallback_eigh`
    on the blocks it does not trust (a repeated eigenvalue, a nearly isotropic block, non-finite
    input: NaN), through :func:`ductile.backends.numpy_driver.eigh`.

    Parameters
    ----------
    t : (..., 3, 3) array

    Returns
    -------
    w : (..., 3) array
        Ascending eigenvalues of ``(t + t^T) / 2``.
    v : (..., 3, 3) array
        ``v[..., :, k]`` is the unit eigenvector of ``w[..., k]``.
    """
    t = np.asarray(t, dtype=np.float64)
    lead = t.shape[:-2]
    a = t.reshape(-1, 3, 3)
    a = 0.5 * (a + np.swapaxes(a, 1, 2))
    w, v = np.empty(a.shape[:1] + (3,)), np.empty(a.shape)
    if len(a):
        _eigh(_cf(a), _cf(w), _cf(v))
    return w.reshape(lead + (3,)), v.reshape(lead + (3, 3))


def largest_eigenvalues(t: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric 3x3 block (eigenvalues only).

    The trigonometric root :func:`ductile.kernels.eigen.largest_eigenvalue` on the block divided
    by its largest absolute entry, and the fallback rule :func:`ductile.kernels.eigen.fallback_eigh`
    (on that scaled block) where it is not trusted: ``1 + r < 1e-4`` (a nearly double largest
    root, e.g. a uniaxial compression, where ``acos`` turns the rounding of ``r`` into an error
    of about ``u / sqrt(1 + r)``) or a non-finite result (NaN for a non-finite block). The
    others are within about ``3e-14 (|q| + p)`` of :func:`numpy.linalg.eigvalsh`. Used where
    only ``lambda_max`` is needed (the stable-step bounds, docs/method.md §10.8).

    Parameters
    ----------
    t : (..., 3, 3) array
        Symmetric blocks.

    Returns
    -------
    (...) array
        NaN for a block with a non-finite entry.
    """
    t = np.asarray(t, dtype=np.float64)
    lead = t.shape[:-2]
    a = t.reshape(-1, 3, 3)
    return _lmax(_cf(a)).reshape(lead) if len(a) else np.zeros(lead)


def split_stress(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tensile / compressive split of a symmetric stress (docs/method.md §5.2):
    :func:`ductile.kernels.eigen.split_stress` of the eigenpairs of :func:`symmetric_eigh`.

    ``sigma+ = sum_i max(0, v_i) n_i n_i^T``, ``sigma- = sum_i min(0, v_i) n_i n_i^T``.

    Returns
    -------
    sigma_plus, sigma_minus : (m, 3, 3) arrays
    """
    w, n = symmetric_eigh(sigma)
    w, n = w.reshape(-1, 3), n.reshape(-1, 3, 3)
    plus, minus = np.empty(n.shape), np.empty(n.shape)
    with ops.ieee():
        kq.split_stress(_cf(w), _cf(n), _cf(plus), _cf(minus))
    return plus.reshape(np.shape(sigma)), minus.reshape(np.shape(sigma))


def nodal_forces(F: np.ndarray, sigma: np.ndarray, B: np.ndarray, vol: np.ndarray) -> np.ndarray:
    """Forces an element exerts on its nodes (docs/method.md §4.7): :func:`ductile.kernels.elastic.nodal_forces`.

    ``f (3x4) = -(vol/2) P B sigma B^T = -(vol/2) F sigma B^T``.

    Returns
    -------
    (m, 4, 3) array
        ``f[e, i, :]`` is the force element ``e`` puts on its node ``i``.
    """
    dt = _real_or_complex(F, sigma, B, vol)
    F, S = _tensors(F)[0].astype(dt, copy=False), _tensors(sigma)[0].astype(dt, copy=False)
    B = np.asarray(B, dtype=dt).reshape(-1, 4, 3)
    G, out = np.empty(S.shape, dtype=dt), np.empty((len(F), 4, 3), dtype=dt)
    with ops.ieee():
        ke.nodal_forces(_cf(F), _cf(S), _cf(B), np.asarray(vol, dtype=dt), _cf(G), _cf(out))
    return out


class NodeScatter:
    """Precomputed scatter of per-element nodal values onto the nodes.

    The sparse ``(n_nodes, 4 m)`` 0/1 matrix ``S`` with ``S[tets[e, i], 4 e + i]
    = 1`` (CSR); scattering is ``S @ values.reshape(4 m, -1)``. Build it once
    per mesh (the simulation rebuilds it when the mesh changes).

    Parameters
    ----------
    tets : (m, 4) int array
    n_nodes : int
    """

    def __init__(self, tets: np.ndarray, n_nodes: int) -> None:
        tets = np.asarray(tets)
        m = len(tets)
        self.n_nodes = int(n_nodes)
        self.n_elements = m
        self.matrix = csr_matrix((np.ones(4 * m), (tets.ravel(), np.arange(4 * m))), shape=(self.n_nodes, 4 * m))

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Sum ``values`` (m, 4, ...) into ``(n_nodes, ...)``."""
        values = np.asarray(values)
        tail = values.shape[2:]
        out = self.matrix @ values.reshape(4 * self.n_elements, -1)
        return np.asarray(out, dtype=np.result_type(values, np.float64)).reshape((self.n_nodes,) + tail)

    def separation_eigenpairs(self, f_plus: np.ndarray, f_minus: np.ndarray, rtol: float = 1e-14,
                              scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Largest eigenpair of every node's separation tensor: :func:`separation_tensors` with this
        operator, then :func:`largest_eigenpairs` (``rtol``, ``scale`` as there)."""
        zeta = separation_tensors(f_plus, f_minus, None, self.n_nodes, rtol=rtol, scatter_op=self, scale=scale)
        return largest_eigenpairs(zeta)


def scatter(values: np.ndarray, tets: np.ndarray, n_nodes: int) -> np.ndarray:
    """Sum per-element nodal values into global nodes.

    Parameters
    ----------
    values : (m, 4, ...) array
        Per-element, per-local-node values (forces, tensors, masses).
    tets : (m, 4) int array
        Connectivity.
    n_nodes : int

    Returns
    -------
    (n_nodes, ...) array

    See Also
    --------
    NodeScatter : the same sum with the operator built once per mesh.
    """
    values = np.asarray(values)
    tail = values.shape[2:]
    flat = values.reshape(values.shape[0] * 4, -1)
    idx = np.asarray(tets).ravel()
    out = np.empty((n_nodes, flat.shape[1]), dtype=np.result_type(values, np.float64))
    for c in range(flat.shape[1]):  # loop over components (<= 9), not elements
        out[:, c] = np.bincount(idx, weights=flat[:, c], minlength=n_nodes)
    return out.reshape((n_nodes,) + tail)


def zero_force_tolerance(f_plus: np.ndarray, f_minus: np.ndarray, rtol: float = 1e-14,
                         scale: float | None = None) -> float:
    """Length below which a force counts as zero in ``m(.)`` of the separation tensor.

    ``rtol`` times the largest force entry (``scale`` when the caller has it, else
    :func:`max_abs` of both force sets). A non-finite force makes that scale
    non-finite; then the tolerance is 0, so no force counts as zero by size and
    the non-finite one reaches its node's eigenvalue, where the check names the node.
    """
    scale = max_abs(f_plus, f_minus) if scale is None else scale
    return rtol * scale if math.isfinite(scale) else 0.0


def separation_tensors(
    f_plus: np.ndarray,
    f_minus: np.ndarray,
    tets: np.ndarray | None,
    n_nodes: int,
    rtol: float = 1e-14,
    scatter_op: NodeScatter | None = None,
    scale: float | None = None,
) -> np.ndarray:
    """Per-node separation tensor zeta (docs/method.md §5.4).

    ``zeta = 1/2 (-m(F+) + sum_e m(f+_e) + m(F-) - sum_e m(f-_e))`` with
    ``F+-`` the summed tensile / compressive forces on the node.

    Parameters
    ----------
    f_plus, f_minus : (m, 4, 3) arrays
        Tensile and compressive element forces.
    tets : (m, 4) int array, or None with ``scatter_op``
    n_nodes : int
    rtol : float
        A force counts as zero in ``m(.)`` when shorter than ``rtol`` times
        the largest element force in the batch.
    scatter_op : NodeScatter, optional
        The mesh's scatter operator (built here if not given).
    scale : float, optional
        ``max_abs(f_plus, f_minus)`` when the caller has it already.

    Returns
    -------
    (n_nodes, 3, 3) array
    """
    atol = zero_force_tolerance(f_plus, f_minus, rtol, scale)
    if scatter_op is not None:
        op = scatter_op
    elif tets is not None:
        op = NodeScatter(tets, n_nodes)
    else:
        raise InputError("separation_tensors needs the connectivity or a scatter operator")
    m_minus, m_plus = outer_over_norm(op(f_minus), atol), outer_over_norm(op(f_plus), atol)
    sum_plus, sum_minus = op(outer_over_norm(f_plus, atol)), op(outer_over_norm(f_minus, atol))
    zeta = np.empty((op.n_nodes, 3, 3))
    with ops.ieee():
        ksep.separation_tensor(_cf(m_minus), _cf(m_plus), _cf(sum_plus), _cf(sum_minus), _cf(zeta))
    return zeta


def largest_eigenpairs(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest eigenvalue and its unit eigenvector for symmetric 3x3 tensors.

    The eigenvector's sign is fixed deterministically (project rule): its
    component of largest magnitude is positive (ties: lowest axis).

    Returns
    -------
    values : (n,) array
    vectors : (n, 3) array
    """
    w, v = symmetric_eigh(t)
    val = w[..., -1]
    vec = v[..., :, -1]
    k = np.argmax(np.abs(vec), axis=-1)
    s = np.take_along_axis(vec, k[..., None], axis=-1)[..., 0]
    vec = vec * np.where(s < 0, -1.0, 1.0)[..., None]
    return val, vec


_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


# local nodes of the face opposite each node, ordered so that the area vector points out of the element
# for a positively oriented tetrahedron
_OPPOSITE = np.array([[1, 3, 2], [0, 2, 3], [0, 3, 1], [0, 1, 2]])


def face_area_vectors(x: np.ndarray) -> np.ndarray:
    """Area vectors of the face opposite each node (docs/method.md §16).

    ``a[e, i] = 1/2 (x_k - x_j) x (x_l - x_j)`` for the face ``(j, k, l)``
    opposite node ``i``: length = face area, direction = outward normal for a
    positively oriented element (inward for an inverted one; the stress
    criterion uses only ``|a . n|``). In world positions these are the ``a_i``
    of Nanson's formula, ``f_i = sigma_c a_i / 3``.

    Parameters
    ----------
    x : (m, 4, 3) array
        Node coordinates per element.

    Returns
    -------
    (m, 4, 3) array
    """
    return triangle_area_vectors(np.asarray(x)[:, _OPPOSITE, :])  # (m, 4 faces, 3 face nodes, 3)


def triangle_area_vectors(p: np.ndarray) -> np.ndarray:
    """Area vectors ``1/2 (p1 - p0) x (p2 - p0)`` of triangles (length = area).

    Parameters
    ----------
    p : (..., 3, 3) array
        Triangle vertices (last-but-one axis) and their coordinates.

    Returns
    -------
    (..., 3) array
        Normal by the right-hand rule of the vertex order.
    """
    return 0.5 * np.cross(p[..., 1, :] - p[..., 0, :], p[..., 2, :] - p[..., 0, :])


def projected_star_areas(x: np.ndarray, tets: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """``A_proj(n) = 1/2 sum_{e ni node} |a_e . n_node|`` for every node (docs/method.md §16).

    The projected area, on the plane with normal ``n_node``, of the faces
    opposite the node in its elements (the boundary of the node's star).

    Parameters
    ----------
    x : (m, 4, 3) array
        World positions per element.
    tets : (m, 4) int array
    normals : (n, 3) array
        One unit direction per node.

    Returns
    -------
    (n,) array
    """
    a = face_area_vectors(x)
    dots = np.abs(np.einsum("eia,eia->ei", a, np.asarray(normals)[tets]))
    return 0.5 * np.bincount(np.asarray(tets).ravel(), weights=dots.ravel(), minlength=len(normals))


def min_heights(x: np.ndarray) -> np.ndarray:
    """Smallest altitude of each tetrahedron: ``3 |V| / (largest face area)``.

    Slivers have long edges but tiny heights; the explicit stable step is
    bounded by this height, not by the shortest edge (docs/method.md §10.9).
    :func:`ductile.kernels.stability.min_height` of each element.
    """
    return _min_heights(np.asarray(x, dtype=np.float64).transpose(2, 1, 0))


_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def quality(x: np.ndarray) -> np.ndarray:
    """Element quality: signed volume over the cube of the longest edge.

    Normalised so that the regular tetrahedron scores 1 (its value is
    ``1 / (6 sqrt 2)`` before normalisation). Slivers and needles approach 0;
    inverted elements are negative.
    """
    return volumes_and_quality(x)[1]


def volumes_and_quality(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(signed_volumes(x), quality(x))`` from one determinant per element, bitwise the two functions'
    values (``x``: (m, 4, 3) node coordinates per element)."""
    vol = signed_volumes(x)
    e = x[:, _EDGES[:, 1]] - x[:, _EDGES[:, 0]]
    lmax = np.linalg.norm(e, axis=-1).max(axis=1)
    return vol, vol / lmax**3 * (6.0 * np.sqrt(2.0))
