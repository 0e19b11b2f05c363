"""Tensile/compressive split, separation tensor and energy.

* sigma+ + sigma- = sigma, sigma+ PSD, sigma- NSD, f+ + f- = f, on every
  element of a committed mesh under a random nonlinear deformation.
* Uniaxial tension: at interior nodes the separation tensor's largest
  eigenvector is the pull axis, with the eigenvalue computed here by hand.
* Elastic forces = -dW/dp by central finite differences, W written here
  from its formula (not from ductile.element).
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import U, committed_mesh, deformed_mesh, fd_gradient, regular_tet, rotation

from ductile import element as el
from ductile.material import Material
from ductile.physics import evaluate

MAT = Material(lam=4.0e4, mu=2.5e4, phi=5.0, psi=9.0)
#: Split tolerance, relative to the element's largest stress entry: numpy's
#: eigh is backward stable (Q diag(w) Q^T reproduces sigma to a few u |sigma|
#: for 3x3), so 1e-13 = ~500 u covers it; the same relative bound carries
#: over to the forces, which are linear in the stress.
SPLIT_RTOL = 1e-13


def _deformed(mesh_name: str, seed: int):
    """A committed mesh, a random smooth deformation and random velocities (helpers.deformed_mesh: x and v
    are its first draws, the plastic strain it draws after them is dropped)."""
    return deformed_mesh(mesh_name, seed)[:3]


@pytest.mark.parametrize("mesh_name", ["bar.msh", "sphere.msh"])
def test_split_identities_on_mesh(mesh_name):
    m, x, v = _deformed(mesh_name, 4)
    B, vol = el.shape_gradients(m.element_points())
    es = evaluate(B, vol, x[m.tets], v[m.tets], MAT, None, viscosity=True, plasticity=False, split=True)
    s, sp, sm = es.stress, es.stress_tensile, es.stress_compressive
    scale = np.abs(s).max(axis=(1, 2))[:, None, None]
    # both signs occur: the test exercises genuine mixed stresses
    w = np.linalg.eigvalsh(s)
    assert (w[:, 0] < 0).any() and (w[:, -1] > 0).any() and ((w[:, 0] < 0) & (w[:, -1] > 0)).any()
    assert (np.abs(sp + sm - s) <= SPLIT_RTOL * scale).all()
    assert (np.linalg.eigvalsh(sp).min(axis=1) >= -SPLIT_RTOL * scale[:, 0, 0]).all()
    assert (np.linalg.eigvalsh(sm).max(axis=1) <= SPLIT_RTOL * scale[:, 0, 0]).all()
    # sigma+ and sigma- act on orthogonal eigenspaces: sigma+ sigma- = 0
    assert (np.abs(sp @ sm) <= SPLIT_RTOL * scale**2).all()
    fscale = np.abs(es.forces).max(axis=(1, 2))[:, None, None]
    assert (np.abs(es.forces_tensile + es.forces_compressive - es.forces) <= SPLIT_RTOL * 10 * fscale).all()


def test_split_of_pure_tension_and_compression():
    sig = np.array([[[3.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 1.0]]])
    sp, sm = el.split_stress(sig)
    assert np.abs(sp - sig).max() <= SPLIT_RTOL * 3 and np.abs(sm).max() <= SPLIT_RTOL * 3
    sp, sm = el.split_stress(-sig)
    assert np.abs(sm + sig).max() <= SPLIT_RTOL * 3 and np.abs(sp).max() <= SPLIT_RTOL * 3
    # a diagonal stress splits by sign of its diagonal entries, exactly
    sp, sm = el.split_stress(np.diag([2.0, -3.0, 0.5])[None])
    assert np.abs(sp[0] - np.diag([2.0, 0, 0.5])).max() <= 4 * U * 3
    assert np.abs(sm[0] - np.diag([0, -3.0, 0])).max() <= 4 * U * 3


@pytest.mark.parametrize("mesh_name", ["bar.msh", "cube_coarse.msh"])
def test_uniaxial_tension_separation_along_pull_axis(mesh_name):
    """Uniaxial stress sigma = sigma_xx e_x e_x (F = diag(s, t, t) with t from
    sigma_yy = 0): every element force is along x, interior nodes are in
    equilibrium, so zeta = 1/2 sum_e |f+_e| e_x e_x: eigenvector e_x exactly,
    eigenvalue half the sum of the element force magnitudes."""
    m = committed_mesh(mesh_name)
    s = 1.1
    t = np.sqrt(1 - MAT.lam * (s * s - 1) / (2 * (MAT.lam + MAT.mu)))
    x = m.points @ np.diag([s, t, t]).T
    B, vol = el.shape_gradients(m.element_points())
    es = evaluate(B, vol, x[m.tets], None, MAT, None, viscosity=False, plasticity=False, split=True)
    assert np.abs(es.stress[:, 1:, 1:]).max() <= 1e-12 * np.abs(es.stress[:, 0, 0]).max()
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, m.tets, m.n_nodes)
    val, vec = el.largest_eigenpairs(zeta)
    interior = np.setdiff1d(np.arange(m.n_nodes), m.boundary_faces().ravel())
    assert interior.size > 5
    # eigenvector along x: |v . e_x| = 1 to 1e-10 (rounding of the lateral
    # stress, 1e-16 relative, tilts it by far less); sign rule: largest component positive
    assert (vec[interior, 0] >= 1 - 1e-10).all()
    # eigenvalue: 1/2 sum_e |f_e| over the elements of the node, summed here by hand
    mag = np.linalg.norm(es.forces_tensile, axis=2)
    expected = np.zeros(m.n_nodes)
    for e, tet in enumerate(m.tets):
        for i, n in enumerate(tet):
            expected[n] += 0.5 * mag[e, i]
    # 1e-12 relative: the interior net force (~1e-15 |f|, patch test) and
    # lateral stress rounding are the only deviations
    assert np.abs(val[interior] - expected[interior]).max() <= 1e-12 * expected[interior].max()


def _energy(rest: np.ndarray, x: np.ndarray, lam: float, mu: float) -> float:
    """W = sum vol (lam/8 tr(eps)^2 + mu/4 eps:eps), from the formula (own F)."""
    Dm = np.swapaxes(rest[:, 1:] - rest[:, :1], 1, 2)
    Ds = np.swapaxes(x[:, 1:] - x[:, :1], 1, 2)
    F = Ds @ np.linalg.inv(Dm)
    eps = np.swapaxes(F, 1, 2) @ F - np.eye(3)
    tr = np.trace(eps, axis1=1, axis2=2)
    vol = np.abs(np.linalg.det(Dm)) / 6
    return float((vol * (lam / 8 * tr**2 + mu / 4 * (eps * eps).sum(axis=(1, 2)))).sum())


def test_forces_are_minus_energy_gradient_single_element():
    """Central differences with step h = 1e-5 L (L = edge length). W is a
    quartic polynomial in p, so the truncation error is exactly h^2/6 W''',
    relative ~(h/L)^2 (strains O(1)) = 1e-10; rounding adds u W / h, relative
    ~u L / h = 1e-11. Tolerance 1e-8 of the largest force (100x both)."""
    rng = np.random.default_rng(7)
    L = 0.2
    rest = (regular_tet(L) @ rotation([1, 2, 3], 0.7).T + 0.3)[None]
    x = rest @ (np.eye(3) + 0.3 * rng.standard_normal((3, 3))).T + 0.02 * rng.standard_normal((1, 4, 3))
    B, vol = el.shape_gradients(rest)
    f = evaluate(B, vol, x, None, MAT, None, viscosity=False, plasticity=False).forces[0]
    h = 1e-5 * L
    g = fd_gradient(lambda y: _energy(rest, y, MAT.lam, MAT.mu), x, h)
    assert np.abs(f + g).max() <= 1e-8 * np.abs(f).max()
    # and ductile's own energy kernel agrees with the formula written here
    eps = el.strain(el.deformation_gradient(x, B))
    assert el.elastic_energy(eps, vol, MAT.lam, MAT.mu).sum() == pytest.approx(_energy(rest, x, MAT.lam, MAT.mu), rel=1e-13)


def test_assembled_forces_are_minus_energy_gradient_on_mesh():
    """Same check on the assembled forces of a whole mesh (30 random DOFs);
    tolerance derived as above (h = 1e-5 of the mesh's mean edge, 1e-8 of
    the largest nodal force)."""
    m, x, _ = _deformed("cube_coarse.msh", 2)
    rest = m.element_points()
    B, vol = el.shape_gradients(rest)
    f = el.scatter(evaluate(B, vol, x[m.tets], None, MAT, None, viscosity=False, plasticity=False).forces,
                   m.tets, m.n_nodes)
    h = 1e-5 * np.cbrt(vol.mean() * 6 * np.sqrt(2))
    rng = np.random.default_rng(0)
    for n, a in zip(rng.integers(0, m.n_nodes, 30), rng.integers(0, 3, 30)):
        xp, xm = x.copy(), x.copy()
        xp[n, a] += h
        xm[n, a] -= h
        g = (_energy(rest, xp[m.tets], MAT.lam, MAT.mu) - _energy(rest, xm[m.tets], MAT.lam, MAT.mu)) / (2 * h)
        assert abs(f[n, a] + g) <= 1e-8 * np.abs(f).max()
