"""The separation tensor of a node (docs/method.md §5.4), components first.

``zeta = 1/2 (-m(F+) + sum_e m(f+_e) + m(F-) - sum_e m(f-_e))`` with
``m(a) = a a^T / |a|``; the sums over a node's elements are the driver's
(both sum in the order of the elements' slots ``4 e + i``).
"""

from __future__ import annotations

from . import ops

__all__ = ["outer_over_norm", "separation_tensor"]


def outer_over_norm(f, atol, out):
    """``out = m(f) = f f^T / |f|``, and 0 where ``|f| <= atol`` (a non-finite ``f`` is kept: its
    NaN must reach the node's eigenvalue, where the check names the node). Symmetric bit for bit."""
    nrm = ops.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    keep = ops.not_(nrm <= atol)
    safe = ops.where(keep, nrm, 1.0)
    for a in range(3):
        for b in range(3):
            out[a, b] = ops.where(keep, f[a] * f[b] / safe, 0.0)


def separation_tensor(m_total_minus, m_total_plus, sum_plus, sum_minus, out):
    """``out = 1/2 ((m(F-) - m(F+) + sum m(f+)) - sum m(f-))`` from the four node tensors."""
    for a in range(3):
        for b in range(3):
            out[a, b] = 0.5 * (((m_total_minus[a, b] - m_total_plus[a, b]) + sum_plus[a, b]) - sum_minus[a, b])
