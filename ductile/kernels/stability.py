"""The terms of the element-by-element stable step (docs/method.md §10.3-§10.5, §10.9), per element,
components first. The largest eigenvalues of the three blocks :func:`step_blocks` fills are the
driver's (:func:`ductile.kernels.eigen.largest_eigenvalue` with the fallback rule)."""

from __future__ import annotations

from . import ops

__all__ = ["step_blocks", "step_terms", "min_height"]


def step_blocks(F, B, eps_p, lam, mu, G, C, S):
    """The blocks whose largest eigenvalues bound the element's frequency: ``G = B^T B`` (the shape
    gradients' Gram matrix), ``C = F^T F`` and the second Piola-Kirchhoff stress of the elastic
    strain ``S = 1/2 (lam tr(e) I + 2 mu e)``, ``e = C - I - eps_p``."""
    for i in range(3):
        for j in range(3):
            G[i, j] = B[0, i] * B[0, j] + B[1, i] * B[1, j] + B[2, i] * B[2, j] + B[3, i] * B[3, j]
            C[i, j] = F[0, i] * F[0, j] + F[1, i] * F[1, j] + F[2, i] * F[2, j]
    tr = lam * ((C[0, 0] - 1.0 - eps_p[0, 0]) + (C[1, 1] - 1.0 - eps_p[1, 1]) + (C[2, 2] - 1.0 - eps_p[2, 2]))
    for i in range(3):
        for j in range(3):
            if i == j:
                S[i, j] = 0.5 * ((2.0 * mu) * (C[i, j] - 1.0 - eps_p[i, j]) + tr)
            else:
                S[i, j] = 0.5 * ((2.0 * mu) * (C[i, j] - eps_p[i, j]))


def step_terms(g, stretch, s_top, lam, mu, phi, psi, rho, viscous):
    """``(omega2, c, dt)`` of an element from ``g = lambda_max(B^T B)``, ``stretch = |F|_2^2`` and
    ``s_top = lambda_max(S)``: ``omega^2 = 4 g / rho ((3 lam + 2 mu) stretch + max(s_top, 0))``,
    ``c = 4 g / rho (3 phi + 2 psi) stretch`` (0 without viscosity) and the coupled limit
    ``dt = 4 / (c + sqrt(c^2 + 4 omega^2))``."""
    omega2 = 4.0 * g / rho * ((3.0 * lam + 2.0 * mu) * stretch + ops.maximum(s_top, 0.0))
    if viscous:
        c = 4.0 * g / rho * (3.0 * phi + 2.0 * psi) * stretch
    else:
        c = 0.0
    return omega2, c, 4.0 / (c + ops.sqrt(c * c + 4.0 * omega2))


def min_height(P):
    """Smallest altitude ``3 |V| / (largest face area)`` of the tetrahedron with nodes ``P[:, i]``
    (docs/method.md §10.9); NaN propagates."""
    d1x, d1y, d1z = P[0, 1] - P[0, 0], P[1, 1] - P[1, 0], P[2, 1] - P[2, 0]
    d2x, d2y, d2z = P[0, 2] - P[0, 0], P[1, 2] - P[1, 0], P[2, 2] - P[2, 0]
    d3x, d3y, d3z = P[0, 3] - P[0, 0], P[1, 3] - P[1, 0], P[2, 3] - P[2, 0]
    vol = abs(d1x * (d2y * d3z - d2z * d3y) - d2x * (d1y * d3z - d1z * d3y) + d3x * (d1y * d2z - d1z * d2y)) / 6.0
    big = 0.0
    for f in range(4):
        i, j, k = (1, 0, 0, 0)[f], (2, 3, 1, 2)[f], (3, 2, 3, 1)[f]
        ux, uy, uz = P[0, j] - P[0, i], P[1, j] - P[1, i], P[2, j] - P[2, i]
        vx, vy, vz = P[0, k] - P[0, i], P[1, k] - P[1, i], P[2, k] - P[2, i]
        cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        big = ops.maximum(big, 0.5 * ops.sqrt(cx * cx + cy * cy + cz * cz))
    return 3.0 * vol / big
