"""Compiled fast path (numba): the element physics and the fracture detection in fused kernels.

Installed with the ``[fast]`` extra (``pip install -e ".[fast]"``) and chosen
with ``backend = "numba"`` (scene key ``[physics] backend``, ``--backend numba``
on ``ductile run``/``bench``/``verify``). The numpy path of
:mod:`ductile.element` and :mod:`ductile.physics` stays the definition: the
kernels here compute the same formulas in the same order per element (the
same closed-form eigensolver, :func:`ductile.element.symmetric_eigh`, with a
cyclic Jacobi iteration where numpy falls back to ``eigh``), and the tests
compare both paths whenever numba is installed.

* :func:`evaluate_mesh`: one pass over the elements, parallel (``prange``):
  deformation gradient, strain, strain rate, plastic update, stress,
  tensile/compressive split and the three force sets, and the count of
  elements the step check would refuse (``ElementState.unhealthy``).
* :class:`NodeGather`: the element-to-node sum as a per-node gather over the
  node-to-element incidence (CSR), parallel over nodes and free of races;
  ``separation_eigenpairs`` fuses the separation tensor of every node with its
  largest eigenpair.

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

__all__ = ["evaluate_mesh", "NodeGather", "warm_up"]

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
def _eigh3(a00, a11, a22, a01, a02, a12, w, V, A, R):
    """Ascending eigenvalues into ``w`` (3,) and eigenvectors (columns) into ``V`` (3, 3).

    The closed form of :func:`ductile.element._closed_form_eigh`, written per element;
    where that one is not trusted, Jacobi rotations (``A``, ``R``: their 3x3 scratch).
    """
    if a01 == 0.0 and a02 == 0.0 and a12 == 0.0 and a00 == a11 and a11 == a22 and math.isfinite(a00):
        # a finite multiple of I (zero at rest): what the Jacobi fallback below returns for it (its
        # diagonal as given, signed zeros included), without the call
        w[0], w[1], w[2] = a00, a11, a22
        for a in range(3):
            for b in range(3):
                V[a, b] = 1.0 if a == b else 0.0
        return
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    ok = p > 1e-10 * abs(q)
    if ok:
        r = min(1.0, max(-1.0, det / (2.0 * p ** 3)))
    else:
        r = 0.0
    phi = math.acos(r) / 3.0
    top = r >= 0
    iso = q + 2.0 * p * math.cos(phi if top else phi + 2.0 * math.pi / 3.0)
    m00, m11, m22 = a00 - iso, a11 - iso, a22 - iso
    c0x, c0y, c0z = a01 * a12 - a02 * m11, a02 * a01 - m00 * a12, m00 * m11 - a01 * a01
    c1x, c1y, c1z = a01 * m22 - a02 * a12, a02 * a02 - m00 * m22, m00 * a12 - a01 * a02
    c2x, c2y, c2z = m11 * m22 - a12 * a12, a12 * a02 - a01 * m22, a01 * a12 - m11 * a02
    n0 = c0x * c0x + c0y * c0y + c0z * c0z
    n1 = c1x * c1x + c1y * c1y + c1z * c1z
    n2 = c2x * c2x + c2y * c2y + c2z * c2z
    if n0 >= n1 and n0 >= n2:
        best, nx, ny, nz = n0, c0x, c0y, c0z
    elif n1 >= n2:
        best, nx, ny, nz = n1, c1x, c1y, c1z
    else:
        best, nx, ny, nz = n2, c2x, c2y, c2z
    mn2 = m00 * m00 + m11 * m11 + m22 * m22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    ok = ok and best > (1e-6 * mn2) ** 2 and math.isfinite(best)
    if ok:
        inv = 1.0 / math.sqrt(best)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        ax, ay, az = abs(nx), abs(ny), abs(nz)
        if ax <= ay and ax <= az:
            nj, ex, ey, ez = nx, 1.0, 0.0, 0.0
        elif ay <= az:
            nj, ex, ey, ez = ny, 0.0, 1.0, 0.0
        else:
            nj, ex, ey, ez = nz, 0.0, 0.0, 1.0
        ux, uy, uz = ex - nj * nx, ey - nj * ny, ez - nj * nz
        un = 1.0 / math.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux * un, uy * un, uz * un
        wx, wy, wz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
        Aux, Auy, Auz = a00 * ux + a01 * uy + a02 * uz, a01 * ux + a11 * uy + a12 * uz, a02 * ux + a12 * uy + a22 * uz
        Awx, Awy, Awz = a00 * wx + a01 * wy + a02 * wz, a01 * wx + a11 * wy + a12 * wz, a02 * wx + a12 * wy + a22 * wz
        c00 = ux * Aux + uy * Auy + uz * Auz
        c11 = wx * Awx + wy * Awy + wz * Awz
        c01 = ux * Awx + uy * Awy + uz * Awz
        half, mean = 0.5 * (c00 - c11), 0.5 * (c00 + c11)
        rad = math.hypot(half, c01)
        theta = 0.5 * math.atan2(c01, half)
        cs, sn = math.cos(theta), math.sin(theta)
        ok = 2.0 * rad > _PAIR_RTOL * (abs(mean) + rad + abs(iso))
    if not ok:
        if not (math.isfinite(a00) and math.isfinite(a11) and math.isfinite(a22) and math.isfinite(a01)
                and math.isfinite(a02) and math.isfinite(a12)):
            w[:] = np.nan
            V[:, :] = np.nan
            return
        _jacobi3(a00, a11, a22, a01, a02, a12, w, V, A, R)
        return
    lam = (nx * (a00 * nx + a01 * ny + a02 * nz) + ny * (a01 * nx + a11 * ny + a12 * nz)
           + nz * (a02 * nx + a12 * ny + a22 * nz))
    lo, hi = (2, 0) if top else (0, 1)
    w[lo] = lam
    w[hi] = mean - rad
    w[hi + 1] = mean + rad
    V[0, lo], V[1, lo], V[2, lo] = nx, ny, nz
    V[0, hi], V[1, hi], V[2, hi] = cs * wx - sn * ux, cs * wy - sn * uy, cs * wz - sn * uz
    V[0, hi + 1], V[1, hi + 1], V[2, hi + 1] = cs * ux + sn * wx, cs * uy + sn * wy, cs * uz + sn * wz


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
def _split(sig, w, V, sp, sm, A, R):
    """ductile.element.split_stress of one element."""
    _eigh3(sig[0, 0], sig[1, 1], sig[2, 2], 0.5 * (sig[0, 1] + sig[1, 0]), 0.5 * (sig[0, 2] + sig[2, 0]),
           0.5 * (sig[1, 2] + sig[2, 1]), w, V, A, R)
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


@njit(cache=True)
def _element_block(lo, hi, x, v, tets, B, vol, par, flags, eps_p_in,
                   F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out, fm_out):
    """Every output of ductile.physics.evaluate for the elements ``lo .. hi - 1``.

    One call per block of elements, with the per-element helpers inlined: a call per element would
    pass (and reference-count) some thirty array arguments, which cost more than its arithmetic.
    ``par`` holds lambda, mu, phi, psi and the two plastic limits; ``flags`` viscous, plastic (a
    plastic strain is given), update (plasticity on) and split.
    """
    lam, mu, phi, psi, g1, g2 = par[0], par[1], par[2], par[3], par[4], par[5]
    viscous, plastic, update, split = flags[0], flags[1], flags[2], flags[3]
    F, Fd, eps, ep, dev = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    sig, nu, sp, sm = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    G, V, w, A, R = np.empty((3, 3)), np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    bad = 0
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
                epse_out[e, a, b] = ee
                sig[a, b] = (2.0 * mu) * ee
                F_out[e, a, b] = F[a, b]
                eps_out[e, a, b] = eps[a, b]
                epsp_out[e, a, b] = ep[a, b]
            sig[a, a] += tr
        if viscous:
            _viscous_stress(v, tets, B, e, F, Fd, nu, phi, psi, sig, nu_out)
        for a in range(3):
            for b in range(3):
                sig_out[e, a, b] = sig[a, b]
        _forces_of(F, sig, B, e, vol[e], G, f_out)
        if split:
            _split(sig, w, V, sp, sm, A, R)
            for a in range(3):
                for b in range(3):
                    sp_out[e, a, b] = sp[a, b]
                    sm_out[e, a, b] = sm[a, b]
            _forces_of(F, sp, B, e, vol[e], G, fp_out)
            _forces_of(F, sm, B, e, vol[e], G, fm_out)
        if not _healthy(F, f_out, e):
            bad += 1
    return bad


@njit(cache=True, parallel=True)
def _element_kernel(x, v, tets, B, vol, par, flags, eps_p_in,
                    F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out, fm_out):
    m = tets.shape[0]
    bad = 0
    for blk in prange((m + _BLOCK - 1) // _BLOCK):
        bad += _element_block(blk * _BLOCK, min(m, (blk + 1) * _BLOCK), x, v, tets, B, vol, par, flags, eps_p_in,
                       F_out, eps_out, nu_out, epsp_out, epse_out, sig_out, sp_out, sm_out, f_out, fp_out, fm_out)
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
    o = [work_array(work, k, (m, 3, 3)) if (k != "strain_rate" or viscous)
           and (not k.startswith("stress_") or split) else np.empty((0, 3, 3)) for k in names]
    f, fp, fm = (work_array(work, k, (m, 4, 3)) if k == "forces" or split else np.empty((0, 4, 3))
                 for k in ("forces", "forces_tensile", "forces_compressive"))
    nu = o[2]
    par = np.array([material.lam, material.mu, material.phi, material.psi, material.elastic_limit,
                    material.plastic_limit], dtype=float)
    flags = np.array([viscous, plastic_strain is not None, bool(plasticity), bool(split)])
    bad = _element_kernel(x, v, np.ascontiguousarray(tets), np.ascontiguousarray(B, dtype=float),
                    np.ascontiguousarray(vol, dtype=float), par, flags, eps_p_in,
                    o[0], o[1], nu, o[3], o[4], o[5], o[6], o[7], f, fp, fm)
    return ElementState(o[0], o[1], nu if viscous else None, o[3] if has_p else None,
                        o[4], o[5], o[6] if split else None, o[7] if split else None,
                        f, fp if split else None, fm if split else None, unhealthy=int(bad))


@njit(cache=True, parallel=True)
def _gather(indptr, slots, values, out):
    for n in prange(out.shape[0]):
        for c in range(out.shape[1]):
            s = 0.0
            for k in range(indptr[n], indptr[n + 1]):
                s += values[slots[k], c]
            out[n, c] = s


@njit(cache=True, inline="always")
def _mm_add(fx, fy, fz, atol, sign, z):
    nrm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not nrm <= atol:  # a NaN force is kept (as ductile.element.outer_over_norm)
        f = (fx, fy, fz)
        for a in range(3):
            for b in range(3):
                z[a, b] += sign * (f[a] * f[b] / nrm)


@njit(cache=True, parallel=True)
def _separation_kernel(indptr, slots, fp, fm, atol, vals, vecs):
    nn = vals.shape[0]
    for blk in prange((nn + _BLOCK - 1) // _BLOCK):
        z = np.empty((3, 3))
        Fp = np.empty(3)
        Fm = np.empty(3)
        w = np.empty(3)
        V, A, R = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        for n in range(blk * _BLOCK, min(nn, (blk + 1) * _BLOCK)):
            _separation_node(n, indptr, slots, fp, fm, atol, z, Fp, Fm, w, V, A, R, vals, vecs)


@njit(cache=True, inline="always")
def _separation_node(n, indptr, slots, fp, fm, atol, z, Fp, Fm, w, V, A, R, vals, vecs):
    """Separation tensor of node ``n`` (ductile.element.separation_tensors) and its largest eigenpair."""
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
    _eigh3(0.5 * z[0, 0], 0.5 * z[1, 1], 0.5 * z[2, 2], 0.25 * (z[0, 1] + z[1, 0]),
           0.25 * (z[0, 2] + z[2, 0]), 0.25 * (z[1, 2] + z[2, 1]), w, V, A, R)
    vals[n] = w[2]
    k = 0  # sign rule of ductile.element.largest_eigenpairs: largest |component| positive
    for a in range(1, 3):
        if abs(V[a, 2]) > abs(V[k, 2]):
            k = a
    sg = -1.0 if V[k, 2] < 0 else 1.0
    for a in range(3):
        vecs[n, a] = sg * V[a, 2]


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
        _gather(self.indptr, self.slots, flat, out)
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
        _separation_kernel(self.indptr, self.slots, fp, fm, el.zero_force_tolerance(fp, fm, rtol, scale), vals, vecs)
        return vals, vecs


def warm_up() -> dict:
    """Compile the kernels or load them from the on-disk cache; seconds and which it was."""
    from .mesh import TetMesh
    from .material import preset

    t0 = time.perf_counter()
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    mesh = TetMesh(pts, np.array([[0, 1, 2, 3]]))
    from .element import shape_gradients

    B, vol = shape_gradients(pts[None])
    es = evaluate_mesh(B, vol, pts * 1.01, np.zeros((4, 3)), mesh.tets, preset("demo_ductile"), np.zeros((1, 3, 3)),
                       split=True)
    g = NodeGather(mesh.tets, 4)
    g(es.forces)
    assert es.forces_tensile is not None and es.forces_compressive is not None
    g.separation_eigenpairs(es.forces_tensile, es.forces_compressive)
    seconds = time.perf_counter() - t0
    hits = sum(sum(k.stats.cache_hits.values()) for k in (_element_kernel, _gather, _separation_kernel))
    return {"seconds": seconds, "source": "on-disk cache" if hits else "compiled",
            "threads": int(numba.get_num_threads())}
