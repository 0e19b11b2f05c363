"""Eigenpairs of symmetric 3x3 blocks and the tensile/compressive split (docs/method.md §5.2).

One closed form, :func:`closed_form_eigh`, and one fallback rule,
:func:`fallback_eigh`, for both drivers: a driver runs the closed form on
every block and the fallback on the blocks it flags (numpy: that subset of
the stack; numba: a branch per block). Input blocks are symmetric; only the
upper triangle ``a[0, 1], a[0, 2], a[1, 2]`` is read.
"""

from __future__ import annotations

import math

from . import ops

__all__ = ["closed_form_eigh", "fallback_eigh", "jacobi_eigh", "split_stress", "largest_eigenvalue"]

#: A pair of eigenvalues closer than this (relative) counts as repeated: the closed form hands it on.
PAIR_RTOL = 1e-6
#: Jacobi sweeps of the fallback at most (it converges quadratically: 4-6 are used).
JACOBI_SWEEPS = 50


def _half_angle(half, c01, rad):
    """``cos t, sin t`` of the rotation ``t = atan2(c01, half) / 2`` of a 2x2 symmetric block,
    without trigonometry: with ``rad = hypot(half, c01)`` the larger of the two is
    ``sqrt((rad + |half|) / (2 rad))`` (no cancellation), the smaller ``c01 / (2 rad big)``;
    ``cos t >= 0``. ``rad = 0`` gives NaN (a repeated pair: the fallback's)."""
    big = ops.sqrt((rad + abs(half)) / (2.0 * rad))
    small = c01 / (2.0 * rad * big)
    pos = half >= 0.0
    return ops.where(pos, big, abs(small)), ops.where(pos, small, ops.copysign(big, c01))


def closed_form_eigh(a, w, V):
    """Ascending eigenvalues ``w[k]`` and unit eigenvectors ``V[:, k]`` of the symmetric block ``a``;
    returns whether the result is *not* trusted (then :func:`fallback_eigh` replaces it).

    The eigenvalue farthest from the other two from the trigonometric solution
    of the characteristic cubic, its eigenvector as the longest cross product
    of two rows of ``A - lambda I``, its value again as the Rayleigh quotient,
    and the remaining pair from the 2x2 block of ``A`` on the orthogonal
    complement (``hypot`` and half-angle square roots: stable however close
    the pair is). Not trusted: a repeated eigenvalue (the deflated direction
    is not determined; the pair closer than :data:`PAIR_RTOL`), a nearly
    isotropic block, non-finite input.
    """
    a00, a11, a22, a01, a02, a12 = a[0, 0], a[1, 1], a[2, 2], a[0, 1], a[0, 2], a[1, 2]
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = ops.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = ops.minimum(1.0, ops.maximum(-1.0, det / (2.0 * p * p * p)))
    phi = ops.arccos(ops.where(p > 0.0, r, 0.0)) / 3.0
    # the eigenvalue farthest from the other two: the largest for r >= 0, else the smallest
    top = r >= 0.0
    iso = q + 2.0 * p * ops.cos(ops.where(top, phi, phi + 2.0 * math.pi / 3.0))
    # its eigenvector: the longest cross product of two rows of M = A - iso I
    m00, m11, m22 = a00 - iso, a11 - iso, a22 - iso
    c0x, c0y, c0z = a01 * a12 - a02 * m11, a02 * a01 - m00 * a12, m00 * m11 - a01 * a01
    c1x, c1y, c1z = a01 * m22 - a02 * a12, a02 * a02 - m00 * m22, m00 * a12 - a01 * a02
    c2x, c2y, c2z = m11 * m22 - a12 * a12, a12 * a02 - a01 * m22, a01 * a12 - m11 * a02
    n0 = c0x * c0x + c0y * c0y + c0z * c0z
    n1 = c1x * c1x + c1y * c1y + c1z * c1z
    n2 = c2x * c2x + c2y * c2y + c2z * c2z
    k0 = (n0 >= n1) & (n0 >= n2)
    k1 = ops.not_(k0) & (n1 >= n2)
    best = ops.where(k0, n0, ops.where(k1, n1, n2))
    mn2 = m00 * m00 + m11 * m11 + m22 * m22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    bad = ops.not_((best > (1e-6 * mn2) * (1e-6 * mn2)) & (p > 1e-10 * abs(q)) & ops.isfinite(best))
    inv = 1.0 / ops.sqrt(ops.where(bad, 1.0, best))
    nx = ops.where(k0, c0x, ops.where(k1, c1x, c2x)) * inv
    ny = ops.where(k0, c0y, ops.where(k1, c1y, c2y)) * inv
    nz = ops.where(k0, c0z, ops.where(k1, c1z, c2z)) * inv
    # orthonormal (u, w) spanning the complement of n: Gram-Schmidt of the axis least along n
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    j0 = (ax <= ay) & (ax <= az)
    j1 = ops.not_(j0) & (ay <= az)
    nj = ops.where(j0, nx, ops.where(j1, ny, nz))
    ux = ops.where(j0, 1.0, 0.0) - nj * nx
    uy = ops.where(j1, 1.0, 0.0) - nj * ny
    uz = ops.where(j0 | j1, 0.0, 1.0) - nj * nz
    un = 1.0 / ops.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux * un, uy * un, uz * un
    wx, wy, wz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
    # the 2x2 block [u w]^T A [u w], solved in closed form (stable for any gap)
    Aux, Auy, Auz = a00 * ux + a01 * uy + a02 * uz, a01 * ux + a11 * uy + a12 * uz, a02 * ux + a12 * uy + a22 * uz
    Awx, Awy, Awz = a00 * wx + a01 * wy + a02 * wz, a01 * wx + a11 * wy + a12 * wz, a02 * wx + a12 * wy + a22 * wz
    c00 = ux * Aux + uy * Auy + uz * Auz
    c11 = wx * Awx + wy * Awy + wz * Awz
    c01 = ux * Awx + uy * Awy + uz * Awz
    half, mean = 0.5 * (c00 - c11), 0.5 * (c00 + c11)
    rad = ops.hypot(half, c01)
    cs, sn = _half_angle(half, c01, rad)
    bad = bad | ops.not_(2.0 * rad > PAIR_RTOL * (abs(mean) + rad + abs(iso)))
    # Rayleigh quotient of n: the isolated eigenvalue to rounding
    lam = (nx * (a00 * nx + a01 * ny + a02 * nz) + ny * (a01 * nx + a11 * ny + a12 * nz)
           + nz * (a02 * nx + a12 * ny + a22 * nz))
    # ascending order: (pair low, pair high, n) when n is the largest, else (n, pair low, pair high)
    lo_x, lo_y, lo_z = cs * wx - sn * ux, cs * wy - sn * uy, cs * wz - sn * uz
    hi_x, hi_y, hi_z = cs * ux + sn * wx, cs * uy + sn * wy, cs * uz + sn * wz
    w[0] = ops.where(top, mean - rad, lam)
    w[1] = ops.where(top, mean + rad, mean - rad)
    w[2] = ops.where(top, lam, mean + rad)
    V[0, 0], V[1, 0], V[2, 0] = ops.where(top, lo_x, nx), ops.where(top, lo_y, ny), ops.where(top, lo_z, nz)
    V[0, 1], V[1, 1], V[2, 1] = ops.where(top, hi_x, lo_x), ops.where(top, hi_y, lo_y), ops.where(top, hi_z, lo_z)
    V[0, 2], V[1, 2], V[2, 2] = ops.where(top, nx, hi_x), ops.where(top, ny, hi_y), ops.where(top, nz, hi_z)
    return bad


def jacobi_eigh(a, w, V, A):
    """Eigenpairs of the symmetric block ``a`` by cyclic Jacobi rotations: ascending ``w``,
    eigenvectors as columns of ``V`` (the rotations accumulate there); ``A`` (3x3) scratch.

    Sweeps until the off-diagonal part is below ``1e-18`` of the diagonal's (relative, squared
    ``1e-36``) or zero, at most :data:`JACOBI_SWEEPS`; blocks that have converged are not
    rotated further. Then the stable ascending order of the diagonal.
    """
    for i in range(3):
        for j in range(3):
            if i <= j:
                A[i, j] = a[i, j]
            else:
                A[i, j] = a[j, i]
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(JACOBI_SWEEPS):
        off = A[0, 1] * A[0, 1] + A[0, 2] * A[0, 2] + A[1, 2] * A[1, 2]
        diag = A[0, 0] * A[0, 0] + A[1, 1] * A[1, 1] + A[2, 2] * A[2, 2]
        active = ops.not_((off <= 1e-36 * diag) | (off == 0.0))
        if not ops.any_(active):
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            apq = A[p, q]
            rot = active & (apq != 0.0)
            theta = 0.5 * (A[q, q] - A[p, p]) / apq
            t = ops.where(theta >= 0.0, 1.0, -1.0) / (abs(theta) + ops.sqrt(theta * theta + 1.0))
            c0 = 1.0 / ops.sqrt(t * t + 1.0)
            c = ops.where(rot, c0, 1.0)
            s = ops.where(rot, t * c0, 0.0)
            _rotate(A, p, q, c, s, False)
            _rotate(A, p, q, c, s, True)
            _rotate(V, p, q, c, s, False)
    _sort3(A[0, 0], A[1, 1], A[2, 2], w, V)


def _rotate(M, p, q, c, s, rows):
    """Columns ``p, q`` of ``M`` (rows, with the flag ``rows``) rotated: ``(c M_p - s M_q, s M_p + c M_q)``."""
    for k in range(3):
        at_p, at_q = ((p, k), (q, k)) if rows else ((k, p), (k, q))
        new_p = c * M[at_p] - s * M[at_q]
        new_q = s * M[at_p] + c * M[at_q]
        M[at_p] = new_p
        M[at_q] = new_q


def _sort3(d0, d1, d2, w, V):
    """``w`` = the values ``d`` in stable ascending order, the columns of ``V`` permuted with them
    (three compare-and-swaps: (0, 1), (1, 2), (0, 1))."""
    w[0], w[1], w[2] = d0, d1, d2
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = w[j] < w[i]
        lo, hi = ops.where(swap, w[j], w[i]), ops.where(swap, w[i], w[j])
        w[i], w[j] = lo, hi
        for k in range(3):
            vi, vj = ops.where(swap, V[k, j], V[k, i]), ops.where(swap, V[k, i], V[k, j])
            V[k, i], V[k, j] = vi, vj


def fallback_eigh(a, w, V, A):
    """The fallback rule where :func:`closed_form_eigh` is not trusted (both drivers).

    A finite multiple of ``I`` (zero at rest) as given: its diagonal (signed zeros included) and the
    axes; a block with a non-finite entry: NaN; any other block: :func:`jacobi_eigh`.
    """
    jacobi_eigh(a, w, V, A)
    a00, a11, a22, a01, a02, a12 = a[0, 0], a[1, 1], a[2, 2], a[0, 1], a[0, 2], a[1, 2]
    finite = (ops.isfinite(a00) & ops.isfinite(a11) & ops.isfinite(a22) & ops.isfinite(a01)
              & ops.isfinite(a02) & ops.isfinite(a12))
    scalar = (a01 == 0.0) & (a02 == 0.0) & (a12 == 0.0) & (a00 == a11) & (a11 == a22) & finite
    w[0], w[1], w[2] = (ops.where(scalar, a00, ops.where(finite, w[0], math.nan)),
                        ops.where(scalar, a11, ops.where(finite, w[1], math.nan)),
                        ops.where(scalar, a22, ops.where(finite, w[2], math.nan)))
    for i in range(3):
        for j in range(3):
            V[i, j] = ops.where(scalar, 1.0 if i == j else 0.0, ops.where(finite, V[i, j], math.nan))


def split_stress(w, V, sp, sm):
    """``sigma+ = sum_k max(0, w_k) n_k n_k^T``, ``sigma- = sum_k min(0, w_k) n_k n_k^T`` from the
    eigenpairs ``w``, ``V`` of the stress (docs/method.md §5.2); both from the decomposition
    (``sigma - sigma+`` would lose the exact sign structure)."""
    wp0, wp1, wp2 = ops.maximum(w[0], 0.0), ops.maximum(w[1], 0.0), ops.maximum(w[2], 0.0)
    wm0, wm1, wm2 = ops.minimum(w[0], 0.0), ops.minimum(w[1], 0.0), ops.minimum(w[2], 0.0)
    for a in range(3):
        for b in range(3):
            sp[a, b] = (V[a, 0] * wp0) * V[b, 0] + (V[a, 1] * wp1) * V[b, 1] + (V[a, 2] * wp2) * V[b, 2]
            sm[a, b] = (V[a, 0] * wm0) * V[b, 0] + (V[a, 1] * wm1) * V[b, 1] + (V[a, 2] * wm2) * V[b, 2]


def largest_eigenvalue(a, S):
    """Largest eigenvalue of the symmetric block ``a`` by the trigonometric root (docs/method.md
    §10.8), ``q + 2 p cos(acos(r) / 3)``, on the block divided by its largest absolute entry ``s``
    (``p^3`` cannot overflow; ``S`` receives that scaled block). Returns ``(lambda, redo, s)``;
    ``redo`` where the root is not trusted: ``1 + r < 1e-4`` (a nearly double largest root, where
    ``acos`` turns the rounding of ``r`` into ``u / sqrt(1 + r)``) or a non-finite result; there
    the driver takes ``s`` times the largest eigenvalue of ``S`` by :func:`fallback_eigh`."""
    s = abs(a[0, 0])
    for i in range(3):
        for j in range(3):
            if i <= j and i + j > 0:
                s = ops.maximum(s, abs(a[i, j]))
    s = ops.where(s > 0.0, s, 1.0)
    for i in range(3):
        for j in range(3):
            if i <= j:
                S[i, j] = a[i, j] / s
            else:
                S[i, j] = a[j, i] / s
    b0, b1, b2, b3, b4, b5 = S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2]
    q = (b0 + b1 + b2) / 3.0
    c0, c1, c2 = b0 - q, b1 - q, b2 - q
    p = ops.sqrt((c0 * c0 + c1 * c1 + c2 * c2 + 2.0 * (b3 * b3 + b4 * b4 + b5 * b5)) / 6.0)
    det = c0 * (c1 * c2 - b5 * b5) - b3 * (b3 * c2 - b5 * b4) + b4 * (b3 * b5 - c1 * b4)
    r = ops.where(p > 0.0, ops.minimum(1.0, ops.maximum(-1.0, det / (2.0 * p * p * p))), 0.0)
    lam = s * (q + 2.0 * p * ops.cos(ops.arccos(r) / 3.0))
    redo = ops.not_(r >= -1.0 + DOUBLE_TOP) | ops.not_(ops.isfinite(lam))
    return lam, redo, s


#: ``r`` below ``-1 + DOUBLE_TOP``: the largest eigenvalue is (nearly) double (see :func:`largest_eigenvalue`).
DOUBLE_TOP = 1e-4
