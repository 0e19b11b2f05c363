"""The kernels of :mod:`ductile.kernels` and the two backends that drive them.

* the numpy path never imports numba (the kernels do not);
* the backends run the same kernel text: on every backend (the ``backend`` fixture) the
  element fields, sums, node separation eigenpairs and stable-step terms are the numpy
  backend's bit for bit (the transcendental functions acos/cos/hypot could round differently
  in numpy and in the C library; on this project's machines they have not: the test would
  show it);
* the new numpy kernels against numpy's own linear algebra (eigh, matmul) to rounding.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import deformed_mesh

from ductile import element as el
from ductile.material import Material, preset

ROOT = Path(__file__).resolve().parents[1]
MAT = Material(lam=4.0e4, mu=2.5e4, phi=5.0, psi=9.0, elastic_limit=0.01, plastic_limit=0.05)
FIELDS = ("F", "strain", "strain_rate", "plastic_strain", "elastic_strain", "stress", "stress_tensile",
          "stress_compressive", "forces", "forces_tensile", "forces_compressive")


def test_the_numpy_path_does_not_import_numba():
    code = ("import sys; from ductile.scene import build_simulation; s = build_simulation('bar_break'); s.step(2); "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip().splitlines()[-1] == "False"


def _deformed(mesh_name: str, seed: int, rest: int = 0):
    return deformed_mesh(mesh_name, seed, rest)


def _same_bits(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


@pytest.mark.parametrize("mesh_name", ["bar.msh", "sphere.msh"])
def test_backend_evaluation_is_the_numpy_one_bit_for_bit(backend, mesh_name):
    """Every field of the evaluation, with and without the plastic update, viscosity and the split,
    and the counts and sums: the numpy backend's values exactly (the same kernels in the same order)."""
    from ductile.backends import get_backend

    ref = get_backend("numpy")
    m, x, v, eps_p = _deformed(mesh_name, 5, rest=30)
    B, vol = el.shape_gradients(m.points[m.tets])
    for kw in (dict(plasticity=True, split=True), dict(plasticity=False, split=True),
               dict(viscosity=False, plasticity=False, split=False)):
        for p in (eps_p, None):
            a = ref.evaluate_mesh(B, vol, x, v, m.tets, MAT, p, **kw)
            b = backend.evaluate_mesh(B, vol, x, v, m.tets, MAT, p, **kw)
            for k in FIELDS:
                assert _same_bits(getattr(b, k), getattr(a, k)), (kw, p is None, k)
            assert (b.unhealthy, b.viscous_power, b.split_force_scale) == (a.unhealthy, a.viscous_power,
                                                                           a.split_force_scale)
    na, nb = ref.node_sum(m.tets, m.n_nodes), backend.node_sum(m.tets, m.n_nodes)
    assert _same_bits(nb(a.forces), na(a.forces))
    es = ref.evaluate_mesh(B, vol, x, v, m.tets, MAT, eps_p, split=True)
    for got, want in zip(nb.separation_eigenpairs(es.forces_tensile, es.forces_compressive),
                         na.separation_eigenpairs(es.forces_tensile, es.forces_compressive)):
        assert _same_bits(got, want)


@pytest.mark.parametrize("compressed", [False, True])
def test_backend_step_terms_are_the_numpy_ones_bit_for_bit(backend, compressed):
    """The stable-step terms and heights (a compressed mesh: double largest eigenvalues everywhere,
    the fallback rule on both), with and without plastic strain and viscosity."""
    from ductile.backends import get_backend

    m, x, _, eps_p = _deformed("bar.msh", 5)
    if compressed:
        x = m.points * np.array([0.9, 1.0, 1.0])
    B, _ = el.shape_gradients(m.points[m.tets])
    mat = preset("demo_ductile")
    for p, visc in ((eps_p, True), (None, False)):
        a = get_backend("numpy").step_terms(x, m.tets, B, mat, p, viscosity=visc)
        b = backend.step_terms(x, m.tets, B, mat, p, viscosity=visc)
        assert sorted(a) == sorted(b) == sorted(["g", "stretch", "omega2", "c", "dt", "h"])
        for k in a:
            assert _same_bits(b[k], a[k]), k


def test_backend_nonfinite_and_inverted_elements_are_counted(backend):
    """The health screen: a NaN node poisons exactly its elements, a mirrored mesh has every element
    inverted; both counted by every backend (expected: the elements of the node; all)."""
    m, x, v, _ = _deformed("bar.msh", 2)
    B, vol = el.shape_gradients(m.points[m.tets])
    x = x.copy()
    n = int(m.tets[17, 0])
    x[n] = np.nan
    es = backend.evaluate_mesh(B, vol, x, v, m.tets, MAT, None, plasticity=False, split=True)
    assert es.unhealthy == int((m.tets == n).any(axis=1).sum())
    assert not np.isfinite(es.forces[17]).all() and not np.isfinite(es.forces_tensile[17]).all()
    es = backend.evaluate_mesh(B, vol, m.points * np.array([-1.0, 1, 1]), None, m.tets, MAT, None, viscosity=False,
                               plasticity=False)
    assert es.unhealthy == m.n_elements


def test_kernels_against_numpy_linear_algebra():
    """The component-first kernels against numpy's einsum/matmul/eigh on random stacks. Tolerance
    1e-13 of each field's scale: other summation orders (a few ulp) and another eigensolver
    (backward stable: u |A| / gap for the vectors, not compared)."""
    rng = np.random.default_rng(4)
    m = 2000
    F, Fd = rng.standard_normal((m, 3, 3)), rng.standard_normal((m, 3, 3))
    B, S = rng.standard_normal((m, 4, 3)), rng.standard_normal((m, 3, 3))
    S = S + np.swapaxes(S, 1, 2)
    vol = rng.uniform(0.5, 2, m)

    def rel(a, b):
        return np.abs(a - b).max() / np.abs(b).max()

    assert rel(el.strain(F), np.einsum("eka,ekb->eab", F, F) - np.eye(3)) <= 1e-13
    A = np.einsum("eka,ekb->eab", F, Fd)
    assert rel(el.strain_rate(F, Fd), A + np.swapaxes(A, 1, 2)) <= 1e-13
    assert rel(el.nodal_forces(F, S, B, vol), -0.5 * vol[:, None, None] * np.einsum("eab,ebc,eic->eia", F, S, B)) \
        <= 1e-13
    w0, V0 = np.linalg.eigh(S)
    w, V = el.symmetric_eigh(S)
    assert rel(w, w0) <= 1e-13
    sp, sm = el.split_stress(S)
    assert rel(sp, np.einsum("eak,ek,ebk->eab", V0, np.maximum(w0, 0), V0)) <= 1e-13
    assert rel(sp + sm, S) <= 1e-13
    assert rel(el.largest_eigenvalues(S), w0[:, -1]) <= 1e-13
