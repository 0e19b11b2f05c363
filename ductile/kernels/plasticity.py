"""The plastic update of the ductile model (docs/method.md §8.2), per element, components first."""

from __future__ import annotations

from . import ops

__all__ = ["plastic_update"]


def plastic_update(eps, eps_p, gamma1, gamma2, out):
    """One plastic update: ``out`` the new plastic strain (``eps_p`` is not changed).

    ::

        dev = (eps - eps_p) - tr(eps - eps_p)/3 I
        if not |dev|_F <= gamma1:      (a NaN norm yields: NaN never travels silently)
            trial = eps_p + (|dev| - gamma1) / |dev| dev
            eps_p = trial min(1, gamma2 / |trial|)    (unchanged where |trial| = 0)

    ``out`` holds the deviator first (it is the kernel's scratch), so it must not alias ``eps_p``.
    Elements that do not yield keep ``eps_p`` bit for bit.
    """
    tr = ((eps[0, 0] - eps_p[0, 0]) + (eps[1, 1] - eps_p[1, 1]) + (eps[2, 2] - eps_p[2, 2])) / 3.0
    nd2 = 0.0
    for i in range(3):
        for j in range(3):
            if i == j:
                d = (eps[i, j] - eps_p[i, j]) - tr
            else:
                d = eps[i, j] - eps_p[i, j]
            out[i, j] = d
            nd2 = nd2 + d * d
    nd = ops.sqrt(nd2)
    yielded = ops.not_(nd <= gamma1)
    k = ops.where(yielded, (nd - gamma1) / ops.where(yielded & (nd > 0.0), nd, 1.0), 0.0)
    nt2 = 0.0
    for i in range(3):
        for j in range(3):
            t = eps_p[i, j] + k * out[i, j]
            out[i, j] = t
            nt2 = nt2 + t * t
    nt = ops.sqrt(nt2)
    scale = ops.where(nt > 0.0, ops.minimum(1.0, gamma2 / ops.where(nt > 0.0, nt, 1.0)), 1.0)
    for i in range(3):
        for j in range(3):
            out[i, j] = ops.where(yielded, out[i, j] * scale, eps_p[i, j])
