"""The fast paths agree with the definitions (equivalence tests, not timing tests).

* :func:`ductile.element.symmetric_eigh` (closed form and fallback rule) against
  ``numpy.linalg.eigh`` on random, degenerate and nearly degenerate
  matrices, and the compiled eigensolver bit for bit against it;
* the numpy kernels against a copy of the einsum/eigh/bincount
  kernels they replaced (kept here only, as the reference), on committed
  meshes under a random nonlinear deformation;
* what is particular to the numba driver (:mod:`ductile.backends.numba_driver`): parallel
  blocks against one thread, warm-up, the step bounds' faults, and the fracture events of
  built-in scenes on both backends (where an event differs, the deciding values are shown to
  be a tie); the element fields of both backends are compared bit for bit in
  ``tests/test_kernels.py`` (the ``backend`` fixture of ``tests/conftest.py``);
* the event order: near-ties go by node index.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import deformed_mesh

from ductile import element as el
from ductile.fracture.model import TIE_RTOL, event_order
from ductile.material import Material
from ductile.physics import evaluate

MAT = Material(lam=4.0e4, mu=2.5e4, phi=5.0, psi=9.0, elastic_limit=0.01, plastic_limit=0.05)
#: Agreement of two float64 implementations of the same formulas with other summation orders
#: and another (backward-stable) eigensolver: rounding is ~1e-15 relative to a field's scale;
#: the project's bar is 1e-12 relative.
RTOL = 1e-12


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# ---- closed-form eigensolver ----------------------------------------------------------------

def _spectra(rng, m=4000):
    Q = np.linalg.qr(rng.standard_normal((m, 3, 3)))[0]
    out = {"random": None}
    for name, d in [("double", [1, 1, 3]), ("double_zero", [0, 0, 3]), ("triple", [2, 2, 2]),
                    ("zero", [0, 0, 0]), ("uniaxial_compression", [0, 0, -5]), ("near_1e-8", [1, 1 + 1e-8, 3]),
                    ("near_1e-13", [1, 1 + 1e-13, -2]), ("near_isotropic", [1, 1 + 1e-9, 1 - 1e-9]),
                    ("large_shift", [1e6, 1e6 + 1, 1e6 + 2]), ("mixed_signs", [-3, 0.5, 2])]:
        D = np.array(d, float) * rng.uniform(0.5, 2, size=(m, 1))
        A = np.einsum("eij,ej,ekj->eik", Q, D, Q)
        out[name] = 0.5 * (A + np.swapaxes(A, 1, 2))
    A = rng.standard_normal((m, 3, 3))
    out["random"] = A + np.swapaxes(A, 1, 2)
    diag = np.zeros((m, 3, 3))
    diag[:, [0, 1, 2], [0, 1, 2]] = rng.standard_normal((m, 3))
    out["diagonal"] = diag
    return out


def _assert_like_eigh(A, w, V):
    """Eigenpairs ``w`` (ascending), ``V`` (columns) of ``A`` against numpy.linalg.eigh."""
    w0, V0 = np.linalg.eigh(A)
    scale = np.maximum(np.abs(w0).max(axis=1), 1e-300)
    # backward-stable 3x3 eigensolvers: eigenvalues and residuals to a few u * |A|; 1e-13 ~ 450 u
    assert (np.abs(w - w0).max(axis=1) <= 1e-13 * scale + 1e-300).all()
    res = np.abs(np.einsum("eij,ejk->eik", A, V) - V * w[:, None, :]).max(axis=(1, 2))
    assert (res <= 1e-13 * scale + 1e-300).all()
    assert np.abs(np.einsum("eji,ejk->eik", V, V) - np.eye(3)).max() <= 1e-13
    # the split sum_k max(0, w_k) v_k v_k^T is a continuous function of A: the same to rounding
    P = np.matmul(V * np.maximum(w, 0)[:, None, :], np.swapaxes(V, 1, 2))
    P0 = np.matmul(V0 * np.maximum(w0, 0)[:, None, :], np.swapaxes(V0, 1, 2))
    assert (np.abs(P - P0).max(axis=(1, 2)) <= 1e-13 * scale + 1e-300).all()
    # eigenvectors of well-separated eigenvalues agree up to sign; their error is u |A| / gap
    # for both solvers, so the bound is 1e-13 |A| / gap where the gap exceeds 1e-3 |A|
    for k in range(3):
        gap = np.min(np.abs(w0[:, [k]] - np.delete(w0, k, axis=1)), axis=1)
        ok = gap > 1e-3 * scale
        d = np.minimum(np.abs(V[ok, :, k] - V0[ok, :, k]), np.abs(V[ok, :, k] + V0[ok, :, k])).max(axis=1)
        assert (d <= 1e-13 * scale[ok] / gap[ok]).all()
    return scale


@pytest.mark.parametrize("name", list(_spectra(np.random.default_rng(0), 2)))
def test_symmetric_eigh_matches_numpy_eigh(name):
    A = _spectra(np.random.default_rng(7))[name]
    _assert_like_eigh(A, *el.symmetric_eigh(A))


@pytest.mark.parametrize("name", list(_spectra(np.random.default_rng(0), 2)))
def test_numba_eigensolver_is_the_numpy_one(name):
    """The compiled eigensolver runs the same kernel text (closed form, the fallback rule where it
    is not trusted) block by block: the same bits as the numpy driver's, hence the same bounds
    against LAPACK. Expected: exact equality."""
    fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    A = _spectra(np.random.default_rng(7))[name]
    w, V = np.empty((len(A), 3)), np.empty((len(A), 3, 3))
    fast.eigh_stack(A, w, V)
    _assert_like_eigh(A, w, V)
    wn, Vn = el.symmetric_eigh(A)
    assert np.array_equal(w, wn) and np.array_equal(V, Vn)


@pytest.mark.parametrize("driver", ["numpy", "numba"])
def test_eigensolver_edge_cases(driver):
    """Zero and multiples of I come back as given (signed zeros included); NaN or inf gives NaN;
    a tiny matrix (1e-110: ``p**3`` underflows to 0) is solved, not a division by zero. Expected
    values exact where given back, else to 1e-15 relative (a few ulp of the rounding)."""
    A = np.array([np.zeros((3, 3)), 2.0 * np.eye(3), -0.0 * np.eye(3), np.diag([np.nan, 1, 1]),
                  np.diag([np.inf, np.inf, np.inf]), np.diag([1.0, 2.0, 3.0]),
                  1e-110 * np.array([[1, 0.5, 0], [0.5, 2, 0], [0, 0, 3]])])
    A[2][~np.eye(3, dtype=bool)] = 0.0
    if driver == "numba":
        fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
        w, V = np.empty((len(A), 3)), np.empty((len(A), 3, 3))
        fast.eigh_stack(A, w, V)
    else:
        w, V = el.symmetric_eigh(A)
    assert w[0].tolist() == [0.0, 0.0, 0.0] and w[1].tolist() == [2.0, 2.0, 2.0]
    assert np.signbit(w[2]).all() and (V[:3] == np.eye(3)).all()
    assert np.isnan(w[3]).all() and np.isnan(V[3]).all() and np.isnan(w[4]).all() and np.isnan(V[4]).all()
    assert w[5] == pytest.approx([1.0, 2.0, 3.0], rel=1e-15)
    assert w[6] == pytest.approx(np.linalg.eigvalsh(np.array([[1, 0.5, 0], [0.5, 2, 0], [0, 0, 3]])) * 1e-110, rel=1e-15)


@pytest.mark.parametrize("name", list(_spectra(np.random.default_rng(0), 2)))
def _near_double_top(rng, m=4000):
    """Spectra ``(-2, 1 - d, 1)`` with ``d`` from 1e-5 to 0.3: ``1 + r`` on both sides of the
    closed form's hand-over to LAPACK (``1e-4``), where ``acos`` is worst conditioned."""
    Q = np.linalg.qr(rng.standard_normal((m, 3, 3)))[0]
    d = 10.0 ** rng.uniform(-5, -0.5, m)
    D = np.stack([-2.0 + 0 * d, 1.0 - d, 1.0 + 0 * d], 1) * rng.uniform(0.5, 2, size=(m, 1))
    A = np.einsum("eij,ej,ekj->eik", Q, D, Q)
    return 0.5 * (A + np.swapaxes(A, 1, 2))


#: The closed form's error next to its hand-over to LAPACK: ``acos`` amplifies the rounding of
#: ``r`` by ``1 / sqrt(1 + r) <= 1 / sqrt(1e-4) = 100``, on ``u |q|``-sized terms: about
#: ``c 1.1e-14`` with ``c`` a few (2.6 measured at the 1e-6 threshold this replaced); bound
#: ``5e-14 (|q| + p)``.
LAMBDA_MAX_TOL = 5e-14


def _qp(A):
    q = np.trace(A, axis1=1, axis2=2) / 3
    return np.abs(q) + np.sqrt(((A - q[:, None, None] * np.eye(3)) ** 2).sum(axis=(1, 2)) / 6)


@pytest.mark.parametrize("name", list(_spectra(np.random.default_rng(0), 2)) + ["near_double_top"])
def test_largest_eigenvalues_match_numpy_eigvalsh(name):
    """The eigenvalue-only closed form of the stable-step bounds against LAPACK (bound above)."""
    rng = np.random.default_rng(7)
    A = _near_double_top(rng) if name == "near_double_top" else _spectra(rng)[name]
    ref = np.linalg.eigvalsh(A)[:, -1]
    assert (np.abs(el.largest_eigenvalues(A) - ref) <= LAMBDA_MAX_TOL * _qp(A) + 1e-300).all()


@pytest.mark.parametrize("scale", [1e-200, 1.0, 1e200])
def test_numba_largest_eigenvalue_matches_numpy_eigvalsh(scale):
    """The compiled per-block version (the same kernels: the closed form, the fallback rule on the
    scaled block) on every spectrum above, scaled by 1e-200, 1 and 1e200 (the rotations'
    squares would under- or overflow on the unscaled block). Expected: the same bound, and the
    numpy driver's values bit for bit."""
    fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from numba import njit

    @njit
    def run(a):
        out = np.empty(len(a))
        A, R, V, w = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
        for j in range(len(a)):
            out[j] = fast._largest_eig(a[j], A, R, w, V)
        return out

    rng = np.random.default_rng(8)
    for A in [*_spectra(rng, 500).values(), _near_double_top(rng, 500)]:
        ref = np.linalg.eigvalsh(A)[:, -1]
        assert (np.abs(run(A * scale) / scale - ref) <= LAMBDA_MAX_TOL * _qp(A) + 1e-300).all()
        assert np.array_equal(run(A * scale), el.largest_eigenvalues(A * scale))
    edge = np.array([np.zeros((3, 3)), np.diag([np.nan, 1, 1]), np.diag([np.inf, 1, 1]), np.diag([-5.0, 0, 0])])
    got = run(edge * scale)
    assert got[0] == 0.0 and np.isnan(got[1:3]).all() and abs(got[3]) <= 1e-15 * 5 * scale


def test_largest_eigenvalues_edge_cases():
    """Scaled by the largest entry first: 1e-200 I and 1e300 I come back exactly (no underflow of
    ``p^3``, no overflow); zero gives 0, NaN or inf NaN; a uniaxial compression (double largest
    eigenvalue 0) gives exactly 0 (eigvalsh); leading axes are kept."""
    A = np.array([np.zeros((3, 3)), 1e-200 * np.eye(3), 1e300 * np.eye(3), np.diag([np.nan, 1, 1]),
                  np.diag([np.inf, 1, 1]), np.diag([0.0, -5.0, 0.0])])
    w = el.largest_eigenvalues(A)
    assert w[:3].tolist() == [0.0, 1e-200, 1e300] and np.isnan(w[3:5]).all() and w[5] == 0.0
    assert el.largest_eigenvalues(A[:4].reshape(2, 2, 3, 3)).shape == (2, 2)
    assert el.largest_eigenvalues(np.zeros((0, 3, 3))).shape == (0,)


def test_closed_form_carries_the_generic_case():
    """The numpy fallback is for repeated pairs only: random matrices stay in the closed form."""
    from ductile.kernels.eigen import closed_form_eigh

    A = _spectra(np.random.default_rng(3))["random"]
    w, V = np.empty((3, len(A))), np.empty((3, 3, len(A)))
    bad = closed_form_eigh(np.moveaxis(A, 0, -1), w, V)
    assert bad.mean() < 1e-3


# ---- the replaced numpy kernels, kept here as the reference ---------------------------------

def _old_evaluate(B, vol, x, v, mat, eps_p):
    F = np.einsum("eia,eib->eab", x, B)
    eps = np.einsum("eka,ekb->eab", F, F) - np.eye(3)
    from ductile.plasticity import plastic_update

    eps_p = plastic_update(eps, eps_p, mat.elastic_limit, mat.plastic_limit)
    ee = eps - eps_p

    def iso(t, a, b):
        return a * np.trace(t, axis1=1, axis2=2)[:, None, None] * np.eye(3) + 2.0 * b * t

    Fd = np.einsum("eia,eib->eab", v, B)
    A = np.einsum("eka,ekb->eab", F, Fd)
    nu = A + np.swapaxes(A, 1, 2)
    sigma = iso(ee, mat.lam, mat.mu) + iso(nu, mat.phi, mat.psi)

    def forces(s):
        G = np.einsum("eab,ebc->eac", F, s)
        return -0.5 * vol[:, None, None] * np.einsum("eac,eic->eia", G, B)

    w, n = np.linalg.eigh(0.5 * (sigma + np.swapaxes(sigma, 1, 2)))
    sp = np.einsum("eak,ek,ebk->eab", n, np.maximum(w, 0.0), n)
    sm = np.einsum("eak,ek,ebk->eab", n, np.minimum(w, 0.0), n)
    return {"F": F, "strain": eps, "strain_rate": nu, "plastic_strain": eps_p, "stress": sigma,
            "stress_tensile": sp, "stress_compressive": sm, "forces": forces(sigma),
            "forces_tensile": forces(sp), "forces_compressive": forces(sm)}


def _old_scatter(values, tets, n):
    flat = values.reshape(len(values) * 4, -1)
    out = np.stack([np.bincount(tets.ravel(), weights=flat[:, c], minlength=n) for c in range(flat.shape[1])], 1)
    return out.reshape((n,) + values.shape[2:])


def _old_separation(fp, fm, tets, n, rtol=1e-14):
    atol = rtol * max(np.abs(fp).max(), np.abs(fm).max())

    def mm(a):
        nrm = np.linalg.norm(a, axis=-1)
        keep = nrm > atol
        out = a[..., :, None] * a[..., None, :] / np.where(keep, nrm, 1.0)[..., None, None]
        return np.where(keep[..., None, None], out, 0.0)

    zeta = 0.5 * (-mm(_old_scatter(fp, tets, n)) + _old_scatter(mm(fp), tets, n)
                  + mm(_old_scatter(fm, tets, n)) - _old_scatter(mm(fm), tets, n))
    w, V = np.linalg.eigh(0.5 * (zeta + np.swapaxes(zeta, 1, 2)))
    return w[:, -1], w[:, -2], V[:, :, -1]


def _deformed(mesh_name: str, seed: int):
    return deformed_mesh(mesh_name, seed)


def _unit_sign(V):
    k = np.argmax(np.abs(V), axis=1)
    return V * np.where(V[np.arange(len(V)), k] < 0, -1.0, 1.0)[:, None]


@pytest.mark.parametrize("mesh_name", ["bar.msh", "sphere.msh"])
def test_numpy_kernels_agree_with_the_replaced_ones(mesh_name):
    m, x, v, eps_p = _deformed(mesh_name, 11)
    B, vol = el.shape_gradients(m.points[m.tets])
    es = evaluate(B, vol, x[m.tets], v[m.tets], MAT, eps_p, viscosity=True, plasticity=True, split=True)
    old = _old_evaluate(B, vol, x[m.tets], v[m.tets], MAT, eps_p)
    for k, ref in old.items():
        assert _rel(getattr(es, k), ref) <= RTOL, k
    n = m.n_nodes
    op = el.NodeScatter(m.tets, n)
    assert _rel(op(es.forces), _old_scatter(old["forces"], m.tets, n)) <= RTOL
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, m.tets, n, scatter_op=op)
    vals, vecs = el.largest_eigenpairs(zeta)
    ref_vals, second, ref_vecs = _old_separation(old["forces_tensile"], old["forces_compressive"], m.tets, n)
    assert _rel(vals, ref_vals) <= RTOL
    # normals where the largest eigenvalue is separated (gap > 1e-3 of the node's scale): their
    # rounding error is u |zeta| / gap < 1e-12
    sep = (ref_vals - second) > 1e-3 * np.abs(ref_vals).max()
    assert sep.mean() > 0.5
    assert np.abs(vecs[sep] - _unit_sign(ref_vecs[sep])).max() <= 1e-10


def test_event_order_ties_go_by_node_index():
    v = 5.0
    nodes = np.array([7, 2, 1, 9])
    # 7 and 2 tie (1e-14 apart: rounding), 9 is 1e-9 above them (a real difference), 1 is below
    vals = np.array([v, v * (1 + 1e-14), 3.0, v * (1 + 1e-9)])
    assert event_order(nodes, vals).tolist() == [9, 2, 7, 1]
    assert TIE_RTOL == 1e-12


def test_thesis_cube_first_fracture_is_a_tie():
    """Why the symmetric thesis cube cannot be a golden trace (the committed trace starts from a
    perturbed cube): at its first fracture the cube's symmetry makes nodes 0 and 3 fail with
    eigenvalues equal to rounding, and node 0's largest separation eigenvalue is doubly repeated
    (the normal is any vector of a plane), so the order and the normal are decided by rounding."""
    from ductile_verification.cases.thesis import expanding_cube

    sim = expanding_cube()
    tau = sim.material.toughness
    for _ in range(200):  # step to the state at which the first fracture is decided
        s = sim.state
        es = sim.evaluate(split=True)
        zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, s.tets, s.n_nodes)
        w = np.linalg.eigvalsh(zeta)
        failing = np.flatnonzero(w[:, -1] > tau)
        if failing.size:
            break
        sim.step(1)
    assert {0, 3} <= set(failing.tolist())
    assert abs(w[0, -1] - w[3, -1]) <= 1e-12 * w[0, -1]
    assert abs(w[0, -1] - w[0, -2]) <= 1e-12 * w[0, -1]


# ---- numba against numpy -----------------------------------------------------------------------

def test_sums_of_the_evaluation_equal_the_reference_reductions(backend):
    """Every backend's evaluation also sums the viscous power and takes the force scale of the split;
    the reference is :func:`ductile.energy.viscous_power` and :func:`ductile.element.max_abs` of the
    returned arrays: the same kernel and the same sum, so exactly equal; without viscosity and split
    0 and None; without plasticity no plastic strain and no copy of the strain."""
    from ductile import energy as en

    m, x, v, eps_p = _deformed("sphere.msh", 3)
    B, vol = el.shape_gradients(m.points[m.tets])
    b = backend.evaluate_mesh(B, vol, x, v, m.tets, MAT, eps_p, viscosity=True, plasticity=True, split=True)
    assert b.viscous_power == en.viscous_power(b.strain_rate, vol, MAT) and b.viscous_power > 0
    assert b.split_force_scale == el.max_abs(b.forces_tensile, b.forces_compressive)
    c = backend.evaluate_mesh(B, vol, x, v, m.tets, MAT, None, viscosity=False, plasticity=False)
    assert c.viscous_power == 0.0 and c.split_force_scale is None
    assert c.plastic_strain is None and c.elastic_strain is c.strain
    x = x.copy()
    x[m.tets[3, 1]] = np.nan
    d = backend.evaluate_mesh(B, vol, x, v, m.tets, MAT, None, viscosity=True, plasticity=False, split=True)
    assert math.isnan(d.split_force_scale) and math.isnan(el.max_abs(d.forces_tensile, d.forces_compressive))


def test_numba_parallel_and_one_thread_give_the_same_bits(monkeypatch):
    """Small meshes run the kernels in the calling thread, large ones in parallel, over the same
    blocks: the results must be the same bit for bit (fields, sums, gathers, separation pairs),
    whatever the threads' schedule. Expected: exact equality. (With one numba thread this checks
    the two compiled code paths, not a schedule.)"""
    fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    m, x, v, eps_p = _deformed("bar.msh", 8)
    B, vol = el.shape_gradients(m.points[m.tets])
    runs = []
    for parallel in (False, True):  # one thread, then the parallel kernels
        monkeypatch.setattr(fast, "_parallel", lambda m, p=parallel: p)
        es = fast.evaluate_mesh(B, vol, x, v, m.tets, MAT, eps_p, viscosity=True, plasticity=True, split=True)
        g = fast.NodeGather(m.tets, m.n_nodes)
        runs.append([es.forces, es.forces_tensile, es.stress_compressive, es.plastic_strain, es.viscous_power,
                     es.split_force_scale, g(es.forces), *g.separation_eigenpairs(es.forces_tensile,
                                                                                  es.forces_compressive),
                     *fast.element_step_bounds(x, m.tets, B, MAT, eps_p).values()])
    assert m.n_elements > 2 * 512  # more than one block per thread
    for a, b in zip(*runs):
        assert np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64))


def test_numba_warm_up_loads_every_kernel_a_run_takes():
    """``warm_up`` must leave no compile or cache load to a run's first step: in a fresh
    process, after it, every kernel the paths call (one-thread, and parallel with two or more
    numba threads) has a compiled signature, and a second process loads them from the cache.
    Expected: all eight kernels typed with 2 threads, the one-thread ones with 1; second source
    "on-disk cache"."""
    pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    import json
    import os
    import subprocess
    import sys

    code = ("import json; from ductile.backends import numba_driver as fast; w = fast.warm_up(); print(json.dumps(dict(w, typed={"
            "k: len(getattr(fast, k).signatures) for k in ('_element_kernel', '_element_block', "
            "'_gather', '_gather_range', '_separation_kernel', '_separation_block', '_bounds_kernel', "
            "'_bounds_block')})))")
    for threads, parallel in (("2", 1), ("1", 0)):
        env = dict(os.environ, NUMBA_NUM_THREADS=threads)
        runs = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                                          text=True).stdout) for _ in range(2)]
        typed = runs[1]["typed"]
        assert all(typed[k] >= 1 for k in ("_element_block", "_gather_range", "_separation_block",
                                           "_bounds_block"))
        assert all((typed[k] >= 1) == bool(parallel) for k in ("_element_kernel", "_gather", "_separation_kernel",
                                                               "_bounds_kernel"))
        assert runs[1]["source"] == "on-disk cache" and runs[1]["threads"] == int(threads)


@pytest.mark.parametrize("plastic,viscous,compressed", [(True, True, False), (False, False, False),
                                                        (False, True, True)])
def test_numba_step_bounds_agree_with_numpy(monkeypatch, plastic, viscous, compressed):
    """The compiled stable-step terms against ductile.integrate.element_step_bounds and
    ductile.element.min_heights on a deformed committed mesh (or the same mesh compressed to 0.9
    along x, where ``F^T F`` and ``S`` have a double largest eigenvalue in every element, so that
    both paths take their fallbacks), one thread and parallel, and the bound they give.
    Expected: 1e-12 of each field's scale (the same formulas in another summation order; the
    eigenvalues are within 5e-14 of LAPACK on either path); the same limiting node and element
    (the deformed mesh only: the compressed one's nodes tie)."""
    fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile.integrate import element_step_bounds, stable_time_step
    from ductile.material import preset

    m, x, _, eps_p = _deformed("bar.msh", 5)
    if compressed:
        x = m.points * np.array([0.9, 1.0, 1.0])
    mat = preset("demo_ductile")
    B, vol = el.shape_gradients(m.points[m.tets])
    ep = eps_p if plastic else None
    ref = element_step_bounds(x[m.tets], mat, B=B, plastic_strain=ep, viscosity=viscous)
    ref["h"] = el.min_heights(x[m.tets])
    for parallel in (False, True):
        monkeypatch.setattr(fast, "_parallel", lambda n, p=parallel: p)
        got = fast.element_step_bounds(x, m.tets, B, mat, ep, viscosity=viscous)
        for k in ("g", "stretch", "omega2", "c", "dt", "h"):
            assert _rel(got[k], ref[k]) <= RTOL if np.abs(ref[k]).max() > 0 else not got[k].any()
        a = stable_time_step(x[m.tets], mat, B=B, tets=m.tets, vol=vol, plastic_strain=ep, viscosity=viscous)
        b = stable_time_step(None, mat, B=B, tets=m.tets, vol=vol, terms=got)
        assert b[0] == pytest.approx(a[0], rel=RTOL) and b[1]["h_min"] == pytest.approx(a[1]["h_min"], rel=RTOL)
        if not compressed:
            assert ((b[1]["limiting_node"], b[1]["limiting_element"])
                    == (a[1]["limiting_node"], a[1]["limiting_element"]))


@pytest.mark.parametrize("fault", ["nan_node", "collapsed", "collinear"])
def test_numba_step_bounds_name_the_bad_element_as_numpy_does(fault):
    """A NaN node, an element collapsed to a point or to a line: IEEE arithmetic on both paths
    (inf or NaN terms, no ZeroDivisionError from the compiled pass) and the same outcome: the
    same refusal naming the same (first) element (NaN), or the same bound (a collapsed element
    has F = 0, so no stiffness: its own limit is inf and the others decide), and the same
    heights (0 or NaN). Expected: identical messages; bounds to 1e-12."""
    fast = pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile.integrate import stable_time_step
    from ductile.material import preset

    m, x, _, _ = _deformed("bar.msh", 6)
    nodes = m.tets[7]
    if fault == "nan_node":
        x[nodes[2]] = np.nan
    elif fault == "collapsed":
        x[nodes] = x[nodes[0]]
    else:
        x[nodes] = x[nodes[0]] + np.outer([0.0, 1.0, 2.0, 3.0], [1e-3, 2e-3, 0.0])
    B, vol = el.shape_gradients(m.points[m.tets])
    mat = preset("demo_ductile")
    out = []
    for terms in (None, fast.element_step_bounds(x, m.tets, B, mat)):
        try:
            out.append(stable_time_step(None if terms else x[m.tets], mat, B=B, tets=m.tets, vol=vol, terms=terms))
        except ValueError as e:
            out.append(str(e))
    if fault == "nan_node":
        assert out[0] == out[1] and "element" in out[0]
    else:
        (a, ia), (b, ib) = out
        assert b == pytest.approx(a, rel=RTOL) and ib["limiting_node"] == ia["limiting_node"]
        with np.errstate(invalid="ignore"):  # 0 / 0: no volume, no face area
            h_np = el.min_heights(x[m.tets])[7]
        h_nb = fast.element_step_bounds(x, m.tets, B, mat)["h"][7]
        assert (h_np == h_nb == 0.0) or (np.isnan(h_np) and np.isnan(h_nb))


@pytest.mark.parametrize("fault", ["nan", "inverted"])
def test_numba_step_check_names_the_element_as_numpy_does(fault):
    """The compiled health screen only decides whether the numpy check runs: the error, its element
    and its step must be those of the reference path (expected: identical messages)."""
    pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile.scene import build_simulation
    from ductile.simulation import SimulationError

    msgs = []
    for backend in ("numpy", "numba"):
        sim = build_simulation("bar_pull", backend=backend)
        n = int(sim.state.tets[7, 2])
        if fault == "nan":
            sim.state.x[n, 1] = np.nan
        else:
            sim.state.x[:, 0] *= -1.0  # a mirror image: every element inverted
        with pytest.raises(SimulationError) as err:
            sim.check_state()
        msgs.append((str(err.value), err.value.element))
    assert msgs[0] == msgs[1]


# two scenes in the default suite (~10 s each on 2 cores), two more among the slow checks
FRACTURE_SCENES = ["bar_break", "plate_impact_fracture",
                   pytest.param("notched_bar_fracture", marks=pytest.mark.slow),
                   pytest.param("sheared_block_fracture", marks=pytest.mark.slow)]


@pytest.mark.parametrize("scene", FRACTURE_SCENES)
def test_numba_scene_gives_the_same_fracture_events(scene):
    """Both backends in lockstep: the same events (node, step, status), normals within 1e-9;
    the first event that differs must be a tie (deciding values within 1e-12 relative), after
    which the runs may legitimately part."""
    pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile.scene import build_simulation

    a = build_simulation(scene, backend="numpy")
    b = build_simulation(scene, backend="numba")
    seen = 0
    for _ in range(3000):
        if len(a.events) >= 3:
            break
        a.step(1)
        b.step(1)
        fa = [e for e in a.events[seen:] if e.get("kind") == "fracture"]
        fb = [e for e in b.events[seen:] if e.get("kind") == "fracture"]
        ka = [(e["node"], e["step"], e["status"]) for e in fa]
        kb = [(e["node"], e["step"], e["status"]) for e in fb]
        if ka != kb:
            # the values each model decided on this step (detection before the step's events)
            _assert_tie(a.model.last_separation, b.model.last_separation, fa, fb, a.material.toughness)
            return
        for x, y in zip(fa, fb):
            assert np.abs(np.subtract(x["normal"], y["normal"])).max() <= 1e-9
        seen = len(a.events)
        assert len(a.events) == len(b.events) and a.dt == pytest.approx(b.dt, rel=1e-12)
    assert any(e.get("kind") == "fracture" for e in a.events), "the scene should fracture within the steps run"


def test_numba_thesis_cube_parts_only_where_the_normal_is_undetermined():
    """The thesis cube on both backends: at its first fracture node 0's largest separation
    eigenvalue is doubly repeated (within 1e-12 relative, test_thesis_cube_first_fracture_is_a_tie),
    so its normal is any vector of a plane and only the eigensolver's fallback picks one. Both
    drivers now run the same fallback (the same kernel text), so the histories agree: the same
    events, normals within 1e-9, over 200 steps with fractures; a first difference, if one appears,
    must be a tie (deciding values within 1e-12, or a doubly repeated eigenvalue)."""
    pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile import backends
    from ductile_verification.cases.thesis import expanding_cube

    a = expanding_cube()
    backends.set_default_backend("numba")
    try:
        b = expanding_cube()
    finally:
        backends.set_default_backend("numpy")
    assert (a.backend, b.backend) == ("numpy", "numba")
    for _ in range(200):
        s = b.state
        es = b.evaluate(split=True)  # the state the step's detection sees
        w = np.linalg.eigvalsh(el.separation_tensors(es.forces_tensile, es.forces_compressive, s.tets, s.n_nodes))
        seen = len(a.events)
        a.step(1)
        b.step(1)
        fa = [e for e in a.events[seen:] if e.get("kind") == "fracture"]
        fb = [e for e in b.events[seen:] if e.get("kind") == "fracture"]
        if [(e["node"], e["step"]) for e in fa] != [(e["node"], e["step"]) for e in fb]:
            _assert_tie(a.model.last_separation, b.model.last_separation, fa, fb, a.material.toughness)
            return
        for x, y in zip(fa, fb):
            if np.abs(np.subtract(x["normal"], y["normal"])).max() > 1e-9:
                n = x["node"]
                assert abs(w[n, -1] - w[n, -2]) <= 1e-12 * abs(w[n, -1]), (n, w[n])
                return
    assert any(e.get("kind") == "fracture" for e in a.events), "the cube should fracture within 200 steps"


def _assert_tie(va, vb, fa, fb, tau):
    """The deciding values of the first differing event: against the toughness, or two nodes."""
    tie = math.inf
    for e in fa + fb:
        n = e["node"]
        tie = min(tie, abs(va[n] - tau) / tau, abs(vb[n] - tau) / tau)
    if fa and fb:
        tie = min(tie, abs(va[fa[0]["node"]] - va[fb[0]["node"]]) / abs(va[fa[0]["node"]]))
    assert tie <= 1e-12, f"events differ without a tie: {fa[:1]} vs {fb[:1]} (closest {tie:.3g})"


# ---- choosing the backend ----------------------------------------------------------------------

SCENE = """\
[scene]
name = "t"

[mesh]
box = {{ size = [1.0, 0.2, 0.2], h = 0.1 }}

[material]
preset = "demo_brittle"

[physics]
backend = "{backend}"

[time]
duration = 0.001
frames = 1

[[bc]]
type = "fixed"
nodes = {{ group = "xmin" }}
"""


def test_scene_key_selects_the_backend_and_rejects_others():
    from ductile.errors import SceneError
    from ductile.scene import build_simulation, parse_scene

    sim = build_simulation(parse_scene(SCENE.format(backend="numpy"), "t.toml"))
    assert sim.backend == "numpy" and sim.parameters()["backend"] == "numpy"
    with pytest.raises(SceneError, match="backend"):
        parse_scene(SCENE.format(backend="cuda"), "t.toml")


def test_run_with_numba_backend_matches_numpy(tmp_path):
    """``ductile run --backend numba`` writes the run of the same physics: final positions agree."""
    pytest.importorskip("ductile.backends.numba_driver", reason="numba not installed (the [fast] extra)")
    from ductile.scene import build_simulation, parse_scene

    a = build_simulation(parse_scene(SCENE.format(backend="numpy"), "t.toml"))
    b = build_simulation(parse_scene(SCENE.format(backend="numba"), "t.toml"))
    a.state.v[:] = b.state.v[:] = 0.01  # a moving start, so that the steps do something
    a.step(50)
    b.step(50)
    # 50 steps of rounding-level differences (1e-15 relative per step) stay far below 1e-12
    assert _rel(b.state.x, a.state.x) <= RTOL and _rel(b.state.v, a.state.v) <= 1e-10
    from ductile.cli import main

    assert main(["run", "bar_break", "--backend", "numba", "--duration", "1e-4", "--frames", "1", "--quiet",
                 "-o", str(tmp_path / "r")]) == 0
    import json

    assert json.loads((tmp_path / "r" / "summary.json").read_text())["parameters"]["backend"] == "numba"


def test_max_abs_is_the_largest_absolute_entry():
    # exact: max and min pick entries, negation is exact, so the value must equal numpy's abs-max bit for bit
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((50, 4, 3)) * 1e3, -rng.random((7, 4, 3)) * 1e5
    assert el.max_abs(a, b) == max(np.abs(a).max(), np.abs(b).max())
    assert el.max_abs(np.empty((0, 4, 3))) == 0.0
    a[3, 1, 2] = np.nan
    assert math.isnan(el.max_abs(b, a))


@pytest.mark.parametrize("which", ["plus", "minus"])
def test_a_nan_element_force_reaches_exactly_its_node(backend, which):
    """A NaN in one element force must come out as a NaN separation eigenvalue at that force's node
    (so the detection's finiteness check names it) and leave every other node finite: expected
    exactly one non-finite node, the one the force acts on."""
    m, x, v, _ = _deformed("bar.msh", 4)
    B, vol = el.shape_gradients(m.points[m.tets])
    es = evaluate(B, vol, x[m.tets], None, MAT, None, viscosity=False, plasticity=False, split=True)
    fp, fm = es.forces_tensile.copy(), es.forces_compressive.copy()
    (fp if which == "plus" else fm)[17, 2, 1] = np.nan
    vals, _ = backend.node_sum(m.tets, m.n_nodes).separation_eigenpairs(fp, fm)
    assert np.flatnonzero(~np.isfinite(vals)).tolist() == [int(m.tets[17, 2])]
