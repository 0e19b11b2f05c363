"""Tet geometry and kinematics (docs/method.md §4.1-§4.4), per element, components first.

``P[a, i]``: coordinate ``a`` of node ``i`` (3x4), ``B[i, b]``: the shape
gradients (4x3, the rows of ``beta[:, 0:3]``), tensors ``t[i, j]``.
"""

from __future__ import annotations

from . import ops

__all__ = ["deformation_gradient", "strain", "strain_rate", "det3"]


def deformation_gradient(P, B, out):
    """``F = P B`` (``Fdot = V B`` from velocities), docs/method.md §4.3.

    ``out[a, b] = sum_i P[a, i] B[i, b]``, fused multiply-adds over the nodes in order
    (:func:`ductile.kernels.ops.matmul`).
    """
    ops.matmul(P, B, out)


def strain(F, out):
    """Paper strain ``eps = F^T F - I`` (twice Green-Lagrange), docs/method.md §4.4.

    Symmetric bit for bit (the products commute).
    """
    for i in range(3):
        for j in range(3):
            c = F[0, i] * F[0, j] + F[1, i] * F[1, j] + F[2, i] * F[2, j]
            if i == j:
                out[i, j] = c - 1.0
            else:
                out[i, j] = c


def strain_rate(F, Fd, out):
    """Strain rate ``nu = F^T Fdot + Fdot^T F``, docs/method.md §4.4 (symmetric bit for bit)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = ((F[0, i] * Fd[0, j] + F[1, i] * Fd[1, j] + F[2, i] * Fd[2, j])
                         + (F[0, j] * Fd[0, i] + F[1, j] * Fd[1, i] + F[2, j] * Fd[2, i]))


def det3(F):
    """``det F`` by cofactors of the first row."""
    return (F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1])
            - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
            + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]))
