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
#: Elements per chunk of the component-wise kernels (temporaries stay in cache).
_CHUNK = 4096
#: A pair of eigenvalues closer than this (relative) counts as repeated in :func:`symmetric_eigh`.
_PAIR_RTOL = 1e-6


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
    """``F = P @ B`` (or ``Fdot = V @ B`` when given velocities).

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
    # matmul on stacks of small matrices: ~5x faster than einsum for these shapes
    return np.matmul(np.swapaxes(x, 1, 2), B)


_DIAG = (slice(None), [0, 1, 2], [0, 1, 2])


def strain(F: np.ndarray) -> np.ndarray:
    """Paper strain ``eps = F^T F - I`` (twice the Green-Lagrange strain)."""
    eps = np.matmul(np.swapaxes(F, 1, 2), F)
    eps[_DIAG] -= 1.0
    return eps


def strain_rate(F: np.ndarray, Fdot: np.ndarray) -> np.ndarray:
    """Strain rate ``nu = F^T Fdot + Fdot^T F`` (time derivative of eps)."""
    A = np.matmul(np.swapaxes(F, 1, 2), Fdot)
    A += np.swapaxes(A, 1, 2).copy()
    return A


def _isotropic(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """``a tr(t) I + 2 b t`` (one new array, the diagonal updated in place)."""
    out = (2.0 * b) * t
    out[_DIAG] += (a * np.trace(t, axis1=1, axis2=2))[:, None]
    return out


def elastic_stress(eps: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """``sigma_e = lam tr(eps) I + 2 mu eps`` (paper convention)."""
    return _isotropic(eps, lam, mu)


def viscous_stress(nu: np.ndarray, phi: float, psi: float) -> np.ndarray:
    """``sigma_v = phi tr(nu) I + 2 psi nu``."""
    return _isotropic(nu, phi, psi)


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
    """Energy per rest volume ``lam/8 tr(eps)^2 + mu/4 eps:eps``."""
    tr = np.trace(eps, axis1=1, axis2=2)
    return lam / 8.0 * tr**2 + mu / 4.0 * np.einsum("eab,eab->e", eps, eps)


def elastic_energy(eps: np.ndarray, vol: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """Element elastic energy ``W = vol (lam/8 tr(eps)^2 + mu/4 eps:eps)``."""
    return vol * elastic_energy_density(eps, lam, mu)


def outer_over_norm(a: np.ndarray, atol: float | np.ndarray = 0.0) -> np.ndarray:
    """``m(a) = a a^T / |a|``, and 0 where ``|a| <= atol`` (a non-finite ``a`` gives non-finite ``m``).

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
    a = np.asarray(a)
    n = np.linalg.norm(a, axis=-1)
    keep = ~(n <= atol)  # a NaN norm is kept: the NaN must reach the eigenvalue check
    safe = np.where(keep, n, 1.0)
    out = a[..., :, None] * a[..., None, :] / safe[..., None, None]
    return np.where(keep[..., None, None], out, 0.0)


def _half_angle(half: np.ndarray, c01: np.ndarray, rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos t, sin t`` of the rotation ``t = atan2(c01, half) / 2`` of a 2x2 symmetric block, without trigonometry.

    With ``rad = hypot(half, c01)``: the larger of the two is ``sqrt((rad + |half|) / (2 rad))``
    (no cancellation), the smaller ``c01 / (2 rad big)``; ``cos t >= 0`` as for the angle in
    ``(-pi/2, pi/2]``. Rows with ``rad = 0`` give NaN (their pair is repeated: the caller's fallback).
    """
    big = np.sqrt((rad + np.abs(half)) / (2.0 * rad))
    small = c01 / (2.0 * rad * big)
    pos = half >= 0
    return np.where(pos, big, np.abs(small)), np.where(pos, small, np.copysign(big, c01))


def _closed_form_eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form eigenpairs of symmetric ``(m, 3, 3)`` blocks (see :func:`symmetric_eigh`).

    Component arithmetic on ``(m,)`` arrays. Returns ascending eigenvalues
    ``(m, 3)``, eigenvectors as columns ``(m, 3, 3)`` and the mask of rows
    where the closed form is not trusted.
    """
    a00, a11, a22 = a[:, 0, 0].copy(), a[:, 1, 1].copy(), a[:, 2, 2].copy()
    a01, a02, a12 = a[:, 0, 1].copy(), a[:, 0, 2].copy(), a[:, 1, 2].copy()
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = np.clip(det / (2.0 * p ** 3), -1.0, 1.0)
    phi = np.arccos(np.where(p > 0, r, 0.0)) / 3.0
    # the eigenvalue farthest from the other two: the largest for r >= 0, else the smallest
    top = r >= 0
    iso = q + 2.0 * p * np.cos(np.where(top, phi, phi + 2.0 * np.pi / 3.0))
    # its eigenvector: the longest cross product of two rows of M = A - iso I
    m00, m11, m22 = a00 - iso, a11 - iso, a22 - iso
    cx = (a01 * a12 - a02 * m11, a01 * m22 - a02 * a12, m11 * m22 - a12 * a12)
    cy = (a02 * a01 - m00 * a12, a02 * a02 - m00 * m22, a12 * a02 - a01 * m22)
    cz = (m00 * m11 - a01 * a01, m00 * a12 - a01 * a02, a01 * a12 - m11 * a02)
    c2 = [cx[i] * cx[i] + cy[i] * cy[i] + cz[i] * cz[i] for i in range(3)]
    k0 = (c2[0] >= c2[1]) & (c2[0] >= c2[2])
    k1 = ~k0 & (c2[1] >= c2[2])
    best = np.where(k0, c2[0], np.where(k1, c2[1], c2[2]))
    mn2 = m00 * m00 + m11 * m11 + m22 * m22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    # untrusted: rank of M below 2 to working precision (a repeated eigenvalue:
    # the deflated direction is not determined), a nearly isotropic block, or
    # non-finite entries
    bad = ~(best > (1e-6 * mn2) ** 2) | ~(p > 1e-10 * np.abs(q)) | ~np.isfinite(best)
    inv = 1.0 / np.sqrt(np.where(bad, 1.0, best))
    nx = np.where(k0, cx[0], np.where(k1, cx[1], cx[2])) * inv
    ny = np.where(k0, cy[0], np.where(k1, cy[1], cy[2])) * inv
    nz = np.where(k0, cz[0], np.where(k1, cz[1], cz[2])) * inv
    # orthonormal (u, w) spanning the complement of n: Gram-Schmidt of the axis least along n
    ax, ay, az = np.abs(nx), np.abs(ny), np.abs(nz)
    j0 = (ax <= ay) & (ax <= az)
    j1 = ~j0 & (ay <= az)
    nj = np.where(j0, nx, np.where(j1, ny, nz))
    ux, uy, uz = j0 - nj * nx, j1 - nj * ny, (~j0 & ~j1) - nj * nz
    un = 1.0 / np.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux * un, uy * un, uz * un
    wx, wy, wz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
    # the 2x2 block [u w]^T A [u w], solved in closed form (stable for any gap)
    Aux, Auy, Auz = a00 * ux + a01 * uy + a02 * uz, a01 * ux + a11 * uy + a12 * uz, a02 * ux + a12 * uy + a22 * uz
    Awx, Awy, Awz = a00 * wx + a01 * wy + a02 * wz, a01 * wx + a11 * wy + a12 * wz, a02 * wx + a12 * wy + a22 * wz
    c00 = ux * Aux + uy * Auy + uz * Auz
    c11 = wx * Awx + wy * Awy + wz * Awz
    c01 = ux * Awx + uy * Awy + uz * Awz
    half, mean = 0.5 * (c00 - c11), 0.5 * (c00 + c11)
    rad = np.hypot(half, c01)
    cs, sn = _half_angle(half, c01, rad)
    # a nearly repeated pair: its eigenvectors are not determined by the data and another
    # implementation's choice is as good; take numpy's (the reference path's choice before)
    bad |= ~(2.0 * rad > _PAIR_RTOL * (np.abs(mean) + rad + np.abs(iso)))
    # Rayleigh quotient of n: the isolated eigenvalue to rounding
    lam = (nx * (a00 * nx + a01 * ny + a02 * nz) + ny * (a01 * nx + a11 * ny + a12 * nz)
           + nz * (a02 * nx + a12 * ny + a22 * nz))
    # ascending order: (pair low, pair high, n) when n is the largest, else (n, pair low, pair high)
    m = len(a)
    vals = np.empty((m, 3))
    vecs = np.empty((m, 3, 3))
    lo = (mean - rad, cs * wx - sn * ux, cs * wy - sn * uy, cs * wz - sn * uz)
    hi = (mean + rad, cs * ux + sn * wx, cs * uy + sn * wy, cs * uz + sn * wz)
    iso_pair = (lam, nx, ny, nz)
    for i, (c0, c1, c2) in enumerate(zip(lo, hi, iso_pair)):
        col = (vals[:, 0], vals[:, 1], vals[:, 2]) if i == 0 else (vecs[:, i - 1, 0], vecs[:, i - 1, 1],
                                                                    vecs[:, i - 1, 2])
        col[0][...] = np.where(top, c0, c2)
        col[1][...] = np.where(top, c1, c0)
        col[2][...] = np.where(top, c2, c1)
    return vals, vecs, bad


def symmetric_eigh(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and unit eigenvectors of the symmetric parts of 3x3 blocks.

    A batched closed form (docs/method.md §5.2 Tensile and compressive stress):
    the eigenvalue farthest from the other two from the trigonometric
    solution of the characteristic cubic, its eigenvector as the longest
    cross product of two rows of ``A - lambda I``, its value again as the
    Rayleigh quotient, and the remaining pair from the 2x2 block of ``A`` on
    the orthogonal complement (``hypot`` and half-angle square roots: stable however
    close the pair is). Rows where this is not trusted (a repeated eigenvalue
    makes the deflated direction undetermined, a nearly isotropic block,
    non-finite input) are recomputed with :func:`numpy.linalg.eigh`.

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
    if len(a) == 0:
        return np.zeros(lead + (3,)), np.zeros(lead + (3, 3))
    w = np.empty(a.shape[:1] + (3,))
    v = np.empty(a.shape)
    bad = np.empty(len(a), dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(0, len(a), _CHUNK):  # chunks that stay in cache: ~2x faster than one pass
            w[i:i + _CHUNK], v[i:i + _CHUNK], bad[i:i + _CHUNK] = _closed_form_eigh(a[i:i + _CHUNK])
    if bad.any():
        idx = np.flatnonzero(bad)
        fin = np.isfinite(a[idx]).all(axis=(1, 2))
        w[idx], v[idx] = np.nan, np.nan
        if fin.any():
            w[idx[fin]], v[idx[fin]] = np.linalg.eigh(a[idx[fin]])
    return w.reshape(lead + (3,)), v.reshape(lead + (3, 3))


#: ``r`` below ``-1 + _DOUBLE_TOP``: the largest eigenvalue is (nearly) double, where ``acos``
#: amplifies the rounding of ``r`` to about ``u / sqrt(1 + r)`` (half the digits at ``r = -1``).
_DOUBLE_TOP = 1e-4


def largest_eigenvalues(t: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric 3x3 block (eigenvalues only).

    The trigonometric solution of the characteristic cubic, ``q + 2 p
    cos(acos(r) / 3)`` (``q`` the mean of the diagonal, ``p`` the root mean
    square of ``A - q I`` over six, ``r = det((A - q I) / p) / 2``), is the
    largest root for every ``r`` in ``[-1, 1]``, but near ``r = -1`` (a double
    largest eigenvalue, e.g. a uniaxial compression) ``acos`` turns the
    rounding of ``r`` into an error of about ``u / sqrt(1 + r)``: half the
    digits at ``r = -1``. Those rows (``1 + r < 1e-4``) and rows where ``r``
    is NaN (non-finite input; ``0 / 0`` where ``p^3`` underflows, for a block
    isotropic to about 1e-100 of its largest entry) are taken from
    :func:`numpy.linalg.eigvalsh`; the others are within about ``3e-14
    (|q| + p)`` of it. Each block is divided by its largest absolute entry
    first, so ``p^3`` cannot overflow. Used where only ``lambda_max`` is
    needed (the stable-step bounds, docs/method.md §10.8): 4.4x faster than
    :func:`numpy.linalg.eigvalsh` on 100k random blocks, no faster where
    most blocks have a double largest root (they all go to eigvalsh).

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
    if len(a) == 0:
        return np.zeros(lead)
    s = np.abs(a).reshape(len(a), 9).max(axis=1)
    s = np.where(s > 0, s, 1.0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        a00, a11, a22 = a[:, 0, 0] / s, a[:, 1, 1] / s, a[:, 2, 2] / s
        a01, a02, a12 = a[:, 0, 1] / s, a[:, 0, 2] / s, a[:, 1, 2] / s
        q = (a00 + a11 + a22) / 3.0
        b00, b11, b22 = a00 - q, a11 - q, a22 - q
        p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
        det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
        r = np.where(p > 0, np.clip(det / (2.0 * p ** 3), -1.0, 1.0), 0.0)
        lam = s * (q + 2.0 * p * np.cos(np.arccos(r) / 3.0))
    redo = ~(r >= -1.0 + _DOUBLE_TOP) | ~np.isfinite(lam)
    if redo.any():
        idx = np.flatnonzero(redo)
        fin = np.isfinite(a[idx]).all(axis=(1, 2))
        lam[idx] = np.nan
        if fin.any():
            lam[idx[fin]] = np.linalg.eigvalsh(a[idx[fin]])[:, -1]
    return lam.reshape(lead)


def split_stress(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tensile / compressive split of a symmetric stress (docs/method.md §5.2).

    ``sigma+ = sum_i max(0, v_i) n_i n_i^T``, ``sigma- = sum_i min(0, v_i)
    n_i n_i^T`` over the eigenpairs ``(v_i, n_i)`` of ``sigma``.  ``sigma- ``
    is computed as ``sigma - sigma+`` would lose the exact sign structure, so
    both come from the eigen-decomposition.

    Returns
    -------
    sigma_plus, sigma_minus : (m, 3, 3) arrays
    """
    w, n = symmetric_eigh(sigma)
    # sum_k w_k n_k n_k^T as (n diag(w)) @ n^T: one matmul, no (m, 3, 3, 3) temporary
    nt = np.swapaxes(n, 1, 2)
    plus = np.matmul(n * np.maximum(w, 0.0)[:, None, :], nt)
    minus = np.matmul(n * np.minimum(w, 0.0)[:, None, :], nt)
    return plus, minus


def nodal_forces(F: np.ndarray, sigma: np.ndarray, B: np.ndarray, vol: np.ndarray) -> np.ndarray:
    """Forces an element exerts on its nodes (docs/method.md §4.7).

    ``f (3x4) = -(vol/2) P B sigma B^T = -(vol/2) F sigma B^T``.

    Returns
    -------
    (m, 4, 3) array
        ``f[e, i, :]`` is the force element ``e`` puts on its node ``i``.
    """
    G = np.matmul(F, sigma)
    f = np.matmul(B, np.swapaxes(G, 1, 2))  # f[e, i, a] = sum_c B[e, i, c] G[e, a, c]
    f *= (-0.5 * vol)[:, None, None]
    return f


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


def max_abs(*arrays: np.ndarray) -> float:
    """Largest absolute entry over the arrays (0 when all are empty), without an ``abs`` temporary.

    The same value as ``max(np.abs(a).max() for a in arrays)``; NaN when an array holds one.
    """
    out = 0.0
    for a in arrays:
        hi, lo = float(np.max(a, initial=0.0)), float(np.min(a, initial=0.0))
        if math.isnan(hi) or math.isnan(lo):
            return math.nan
        out = max(out, hi, -lo)
    return out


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
    tets: np.ndarray,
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
    tets : (m, 4) int array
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
    op = NodeScatter(tets, n_nodes) if scatter_op is None else scatter_op
    Fp = op(f_plus)
    Fm = op(f_minus)
    zeta = outer_over_norm(Fm, atol)
    zeta -= outer_over_norm(Fp, atol)
    zeta += _scattered_outer_over_norm(f_plus, atol, op)
    zeta -= _scattered_outer_over_norm(f_minus, atol, op)
    zeta *= 0.5
    return zeta


def _scattered_outer_over_norm(f: np.ndarray, atol: float, op: NodeScatter) -> np.ndarray:
    """``sum_e m(f_e)`` per node, component by component (:func:`outer_over_norm` of each
    element force, without the ``(m, 4, 3, 3)`` temporary)."""
    n = np.sqrt(np.einsum("eia,eia->ei", f, f))
    keep = ~(n <= atol)  # as outer_over_norm: NaN forces stay NaN
    safe = np.where(keep, n, 1.0)
    out = np.empty((op.n_nodes, 3, 3))
    for a in range(3):  # 6 components of a symmetric tensor, not a loop over elements
        for b in range(a, 3):
            c = f[:, :, a] * f[:, :, b]
            c /= safe
            c[~keep] = 0.0
            out[:, a, b] = op(c)
            out[:, b, a] = out[:, a, b]
    return out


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
    """
    vol = np.abs(signed_volumes(x))
    area = np.linalg.norm(triangle_area_vectors(x[:, _FACES]), axis=-1)
    return 3.0 * vol / area.max(axis=1)


_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def quality(x: np.ndarray) -> np.ndarray:
    """Element quality: signed volume over the cube of the longest edge.

    Normalised so that the regular tetrahedron scores 1 (its value is
    ``1 / (6 sqrt 2)`` before normalisation). Slivers and needles approach 0;
    inverted elements are negative.
    """
    vol = signed_volumes(x)
    e = x[:, _EDGES[:, 1]] - x[:, _EDGES[:, 0]]
    lmax = np.linalg.norm(e, axis=-1).max(axis=1)
    return vol / lmax**3 * (6.0 * np.sqrt(2.0))
