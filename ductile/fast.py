"""Compiled fast path (numba): the element physics and the fracture detection in fused kernels.

Installed with the ``[fast]`` extra (``pip install "ductile-fracture[fast]"``; from a
checkout ``pip install -e ".[fast]"``) and chosen with ``backend = "numba"`` (scene
key ``[physics] backend``, ``--backend numba`` on ``ductile run``/``bench``/``verify``). The numpy path of
:mod:`ductile.element` and :mod:`ductile.physics` stays the definition: the
kernels here compute the same formulas in the same order per element (the
same closed-form eigensolver, :func:`ductile.element.symmetric_eigh`, with a
cyclic Jacobi iteration where numpy falls back to ``eigh``), and the tests
compare both paths whenever numba is installed.

* :func:`evaluate_mesh`: one pass over the elements, parallel (``prange``)
  over blocks of 512: deformation gradient, strain, strain rate, plastic
  update, stress, tensile/compressive split and the three force sets, the
  count of elements the step check would refuse (``ElementState.unhealthy``),
  the viscous power and the split's force scale (summed per block, then in
  block order: independent of the threads' schedule).
* :func:`_eigh_block`: the closed form, stage by stage over a block of
  matrices (the element stresses, the node separation tensors).
* :class:`NodeGather`: the element-to-node sum as a per-node gather over the
  node-to-element incidence (CSR), parallel over nodes and free of races;
  ``separation_eigenpairs`` fuses the separation tensor of every node with its
  largest eigenpair.
* :func:`element_step_bounds`: the stable-step terms of every element
  (:func:`ductile.integrate.element_step_bounds`) and its smallest height,
  in one pass: what the bound's re-evaluation after a step with fracture
  events costs.

Kernels are compiled with ``cache=True``: the first run on a machine compiles
(and writes the cache beside this file), later runs load it
(:func:`warm_up` reports which).
"""

from __future__ import annotations

import math
import os
import time

import numba
import numpy as np
from numba import njit, prange

from . import element as el
from .material import Material
from .physics import ElementState, work_array

__all__ = ["evaluate_mesh", "NodeGather", "element_step_bounds", "warm_up"]

# numba's simple "workqueue" threading layer unless the user chose one: on this project's shared
# 2-core machine the OpenMP layer's spin-waiting made the parallel kernels 3-5x slower than one
# thread whenever the cores were oversubscribed (measured with ductile bench, load average ~10).
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "workqueue"  # type: ignore[attr-defined]

_PAIR_RTOL = 1e-6  # as ductile.element._PAIR_RTOL


@njit(cache=True)
def _jacobi3(a00, a11, a22, a01, a02, a12, w, V, A, R):
    """Eigenpairs of a symmetric 3x3 matrix by cyclic Jacobi rotations (the fallback).

    Ascending eigenvalues into ``w``, eigenvectors (columns) into ``V``; ``A`` and ``R`` are
    3x3 scratch (no allocation: the fallback runs for every element at rest).
    """
    A[0, 0], A[1, 1], A[2, 2] = a00, a11, a22
    A[0, 1] = A[1, 0] = a01
    A[0, 2] = A[2, 0] = a02
    A[1, 2] = A[2, 1] = a12
    for a in range(3):
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    for _ in range(50):
        off = A[0, 1] ** 2 + A[0, 2] ** 2 + A[1, 2] ** 2
        if off <= 1e-36 * (A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2) or off == 0.0:
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            if A[p, q] == 0.0:
                continue
            theta = 0.5 * (A[q, q] - A[p, p]) / A[p, q]
            t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            for k in range(3):
                akp, akq = A[k, p], A[k, q]
                A[k, p] = c * akp - s * akq
                A[k, q] = s * akp + c * akq
            for k in range(3):
                apk, aqk = A[p, k], A[q, k]
                A[p, k] = c * apk - s * aqk
                A[q, k] = s * apk + c * aqk
            for k in range(3):
                vkp, vkq = R[k, p], R[k, q]
                R[k, p] = c * vkp - s * vkq
                R[k, q] = s * vkp + c * vkq
    # stable ascending order of the diagonal (as numpy's argsort of three values)
    i0, i1, i2 = 0, 1, 2
    if A[i1, i1] < A[i0, i0]:
        i0, i1 = i1, i0
    if A[i2, i2] < A[i1, i1]:
        i1, i2 = i2, i1
        if A[i1, i1] < A[i0, i0]:
            i0, i1 = i1, i0
    w[0], w[1], w[2] = A[i0, i0], A[i1, i1], A[i2, i2]
    for k in range(3):
        V[k, 0], V[k, 1], V[k, 2] = R[k, i0], R[k, i1], R[k, i2]


@njit(cache=True, inline="always")
def _eigh_fallback(a00, a11, a22, a01, a02, a12, w, V, A, R):
    """Where the closed form is not trusted: a finite multiple of I (zero at rest) as given (its
    diagonal, signed zeros included), NaN for non-finite input, else Jacobi rotations."""
    if a01 == 0.0 and a02 == 0.0 and a12 == 0.0 and a00 == a11 and a11 == a22 and math.isfinite(a00):
        w[0], w[1], w[2] = a00, a11, a22
        for a in range(3):
            for b in range(3):
                V[a, b] = 1.0 if a == b else 0.0
    elif not (math.isfinite(a00) and math.isfinite(a11) and math.isfinite(a22) and math.isfinite(a01)
              and math.isfinite(a02) and math.isfinite(a12)):
        w[:] = np.nan
        V[:, :] = np.nan
    else:
        _jacobi3(a00, a11, a22, a01, a02, a12, w, V, A, R)


_EIG_ROWS = 26  # rows of the closed form's per-block scratch (one per intermediate)


@njit(cache=True, error_model="numpy")
def _eigh_block(a, nb, w, V, T, A, R):
    """Ascending eigenvalues ``w[j]`` and eigenvectors (columns) ``V[j]`` of the symmetric 3x3
    blocks ``a[j] = (a00, a11, a22, a01, a02, a12)``, ``j < nb``.

    The closed form of :func:`ductile.element._closed_form_eigh`, the same operations in the same
    order on every row it trusts (on the others, which the fallback replaces, ``r`` and the order
    may differ: ``r = 0`` where ``p = 0``, ``-1`` where numpy's ``clip`` keeps a NaN), written as
    one loop per stage over the block (``T``: ``(_EIG_ROWS, nb)`` scratch) so
    that the stages run at the processors' throughput instead of one element's chain of
    dependent square roots, divisions and trigonometric calls at a time (1.7x measured); where
    the closed form is not trusted, :func:`_eigh_fallback` (``A``, ``R``: its 3x3 scratch).
    IEEE arithmetic (``error_model="numpy"``): the untrusted rows divide by zero harmlessly.
    """
    for j in range(nb):
        a00, a11, a22, a01, a02, a12 = a[j, 0], a[j, 1], a[j, 2], a[j, 3], a[j, 4], a[j, 5]
        q = (a00 + a11 + a22) / 3.0
        b00, b11, b22 = a00 - q, a11 - q, a22 - q
        p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
        det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
        r = min(1.0, max(-1.0, det / (2.0 * p ** 3)))
        T[0, j], T[1, j], T[2, j] = q, p, (r if p > 0 else 0.0)
    for j in range(nb):
        T[3, j] = math.acos(T[2, j]) / 3.0
    for j in range(nb):
        phi = T[3, j]
        T[4, j] = T[0, j] + 2.0 * T[1, j] * math.cos(phi if T[2, j] >= 0 else phi + 2.0 * math.pi / 3.0)
    for j in range(nb):
        _closed_form_vectors(a, j, T)
    for j in range(nb):
        T[25, j] = math.hypot(T[21, j], T[22, j])
    for j in range(nb):
        _closed_form_store(j, T, w, V)
    for j in range(nb):
        if T[5, j] != 0.0:
            _eigh_fallback(a[j, 0], a[j, 1], a[j, 2], a[j, 3], a[j, 4], a[j, 5], w[j], V[j], A, R)


@njit(cache=True, inline="always", error_model="numpy")
def _closed_form_vectors(a, j, T):
    """Stage of :func:`_eigh_block`: the isolated eigenvector ``n``, the complement ``(u, w)``,
    the 2x2 block on it and the Rayleigh quotient (rows 6-24 of ``T``; row 5 the untrusted flag)."""
    a00, a11, a22, a01, a02, a12 = a[j, 0], a[j, 1], a[j, 2], a[j, 3], a[j, 4], a[j, 5]
    q, p, iso = T[0, j], T[1, j], T[4, j]
    m00, m11, m22 = a00 - iso, a11 - iso, a22 - iso
    c0x, c0y, c0z = a01 * a12 - a02 * m11, a02 * a01 - m00 * a12, m00 * m11 - a01 * a01
    c1x, c1y, c1z = a01 * m22 - a02 * a12, a02 * a02 - m00 * m22, m00 * a12 - a01 * a02
    c2x, c2y, c2z = m11 * m22 - a12 * a12, a12 * a02 - a01 * m22, a01 * a12 - m11 * a02
    n0 = c0x * c0x + c0y * c0y + c0z * c0z
    n1 = c1x * c1x + c1y * c1y + c1z * c1z
    n2 = c2x * c2x + c2y * c2y + c2z * c2z
    k0 = n0 >= n1 and n0 >= n2
    k1 = (not k0) and n1 >= n2
    best = n0 if k0 else (n1 if k1 else n2)
    mn2 = m00 * m00 + m11 * m11 + m22 * m22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    ok = best > (1e-6 * mn2) ** 2 and p > 1e-10 * abs(q) and math.isfinite(best)
    inv = 1.0 / math.sqrt(best if ok else 1.0)
    nx = (c0x if k0 else (c1x if k1 else c2x)) * inv
    ny = (c0y if k0 else (c1y if k1 else c2y)) * inv
    nz = (c0z if k0 else (c1z if k1 else c2z)) * inv
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    j0 = ax <= ay and ax <= az
    j1 = (not j0) and ay <= az
    nj = nx if j0 else (ny if j1 else nz)
    ux, uy, uz = (1.0 if j0 else 0.0) - nj * nx, (1.0 if j1 else 0.0) - nj * ny, (0.0 if j0 or j1 else 1.0) - nj * nz
    un = 1.0 / math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux * un, uy * un, uz * un
    wx, wy, wz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
    Aux, Auy, Auz = a00 * ux + a01 * uy + a02 * uz, a01 * ux + a11 * uy + a12 * uz, a02 * ux + a12 * uy + a22 * uz
    Awx, Awy, Awz = a00 * wx + a01 * wy + a02 * wz, a01 * wx + a11 * wy + a12 * wz, a02 * wx + a12 * wy + a22 * wz
    c00 = ux * Aux + uy * Auy + uz * Auz
    c11 = wx * Awx + wy * Awy + wz * Awz
    T[5, j] = 0.0 if ok else 1.0
    T[6, j], T[7, j], T[8, j] = nx, ny, nz
    T[9, j], T[10, j], T[11, j] = ux, uy, uz
    T[12, j], T[13, j], T[14, j] = wx, wy, wz
    T[20, j] = 0.5 * (c00 + c11)
    T[21, j] = 0.5 * (c00 - c11)
    T[22, j] = ux * Awx + uy * Awy + uz * Awz
    T[23, j] = (nx * (a00 * nx + a01 * ny + a02 * nz) + ny * (a01 * nx + a11 * ny + a12 * nz)
                + nz * (a02 * nx + a12 * ny + a22 * nz))


@njit(cache=True, inline="always", error_model="numpy")
def _closed_form_store(j, T, w, V):
    """Last stage of :func:`_eigh_block`: the pair's rotation (ductile.element._half_angle), the
    pair test, and the ascending order (pair low, pair high, n) or (n, pair low, pair high)."""
    mean, half, c01, rad, iso = T[20, j], T[21, j], T[22, j], T[25, j], T[4, j]
    big = math.sqrt((rad + abs(half)) / (2.0 * rad))
    small = c01 / (2.0 * rad * big)
    pos = half >= 0
    cs = big if pos else abs(small)
    sn = small if pos else math.copysign(big, c01)
    if not (2.0 * rad > _PAIR_RTOL * (abs(mean) + rad + abs(iso))):
        T[5, j] = 1.0
    nx, ny, nz, ux, uy, uz = T[6, j], T[7, j], T[8, j], T[9, j], T[10, j], T[11, j]
    wx, wy, wz = T[12, j], T[13, j], T[14, j]
    top = T[2, j] >= 0
    lo = 2 if top else 0
    hi = 0 if top else 1
    w[j, lo] = T[23, j]
    w[j, hi] = mean - rad
    w[j, hi + 1] = mean + rad
    V[j, 0, lo], V[j, 1, lo], V[j, 2, lo] = nx, ny, nz
    V[j, 0, hi], V[j, 1, hi], V[j, 2, hi] = cs * wx - sn * ux, cs * wy - sn * uy, cs * wz - sn * uz
    V[j, 0, hi + 1], V[j, 1, hi + 1], V[j, 2, hi + 1] = cs * ux + sn * wx, cs * uy + sn * wy, cs * uz + sn * wz


@njit(cache=True, inline="always")
def _forces_of(F, S, B, e, vol, G, out):
    """``out[e] = -(vol/2) F S B^T`` transposed to (4, 3) (ductile.element.nodal_forces); ``G`` scratch."""
    for a in range(3):
        for c in range(3):
            G[a, c] = F[a, 0] * S[0, c] + F[a, 1] * S[1, c] + F[a, 2] * S[2, c]
    h = -0.5 * vol
    for i in range(4):
        for a in range(3):
            out[e, i, a] = h * (B[e, i, 0] * G[a, 0] + B[e, i, 1] * G[a, 1] + B[e, i, 2] * G[a, 2])


_BLOCK = 512  # elements per parallel task: scratch arrays are allocated per task, not per element
#: Elements below which the kernels run in the calling thread (the same blocks in the same order, so
#: the same bits): on this 2-core machine a parallel region cost 0.2-0.3 ms to start (numba's workqueue
#: layer), and one thread was as fast or faster up to 3-6k elements (elastic step at 240 elements
#: 0.10-0.23 ms against 0.49-0.63 ms; fracture step at 6,480: 3.5-5.2 ms against 3.8-4.6 ms).
_PARALLEL_MIN = 8192


def _parallel(m: int) -> bool:
    """Whether a mesh of ``m`` elements takes the parallel kernels: at least ``_PARALLEL_MIN`` elements
    and more than one numba thread (with one thread the parallel kernels only add their start-up:
    the thesis case's 12.6k box took 14.4 ms per step with them, 6.7 ms without)."""
    return m >= _PARALLEL_MIN and numba.get_num_threads() > 1


@njit(cache=True, inline="always")
def _gradient(x, tets, B, e, F):
    """``F = P B`` of element ``e`` (ductile.element.deformation_gradient), gathering its nodes."""
    F[:, :] = 0.0
    for i in range(4):
        n = tets[e, i]
        for a in range(3):
            for b in range(3):
                F[a, b] += x[n, a] * B[e, i, b]


@njit(cache=True, inline="always")
def _ata(F, G, out):
    """``out = F^T G`` (strain: ``F^T F``, strain rate: ``F^T Fdot``)."""
    for a in range(3):
        for b in range(3):
            out[a, b] = F[0, a] * G[0, b] + F[1, a] * G[1, b] + F[2, a] * G[2, b]


@njit(cache=True, inline="always")
def _plastic_update(eps, ep, g1, g2, dev):
    """ductile.plasticity.plastic_update of one element, ``ep`` updated in place."""
    tr = (eps[0, 0] - ep[0, 0] + eps[1, 1] - ep[1, 1] + eps[2, 2] - ep[2, 2]) / 3.0
    nd = 0.0
    for a in range(3):
        for b in range(3):
            dev[a, b] = eps[a, b] - ep[a, b] - (tr if a == b else 0.0)
            nd += dev[a, b] * dev[a, b]
    nd = math.sqrt(nd)
    if nd <= g1:  # "not <=" yields: a NaN norm poisons the result, as in the numpy path
        return
    k = (nd - g1) / (nd if nd > 0 else 1.0)
    nt = 0.0
    for a in range(3):
        for b in range(3):
            ep[a, b] = ep[a, b] + k * dev[a, b]
            nt += ep[a, b] * ep[a, b]
    nt = math.sqrt(nt)
    sc = min(1.0, g2 / nt) if nt > 0 else 1.0
    for a in range(3):
        for b in range(3):
            ep[a, b] *= sc


@njit(cache=True, inline="always")
def _split(w, V, sp, sm):
    """ductile.element.split_stress of one element from its eigenpairs ``w``, ``V``."""
    for a in range(3):
        for b in range(3):
            p_ab = 0.0
            m_ab = 0.0
            for k in range(3):
                p_ab += (V[a, k] * max(w[k], 0.0)) * V[b, k]
                m_ab += (V[a, k] * min(w[k], 0.0)) * V[b, k]
            sp[a, b] = p_ab
            sm[a, b] = m_ab


@njit(cache=True, inline="always")
def _viscous_stress(v, tets, B, e, F, Fd, nu, phi, psi, sig, nu_out):
    """Strain rate ``nu = F^T Fdot + Fdot^T F`` of element ``e`` into ``nu_out``; its stress added to ``sig``."""
    _gradient(v, tets, B, e, Fd)
    _ata(F, Fd, nu)
    for a in range(3):
        for b in range(a, 3):
            nu[a, b] = nu[b, a] = nu[a, b] + nu[b, a]
    trn = phi * (nu[0, 0] + nu[1, 1] + nu[2, 2])
    for a in range(3):
        for b in range(3):
            nu_out[e, a, b] = nu[a, b]
            sig[a, b] += (2.0 * psi) * nu[a, b] + (trn if a == b else 0.0)


@njit(cache=True, inline="always")
def _healthy(F, f, e):
    """Finite ``F`` and forces of element ``e`` and ``det F > 0`` (the simulation's step check)."""
    ok = True
    for a in range(3):
        for b in range(3):
            ok = ok and math.isfinite(F[a, b])
        for i in range(4):
            ok = ok and math.isfinite(f[e, i, a])
    J = (F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]) - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
         + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]))
    return ok and J > 0


@njit(cache=True, inline="always")
def _power_density(nu, phi, psi):
    """``phi tr(nu)^2 + 2 psi nu:nu`` (4 / vol times the element's viscous power, ductile.energy.viscous_power)."""
    trn = nu[0, 0] + nu[1, 1] + nu[2, 2]
    nn = 0.0
    for a in range(3):
        for b in range(3):
            nn += nu[a, b] * nu[a, b]
    return phi * trn * trn + 2.0 * psi * nn


@njit(cache=True)
def _split_block(lo, hi, S6, F_out, B, vol, sp_out, sm_out, fp_out, fm_out):
    """The split and its two force sets for the elements ``lo .. hi - 1`` of symmetric stresses ``S6``
    (their eigenpairs at once); returns the largest finite ``|force entry|`` and 1.0 if one is NaN."""
    nb = hi - lo
    w, V, T = np.empty((nb, 3)), np.empty((nb, 3, 3)), np.empty((_EIG_ROWS, nb))
    F, G, A, R, sp, sm = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)),
                          np.empty((3, 3)))
    _eigh_block(S6, nb, w, V, T, A, R)
    big, nan = 0.0, 0.0
    for e in range(lo, hi):
        _split(w[e - lo], V[e - lo], sp, sm)
        for a in range(3):
            for b in range(3):
                sp_out[e, a, b] = sp[a, b]
                sm_out[e, a, b] = sm[a, b]
                F[a, b] = F_out[e, a, b]
        _forces_of(F, sp, B, e, vol[e], G, fp_out)
        _forces_of(F, sm, B, e, vol[e], G, fm_out)
        for i in range(4):
            for a in range(3):
                for y in (abs(fp_out[e, i, a]), abs(fm_out[e, i, a])):
                    if y > big:
                        big = y
                    elif y != y:
                        nan = 1.0
    return big, nan


@njit(cache=True)
def _element_block(lo, hi, x, v, tets, B, vol, par, flags, eps_p_in, F_out, eps_out, nu_out, epsp_out,  # noqa: C901
                   epse_out, sig_out, sp_out, sm_out, f_out, fp_out, fm_out, sums):
    """Every output of ductile.physics.evaluate for the elements ``lo .. hi - 1``.

    One call per block of elements, with the per-element helpers inlined: a call per element would
    pass (and reference-count) some thirty array arguments, which cost more than its arithmetic.
    (One body, not split further: moving the strain and stress part into an inlined helper
    measured 40-80 ns per element slower, one thread, same state.)
    ``par`` holds lambda, mu, phi, psi and the two plastic limits; ``flags`` viscous, plastic (a
    plastic strain is given), update (plasticity on) and split. Returns the number of unhealthy
    elements; ``sums`` (3,) receives the block's sum of ``vol (phi tr(nu)^2 + 2 psi nu:nu)``, the
    largest finite ``|entry|`` of its tensile and compressive forces and 1 if one is NaN.
    """
    lam, mu, phi, psi, g1, g2 = par[0], par[1], par[2], par[3], par[4], par[5]
    viscous, plastic, update, split = flags[0], flags[1], flags[2], flags[3]
    keep_p = plastic or update  # else the plastic strain is zero and the elastic strain the strain (as in numpy)
    F, Fd, eps, ep, dev = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    sig, nu, G = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    S6 = np.empty((hi - lo if split else 0, 6))
    bad = 0
    power = 0.0
    for e in range(lo, hi):
        _gradient(x, tets, B, e, F)
        _ata(F, F, eps)
        for a in range(3):
            eps[a, a] -= 1.0
            for b in range(3):
                ep[a, b] = eps_p_in[e, a, b] if plastic else 0.0
        if update:
            _plastic_update(eps, ep, g1, g2, dev)
        tr = lam * (eps[0, 0] - ep[0, 0] + eps[1, 1] - ep[1, 1] + eps[2, 2] - ep[2, 2])
        for a in range(3):
            for b in range(3):
                ee = eps[a, b] - ep[a, b]
                sig[a, b] = (2.0 * mu) * ee
                F_out[e, a, b] = F[a, b]
                eps_out[e, a, b] = eps[a, b]
                if keep_p:
                    epsp_out[e, a, b] = ep[a, b]
                    epse_out[e, a, b] = ee
            sig[a, a] += tr
        if viscous:
            _viscous_stress(v, tets, B, e, F, Fd, nu, phi, psi, sig, nu_out)
            power += vol[e] * _power_density(nu, phi, psi)
        for a in range(3):
            for b in range(3):
                sig_out[e, a, b] = sig[a, b]
        _forces_of(F, sig, B, e, vol[e], G, f_out)
        if not _healthy(F, f_out, e):
            bad += 1
        if split:
            j = e - lo
            S6[j, 0], S6[j, 1], S6[j, 2] = sig[0, 0], sig[1, 1], sig[2, 2]
            S6[j, 3], S6[j, 4], S6[j, 5] = (0.5 * (sig[0, 1] + sig[1, 0]), 0.5 * (sig[0, 2] + sig[2, 0]),
                                            0.5 * (sig[1, 2] + sig[2, 1]))
    sums[0] = power
    if split:  # the eigenpairs of the whole block at once, then the split per element
        sums[1], sums[2] = _split_block(lo, hi, S6, F_out, B, vol, sp_out, sm_out, fp_out, fm_out)
    return bad


@njit(cache=True, parallel=True)
def _element_kernel(x, v, tets, B, vol, par, flags, eps_p_in,
                    F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out, fm_out, sums):
    """:func:`_element_block` over all blocks in parallel; ``sums`` (blocks, 3) their sums (summed in block
    order by the caller, so that the result does not depend on the threads' schedule)."""
    m = tets.shape[0]
    bad = 0
    for blk in prange((m + _BLOCK - 1) // _BLOCK):
        bad += _element_block(blk * _BLOCK, min(m, (blk + 1) * _BLOCK), x, v, tets, B, vol, par, flags, eps_p_in,
                              F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out,
                              fm_out, sums[blk])
    return bad


@njit(cache=True)
def _element_kernel_serial(x, v, tets, B, vol, par, flags, eps_p_in, F_out, eps_out, nu_out, epsp_out, epse_out,
                           sig_out, sp_out, sm_out, f_out, fp_out, fm_out, sums):
    """:func:`_element_kernel` in one thread, the same blocks in the same order (small meshes: see
    ``_PARALLEL_MIN``)."""
    m = tets.shape[0]
    bad = 0
    for blk in range((m + _BLOCK - 1) // _BLOCK):
        bad += _element_block(blk * _BLOCK, min(m, (blk + 1) * _BLOCK), x, v, tets, B, vol, par, flags, eps_p_in,
                              F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out,
                              fm_out, sums[blk])
    return bad


def evaluate_mesh(B: np.ndarray, vol: np.ndarray, x: np.ndarray, v: np.ndarray | None, tets: np.ndarray,
                  material: Material, plastic_strain: np.ndarray | None = None, *, viscosity: bool = True,
                  plasticity: bool = True, split: bool = False, out: dict | None = None) -> ElementState:
    """:func:`ductile.physics.evaluate` on a whole mesh in one compiled pass.

    Parameters are those of :func:`ductile.physics.evaluate`, except that
    ``x`` and ``v`` are the nodal ``(n, 3)`` arrays and ``tets`` the
    connectivity (the kernel gathers the element nodes itself); ``out`` a
    reusable workspace as in :func:`ductile.physics.evaluate_mesh`.
    """
    m = len(tets)
    viscous = bool(viscosity and material.viscous)
    if viscous and v is None:
        raise ValueError("viscosity needs velocities")
    has_p = plastic_strain is not None or plasticity
    eps_p_in = (np.zeros((1, 3, 3)) if plastic_strain is None else np.ascontiguousarray(plastic_strain, dtype=float))
    x = np.ascontiguousarray(x, dtype=float)
    v = np.ascontiguousarray(v if v is not None else np.zeros((1, 3)), dtype=float)
    work = out
    names = ("F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress", "stress_tensile",
             "stress_compressive")
    # without plasticity the plastic strain is zero (not returned) and the elastic strain is the strain
    wanted = {"strain_rate": viscous, "plastic_strain": has_p, "elastic_strain": has_p, "stress_tensile": split,
              "stress_compressive": split}
    o = [work_array(work, k, (m, 3, 3)) if wanted.get(k, True) else np.empty((0, 3, 3)) for k in names]
    f, fp, fm = (work_array(work, k, (m, 4, 3)) if k == "forces" or split else np.empty((0, 4, 3))
                 for k in ("forces", "forces_tensile", "forces_compressive"))
    nu = o[2]
    par = np.array([material.lam, material.mu, material.phi, material.psi, material.elastic_limit,
                    material.plastic_limit], dtype=float)
    flags = np.array([viscous, plastic_strain is not None, bool(plasticity), bool(split)])
    sums = np.zeros(((m + _BLOCK - 1) // _BLOCK, 3))
    kernel = _element_kernel if _parallel(m) else _element_kernel_serial
    bad = kernel(x, v, np.ascontiguousarray(tets), np.ascontiguousarray(B, dtype=float),
                 np.ascontiguousarray(vol, dtype=float), par, flags, eps_p_in,
                 o[0], o[1], nu, o[3], o[4], o[5], o[6], o[7], f, fp, fm, sums)
    scale = None
    if split:
        scale = math.nan if sums[:, 2].any() else float(sums[:, 1].max(initial=0.0))
    return ElementState(o[0], o[1], nu if viscous else None, o[3] if has_p else None,
                        o[4] if has_p else o[1], o[5], o[6] if split else None, o[7] if split else None,
                        f, fp if split else None, fm if split else None, unhealthy=int(bad),
                        viscous_power=float(sums[:, 0].sum()) / 4.0 if viscous else 0.0, split_force_scale=scale)


@njit(cache=True)
def _gather_range(lo, hi, indptr, slots, values, out):
    """``out[n] = sum of values[slots[k]]`` over the incidence of the nodes ``lo .. hi - 1``, each component
    summed in incidence order (three components, the forces, in registers in one pass)."""
    nc = out.shape[1]
    for n in range(lo, hi):
        if nc == 3:
            s0 = s1 = s2 = 0.0
            for k in range(indptr[n], indptr[n + 1]):
                s = slots[k]
                s0 += values[s, 0]
                s1 += values[s, 1]
                s2 += values[s, 2]
            out[n, 0], out[n, 1], out[n, 2] = s0, s1, s2
            continue
        for c in range(nc):
            t = 0.0
            for k in range(indptr[n], indptr[n + 1]):
                t += values[slots[k], c]
            out[n, c] = t


@njit(cache=True, parallel=True)
def _gather(indptr, slots, values, out):
    """:func:`_gather_range` over blocks of nodes in parallel."""
    nn = out.shape[0]
    for blk in prange((nn + _BLOCK - 1) // _BLOCK):
        _gather_range(blk * _BLOCK, min(nn, (blk + 1) * _BLOCK), indptr, slots, values, out)


@njit(cache=True, inline="always")
def _mm_add(fx, fy, fz, atol, sign, z):
    """``z += sign m(f)`` (ductile.element.outer_over_norm): the upper triangle only (``z`` is read
    there; ``f_a f_b / |f|`` is symmetric bit for bit)."""
    nrm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not nrm <= atol:  # a NaN force is kept (as ductile.element.outer_over_norm)
        z[0, 0] += sign * (fx * fx / nrm)
        z[0, 1] += sign * (fx * fy / nrm)
        z[0, 2] += sign * (fx * fz / nrm)
        z[1, 1] += sign * (fy * fy / nrm)
        z[1, 2] += sign * (fy * fz / nrm)
        z[2, 2] += sign * (fz * fz / nrm)


@njit(cache=True, parallel=True)
def _separation_kernel(indptr, slots, fp, fm, atol, vals, vecs):
    """:func:`_separation_block` over blocks of nodes in parallel."""
    nn = vals.shape[0]
    for blk in prange((nn + _BLOCK - 1) // _BLOCK):
        lo, hi = blk * _BLOCK, min(nn, (blk + 1) * _BLOCK)
        _separation_block(lo, hi, indptr, slots, fp, fm, atol, vals, vecs)


@njit(cache=True)
def _separation_block(lo, hi, indptr, slots, fp, fm, atol, vals, vecs):
    """Separation tensors of the nodes ``lo .. hi - 1`` (ductile.element.separation_tensors), then
    their eigenpairs at once, then the largest one with the sign rule of
    ductile.element.largest_eigenpairs (largest |component| positive)."""
    nb = hi - lo
    z, Fp, Fm = np.empty((3, 3)), np.empty(3), np.empty(3)
    S6, w, V = np.empty((nb, 6)), np.empty((nb, 3)), np.empty((nb, 3, 3))
    T, A, R = np.empty((_EIG_ROWS, nb)), np.empty((3, 3)), np.empty((3, 3))
    for n in range(lo, hi):
        z[:, :] = 0.0
        Fp[:] = 0.0
        Fm[:] = 0.0
        for k in range(indptr[n], indptr[n + 1]):
            s = slots[k]
            for a in range(3):
                Fp[a] += fp[s, a]
                Fm[a] += fm[s, a]
            _mm_add(fp[s, 0], fp[s, 1], fp[s, 2], atol, 1.0, z)
            _mm_add(fm[s, 0], fm[s, 1], fm[s, 2], atol, -1.0, z)
        _mm_add(Fp[0], Fp[1], Fp[2], atol, -1.0, z)
        _mm_add(Fm[0], Fm[1], Fm[2], atol, 1.0, z)
        j = n - lo
        S6[j, 0], S6[j, 1], S6[j, 2] = 0.5 * z[0, 0], 0.5 * z[1, 1], 0.5 * z[2, 2]
        S6[j, 3], S6[j, 4], S6[j, 5] = 0.25 * (z[0, 1] + z[0, 1]), 0.25 * (z[0, 2] + z[0, 2]), 0.25 * (z[1, 2] + z[1, 2])
    _eigh_block(S6, nb, w, V, T, A, R)
    for n in range(lo, hi):
        j = n - lo
        vals[n] = w[j, 2]
        k = 0
        for a in range(1, 3):
            if abs(V[j, a, 2]) > abs(V[j, k, 2]):
                k = a
        sg = -1.0 if V[j, k, 2] < 0 else 1.0
        for a in range(3):
            vecs[n, a] = sg * V[j, a, 2]


class NodeGather:
    """Element-to-node sums by a race-free parallel gather (the numba twin of
    :class:`ductile.element.NodeScatter`).

    The incidence ``indptr``/``slots`` lists, per node, the flat slots
    ``4 e + i`` where the node appears in the connectivity.
    """

    def __init__(self, tets: np.ndarray, n_nodes: int) -> None:
        tets = np.asarray(tets, dtype=np.int64)
        self.n_nodes = int(n_nodes)
        self.n_elements = len(tets)
        flat = tets.ravel()
        self.slots = np.argsort(flat, kind="stable").astype(np.int64)
        self.indptr = np.zeros(self.n_nodes + 1, dtype=np.int64)
        np.cumsum(np.bincount(flat, minlength=self.n_nodes), out=self.indptr[1:])

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Sum ``values`` (m, 4, ...) into ``(n_nodes, ...)``."""
        values = np.asarray(values, dtype=float)
        tail = values.shape[2:]
        flat = np.ascontiguousarray(values.reshape(4 * self.n_elements, -1))
        out = np.empty((self.n_nodes, flat.shape[1]))
        if _parallel(self.n_elements):
            _gather(self.indptr, self.slots, flat, out)
        else:
            _gather_range(0, self.n_nodes, self.indptr, self.slots, flat, out)
        return out.reshape((self.n_nodes,) + tail)

    def separation_eigenpairs(self, f_plus: np.ndarray, f_minus: np.ndarray, rtol: float = 1e-14,
                              scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Largest eigenpair of every node's separation tensor
        (:func:`ductile.element.separation_tensors` then
        :func:`ductile.element.largest_eigenpairs`, fused; ``scale`` as there)."""
        fp = np.ascontiguousarray(f_plus, dtype=float).reshape(-1, 3)
        fm = np.ascontiguousarray(f_minus, dtype=float).reshape(-1, 3)
        vals = np.empty(self.n_nodes)
        vecs = np.empty((self.n_nodes, 3))
        atol = el.zero_force_tolerance(fp, fm, rtol, scale)
        if _parallel(self.n_elements):
            _separation_kernel(self.indptr, self.slots, fp, fm, atol, vals, vecs)
        else:  # the same blocks in the same order, in this thread
            for lo in range(0, self.n_nodes, _BLOCK):
                _separation_block(lo, min(self.n_nodes, lo + _BLOCK), self.indptr, self.slots, fp, fm, atol, vals, vecs)
        return vals, vecs


# ---- the stable-step terms (ductile.integrate.element_step_bounds) -----------------------------

_DOUBLE_TOP = el._DOUBLE_TOP  # below -1 + this, r marks a (nearly) double largest root
_FACES = el._FACES  # (4, 3) local nodes of each face (a constant array in the compiled code)


@njit(cache=True, inline="always", error_model="numpy")
def _largest_eig(a00, a11, a22, a01, a02, a12, A, R, w, V):
    """ductile.element.largest_eigenvalues of one block: the trigonometric root on the block scaled by
    its largest entry; Jacobi rotations (on the scaled block, so that their squares neither overflow
    nor underflow) where the largest root is (nearly) double or ``p^3`` underflowed; NaN if not
    finite. (Inlined: the caller's ``error_model`` applies.)"""
    s = max(abs(a00), abs(a11), abs(a22), abs(a01), abs(a02), abs(a12))
    s = s if s > 0 else 1.0
    b0, b1, b2, b3, b4, b5 = a00 / s, a11 / s, a22 / s, a01 / s, a02 / s, a12 / s
    q = (b0 + b1 + b2) / 3.0
    c0, c1, c2 = b0 - q, b1 - q, b2 - q
    p = math.sqrt((c0 * c0 + c1 * c1 + c2 * c2 + 2.0 * (b3 * b3 + b4 * b4 + b5 * b5)) / 6.0)
    det = c0 * (c1 * c2 - b5 * b5) - b3 * (b3 * c2 - b5 * b4) + b4 * (b3 * b5 - c1 * b4)
    r = min(1.0, max(-1.0, det / (2.0 * p ** 3))) if p > 0 else 0.0
    lam = s * (q + 2.0 * p * math.cos(math.acos(r) / 3.0))
    if r >= -1.0 + _DOUBLE_TOP and math.isfinite(lam):
        return lam
    if not (math.isfinite(a00) and math.isfinite(a11) and math.isfinite(a22) and math.isfinite(a01)
            and math.isfinite(a02) and math.isfinite(a12)):
        return math.nan
    _jacobi3(b0, b1, b2, b3, b4, b5, w, V, A, R)
    return s * w[2]


@njit(cache=True, error_model="numpy")
def _bounds_block(lo, hi, x, tets, B, eps_p, par, out):
    """Terms of ductile.integrate.element_step_bounds for the elements ``lo .. hi - 1`` into ``out``
    (rows g, stretch, omega2, c, dt, h: h the smallest height 3 |V| / largest face area, current
    configuration, ductile.element.min_heights). ``par``: lam, mu, phi, psi, rho, viscous, plastic.
    IEEE arithmetic (``error_model="numpy"``): a degenerate element gives inf or NaN terms, as in numpy,
    which the bound's check then refuses naming it."""
    lam, mu, phi, psi, rho = par[0], par[1], par[2], par[3], par[4]
    viscous, plastic = par[5] != 0.0, par[6] != 0.0
    F, C, A, R, V = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    w, P = np.empty(3), np.empty((4, 3))
    for e in range(lo, hi):
        _gradient(x, tets, B, e, F)
        g00 = g11 = g22 = g01 = g02 = g12 = 0.0
        for i in range(4):  # B^T B
            bx, by, bz = B[e, i, 0], B[e, i, 1], B[e, i, 2]
            g00 += bx * bx
            g11 += by * by
            g22 += bz * bz
            g01 += bx * by
            g02 += bx * bz
            g12 += by * bz
        g = _largest_eig(g00, g11, g22, g01, g02, g12, A, R, w, V)
        _ata(F, F, C)
        stretch = _largest_eig(C[0, 0], C[1, 1], C[2, 2], C[0, 1], C[0, 2], C[1, 2], A, R, w, V)
        e00, e11, e22, e01, e02, e12 = C[0, 0] - 1.0, C[1, 1] - 1.0, C[2, 2] - 1.0, C[0, 1], C[0, 2], C[1, 2]
        if plastic:
            e00 -= eps_p[e, 0, 0]
            e11 -= eps_p[e, 1, 1]
            e22 -= eps_p[e, 2, 2]
            e01 -= eps_p[e, 0, 1]
            e02 -= eps_p[e, 0, 2]
            e12 -= eps_p[e, 1, 2]
        tr = lam * (e00 + e11 + e22)
        s_max = max(_largest_eig(0.5 * (2.0 * mu * e00 + tr), 0.5 * (2.0 * mu * e11 + tr),
                                 0.5 * (2.0 * mu * e22 + tr), 0.5 * (2.0 * mu * e01), 0.5 * (2.0 * mu * e02),
                                 0.5 * (2.0 * mu * e12), A, R, w, V), 0.0)
        omega2 = 4.0 * g / rho * ((3.0 * lam + 2.0 * mu) * stretch + s_max)
        c = 4.0 * g / rho * (3.0 * phi + 2.0 * psi) * stretch if viscous else 0.0
        out[0, e], out[1, e], out[2, e], out[3, e] = g, stretch, omega2, c
        out[4, e] = 4.0 / (c + math.sqrt(c * c + 4.0 * omega2))
        for i in range(4):
            n = tets[e, i]
            P[i, 0], P[i, 1], P[i, 2] = x[n, 0], x[n, 1], x[n, 2]
        out[5, e] = _min_height(P)


@njit(cache=True, inline="always")
def _min_height(P):
    """``3 |V| / (largest face area)`` of the tetrahedron ``P`` (4, 3) (ductile.element.min_heights)."""
    d1x, d1y, d1z = P[1, 0] - P[0, 0], P[1, 1] - P[0, 1], P[1, 2] - P[0, 2]
    d2x, d2y, d2z = P[2, 0] - P[0, 0], P[2, 1] - P[0, 1], P[2, 2] - P[0, 2]
    d3x, d3y, d3z = P[3, 0] - P[0, 0], P[3, 1] - P[0, 1], P[3, 2] - P[0, 2]
    vol = abs(d1x * (d2y * d3z - d2z * d3y) - d2x * (d1y * d3z - d1z * d3y) + d3x * (d1y * d2z - d1z * d2y)) / 6.0
    big = 0.0
    for f in range(4):
        i, j, k = _FACES[f, 0], _FACES[f, 1], _FACES[f, 2]
        ux, uy, uz = P[j, 0] - P[i, 0], P[j, 1] - P[i, 1], P[j, 2] - P[i, 2]
        vx, vy, vz = P[k, 0] - P[i, 0], P[k, 1] - P[i, 1], P[k, 2] - P[i, 2]
        cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        a = 0.5 * math.sqrt(cx * cx + cy * cy + cz * cz)
        if a > big or a != a:
            big = a
    return 3.0 * vol / big


@njit(cache=True, parallel=True, error_model="numpy")
def _bounds_kernel(x, tets, B, eps_p, par, out):
    """:func:`_bounds_block` over all blocks in parallel."""
    m = tets.shape[0]
    for blk in prange((m + _BLOCK - 1) // _BLOCK):
        _bounds_block(blk * _BLOCK, min(m, (blk + 1) * _BLOCK), x, tets, B, eps_p, par, out)


def element_step_bounds(x: np.ndarray, tets: np.ndarray, B: np.ndarray, material: Material,
                        plastic_strain: np.ndarray | None = None, viscosity: bool = True) -> dict[str, np.ndarray]:
    """:func:`ductile.integrate.element_step_bounds` on a whole mesh in one compiled pass, with the
    smallest height of every element (``h``, :func:`ductile.element.min_heights`) beside the terms.

    ``x`` the nodal ``(n, 3)`` positions, ``tets`` the ``(m, 4)`` connectivity, ``B`` the ``(m, 4, 3)``
    rest shape gradients, ``plastic_strain`` ``(m, 3, 3)`` or None. Shapes and node indices are
    checked first (the compiled pass does not check bounds): ValueError names the mismatch.
    """
    x = np.ascontiguousarray(x, dtype=float)
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    B = np.ascontiguousarray(B, dtype=float)
    m = len(tets)
    eps_p = np.zeros((1, 3, 3)) if plastic_strain is None else np.ascontiguousarray(plastic_strain, dtype=float)
    if (x.ndim != 2 or x.shape[1] != 3 or tets.shape != (m, 4) or B.shape != (m, 4, 3)
            or (plastic_strain is not None and eps_p.shape != (m, 3, 3))):
        raise ValueError(f"element_step_bounds: x {x.shape}, tets {tets.shape}, B {B.shape}, plastic strain "
                         f"{None if plastic_strain is None else eps_p.shape}: expected (n, 3), (m, 4), (m, 4, 3), "
                         f"(m, 3, 3)")
    if m and (tets.min() < 0 or tets.max() >= len(x)):
        raise ValueError(f"element_step_bounds: node indices {tets.min()}..{tets.max()} outside the {len(x)} nodes")
    par = np.array([material.lam, material.mu, material.phi, material.psi, material.density,
                    float(bool(viscosity and material.viscous)), float(plastic_strain is not None)])
    out = np.empty((6, m))
    args = (x, tets, B, eps_p, par, out)
    if _parallel(m):
        _bounds_kernel(*args)
    else:
        _bounds_block(0, m, *args)
    return dict(zip(("g", "stretch", "omega2", "c", "dt", "h"), out))


def warm_up() -> dict:
    """Compile the kernels or load them from the on-disk cache; seconds and which it was.

    Both the one-thread kernels (a one-element mesh) and, with more than one numba thread, the
    parallel ones (``_PARALLEL_MIN`` separate copies of it, which take them), so that no step of a
    run pays for either.
    """
    from .element import shape_gradients
    from .material import preset

    t0 = time.perf_counter()
    mat = preset("demo_ductile")
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    for copies in (1, _PARALLEL_MIN):
        x = np.tile(pts, (copies, 1))
        tets = np.arange(4 * copies, dtype=np.int64).reshape(copies, 4)
        B, vol = shape_gradients(x[tets])
        es = evaluate_mesh(B, vol, x * 1.01, np.zeros_like(x), tets, mat, np.zeros((copies, 3, 3)), split=True)
        g = NodeGather(tets, len(x))
        g(es.forces)
        assert es.forces_tensile is not None and es.forces_compressive is not None
        g.separation_eigenpairs(es.forces_tensile, es.forces_compressive)
        element_step_bounds(x * 1.01, tets, B, mat, np.zeros((copies, 3, 3)))
    seconds = time.perf_counter() - t0
    kernels = (_element_kernel, _element_kernel_serial, _gather, _gather_range, _separation_kernel,
               _separation_block, _bounds_kernel, _bounds_block)
    hits = sum(sum(k.stats.cache_hits.values()) for k in kernels)
    return {"seconds": seconds, "source": "on-disk cache" if hits else "compiled",
            "threads": int(numba.get_num_threads())}
