"""Property tests (hypothesis) over random well-shaped elements and deformations.

Deterministic (``derandomize=True``) and bounded so the suite stays fast.
Each property states its tolerance and why:

* split: sigma+ + sigma- = sigma, sigma+ PSD, sigma- NSD, f+ + f- = f
  (1e-13 relative: eigh is backward stable, a few u for 3x3);
* momentum: element forces sum to zero and exert no net torque
  (1e-12 relative: B's rows sum to zero to rounding; torque-free because
  sigma is symmetric);
* objectivity: a rigid motion of the world leaves strain, strain rate and
  stress unchanged and rotates the forces (1e-11 relative: F carries
  rounding ~u |p| |B|, |p| |B| <= ~30 for these elements);
* energy: elastic forces = -dW/dp by central differences (1e-7 relative to
  |f| + the force of a unit strain: truncation (h/L)^2 ~ 1e-10 and rounding
  u L/h ~ 1e-11, with a margin for the most distorted elements drawn);
* beta: beta [m; 1] = I (1e-12: cond of the drawn elements <= 1e3).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from helpers import fd_gradient, regular_tet, rotation

from ductile import element as el
from ductile.material import Material
from ductile.physics import evaluate

PROFILE = settings(derandomize=True, database=None, max_examples=40, deadline=None)
unit = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def elements(draw):
    """A well-shaped element (quality > 0.2), a deformation and velocities."""
    size = draw(st.floats(1e-3, 10.0))
    jitter = draw(arrays(np.float64, (4, 3), elements=st.floats(-0.25, 0.25)))
    axis = draw(arrays(np.float64, 3, elements=unit).filter(lambda a: np.linalg.norm(a) > 0.1))
    R = rotation(axis, draw(st.floats(0, 6.3)))
    offset = draw(arrays(np.float64, 3, elements=unit)) * 3 * size
    rest = ((regular_tet(1.0) + jitter) @ R.T) * size + offset
    q = el.quality(rest[None])[0]
    if q < 0:
        rest = rest[[0, 2, 1, 3]]
    from hypothesis import assume

    assume(abs(q) > 0.2)
    G = draw(arrays(np.float64, (3, 3), elements=st.floats(-0.4, 0.4)))
    A = np.eye(3) + G
    assume(np.linalg.det(A) > 0.2)
    bend = draw(arrays(np.float64, (4, 3), elements=st.floats(-0.05, 0.05))) * size
    x = rest @ A.T + bend + draw(arrays(np.float64, 3, elements=unit))
    v = draw(arrays(np.float64, (4, 3), elements=unit))
    lam = draw(st.floats(0.0, 1e5))
    mu = draw(st.floats(1.0, 1e5))
    phi, psi = draw(st.floats(0.0, 50.0)), draw(st.floats(0.0, 50.0))
    return rest[None], x[None], v[None], Material(lam=lam, mu=mu, phi=phi, psi=psi)


def _eval(rest, x, v, mat, **kw):
    B, vol = el.shape_gradients(rest)
    return B, vol, evaluate(B, vol, x, v, mat, None, plasticity=False, **kw)


@PROFILE
@given(elements())
def test_split_identities(sample):
    rest, x, v, mat = sample
    _, _, es = _eval(rest, x, v, mat, viscosity=True, split=True)
    s = np.abs(es.stress).max()
    assert np.abs(es.stress_tensile + es.stress_compressive - es.stress).max() <= 1e-13 * s
    assert np.linalg.eigvalsh(es.stress_tensile).min() >= -1e-13 * s
    assert np.linalg.eigvalsh(es.stress_compressive).max() <= 1e-13 * s
    f = np.abs(es.forces).max()
    assert np.abs(es.forces_tensile + es.forces_compressive - es.forces).max() <= 1e-12 * f


@PROFILE
@given(elements())
def test_forces_conserve_momentum(sample):
    rest, x, v, mat = sample
    _, _, es = _eval(rest, x, v, mat, viscosity=True)
    f = es.forces[0]
    r = x[0] - x[0].mean(axis=0)
    assert np.abs(f.sum(axis=0)).max() <= 1e-12 * np.abs(f).max() * 4
    torque = np.cross(r, f).sum(axis=0)
    assert np.abs(torque).max() <= 1e-12 * (np.linalg.norm(r, axis=1) * np.linalg.norm(f, axis=1)).sum()


@PROFILE
@given(elements(), arrays(np.float64, 3, elements=unit).filter(lambda a: np.linalg.norm(a) > 0.1),
       st.floats(0.1, 6.0), arrays(np.float64, 3, elements=unit))
def test_objectivity(sample, axis, angle, c):
    rest, x, v, mat = sample
    R = rotation(axis, angle)
    W = np.array([0.3, -0.2, 0.5])
    _, _, a = _eval(rest, x, v, mat, viscosity=True)
    xr = x @ R.T + c
    vr = v @ R.T + np.cross(W, xr - c)  # observer rotating at rate W: a rigid velocity added
    _, _, b = _eval(rest, xr, vr, mat, viscosity=True)
    tol = 1e-11
    assert np.abs(b.strain - a.strain).max() <= tol * max(1.0, np.abs(a.strain).max())
    assert np.abs(b.stress - a.stress).max() <= tol * (np.abs(a.stress).max() + mat.lam + mat.mu)
    fa = a.forces[0] @ R.T
    assert np.abs(b.forces[0] - fa).max() <= tol * (np.abs(fa).max() + (mat.lam + mat.mu) * np.cbrt(np.abs(el.signed_volumes(rest))) ** 2)


def _W(rest, x, mat):
    B, vol = el.shape_gradients(rest)
    F = np.einsum("eia,eib->eab", x, B)
    eps = np.swapaxes(F, 1, 2) @ F - np.eye(3)
    tr = np.trace(eps, axis1=1, axis2=2)
    return float((vol * (mat.lam / 8 * tr**2 + mat.mu / 4 * (eps * eps).sum(axis=(1, 2)))).sum())


@PROFILE
@given(elements())
def test_elastic_forces_are_minus_energy_gradient(sample):
    rest, x, v, mat = sample
    _, _, es = _eval(rest, x, None, mat, viscosity=False)
    L = np.linalg.norm(rest[0, 1] - rest[0, 0])
    h = 1e-5 * L
    g = fd_gradient(lambda y: _W(rest, y, mat), x, h)
    # relative to |f| plus the force of a unit strain, (lam + 2 mu) vol |B|: the
    # truncation error h^2/6 W''' scales with the latter, so an undeformed element
    # (f = 0 exactly) keeps a meaningful, non-zero tolerance
    B, vol = el.shape_gradients(rest)
    unit_force = (mat.lam + 2 * mat.mu) * vol[0] * np.abs(B).max()
    assert np.abs(es.forces[0] + g).max() <= 1e-7 * (np.abs(es.forces[0]).max() + unit_force)


@PROFILE
@given(elements())
def test_beta_inverts_the_homogeneous_node_matrix(sample):
    rest = sample[0]
    beta = el.beta_matrices(rest)[0]
    M = np.vstack([rest[0].T, np.ones(4)])
    assert np.abs(beta @ M - np.eye(4)).max() <= 1e-12 * max(1.0, np.abs(M).max() * np.abs(beta).max())
