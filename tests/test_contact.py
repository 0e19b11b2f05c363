"""Penalty contact: resting penetration, restitution, impactor impulse."""

import math

import numpy as np
import pytest

from ductile import Material, meshing, preset
from ductile.contact import HalfSpace, Sphere, area_vectors
from ductile.io import read_mesh
from ductile.loads import Box, InitialVelocity
from ductile.mesh import boundary_faces
from ductile.simulation import Simulation

H = 0.1  # cube edge [m]


@pytest.fixture(scope="module")
def cube():
    """0.1 m cube standing on z = 0, h = 0.05 (about 380 tetrahedra)."""
    return meshing.box((H, H, H), 0.05, origin=(-H / 2, -H / 2, 0.0))


@pytest.fixture(scope="module")
def coarse_cube():
    """The same cube with h = 0.1 (about 100 tetrahedra, 3x larger heights: 13x cheaper runs)."""
    return meshing.box((H, H, H), 0.1, origin=(-H / 2, -H / 2, 0.0))


def test_area_vectors_of_a_closed_surface_sum_to_zero_and_project_to_the_faces(cube):
    # Divergence theorem: the outward area vectors of a closed surface sum to
    # zero; the bottom nodes' -z projections sum to the bottom area H^2.
    # Rounding only: tolerance 1e-14 relative.
    a = area_vectors(cube.points, boundary_faces(cube.tets))
    assert np.abs(a.sum(axis=0)).max() < 1e-14 * H**2
    bottom = cube.node_sets["zmin"]
    assert -a[bottom, 2].sum() == pytest.approx(H**2, rel=1e-14)


def test_block_comes_to_rest_with_the_static_penetration(coarse_cube):
    # Weight rho H A g is carried by the ground spring k A d, so the static
    # penetration is d = rho H g / k = 9.81e-5 m (0.1% of the element size).
    # Stated bounds: max penetration below 1% of h = 0.1 m, and mean
    # penetration of the bottom nodes within 2% of d (the bottom deforms a
    # little under its own weight; residual motion after 0.1 s of a contact
    # damped at zeta = 0.5 is ~1e-7 of the initial).
    mat = preset("demo_brittle")
    k = 1e7
    c = 0.5 * 2 * math.sqrt(k * mat.density * H)
    sim = Simulation(coarse_cube, mat, obstacles=[HalfSpace((0, 0, 0), (0, 0, 1), stiffness=k, damping=c)],
                     gravity=(0, 0, -9.81))
    sim.run(duration=0.1, frames=2)
    d = -sim.state.x[sim.state.mask("zmin"), 2]
    expected = mat.density * H * 9.81 / k
    assert d.max() < 0.01 * 0.1
    assert d.mean() == pytest.approx(expected, rel=0.02)
    assert sim.state.kinetic_energy() < 1e-6 * sim.state.mass.sum() * 9.81 * H


@pytest.mark.parametrize("zeta", [0.1, 0.3])
def test_restitution_of_a_stiff_block_matches_the_spring_dashpot_closed_form(coarse_cube, zeta):
    # A rigid block on a linear spring-dashpot rebounds with
    # e = exp(-pi zeta / sqrt(1 - zeta^2)), zeta = c / (2 sqrt(k m')), m' = rho H.
    # The block is elastic (E = 1e9 Pa): its stiffness E A / H = 1e8 N/m is
    # 100 times the contact stiffness k A = 1e6 N/m, so it deviates from a
    # rigid body at the 1% level: tolerance 1% relative. (Measured: the
    # deviation falls like 1/E when the block is stiffened.)
    stiff = Material(lam=4e8, mu=4e8, density=1000.0)
    mp = stiff.density * H
    w = 1000.0  # contact frequency [rad/s]: contact lasts pi / w = 3.1 ms
    k = w**2 * mp
    c = 2 * zeta * math.sqrt(k * mp)
    sim = Simulation(coarse_cube, stiff, obstacles=[HalfSpace((0, 0, -1e-4), (0, 0, 1), stiffness=k, damping=c)],
                     conditions=[InitialVelocity(Box((-1, -1, -1), (1, 1, 1)), value=(0, 0, -1.0))])
    M = sim.state.mass.sum()
    v_in = sim.state.momentum()[2] / M
    sim.run(duration=0.006, frames=1)
    v_out = sim.state.momentum()[2] / M
    assert sim.max_penetration == 0.0  # it has left the ground
    e_closed = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert -v_out / v_in == pytest.approx(e_closed, rel=0.01)
    # energy bookkeeping: the contact work (dashpot losses) closes the balance;
    # counted with mean velocities it is exact for the kinetic energy, leaving
    # the O(dt^2) elastic quadrature: tolerance 1e-3 of the impact energy
    e = sim.energy()
    assert abs(e["balance"]) < 1e-3 * 0.5 * M * v_in**2
    # the dashpot takes (1 - e^2) of the impact energy; 1% on e is ~2.3% on
    # 1 - e^2 at e = 0.73: tolerance 3%
    assert -e["contact_work"] == pytest.approx(0.5 * M * v_in**2 * (1 - e_closed**2), rel=0.03)


@pytest.mark.parametrize("integrator", ["euler", "verlet"])
def test_impactor_impulse_equals_the_body_momentum_change(integrator):
    # A free bar (no supports, no gravity) struck by a sphere moving at
    # 2 m/s with friction: internal forces sum to zero, so the body's momentum
    # change is exactly the contact impulse the integrator applied; rounding
    # only: tolerance 1e-10 relative to the impulse.
    mesh = read_mesh("meshes/bar.msh")
    sphere = Sphere(radius=0.05, center=(0.5, 0.1, 0.16), velocity=(0.3, 0.0, -2.0), stiffness=1e7,
                    damping=1e3, friction=0.4, name="impactor")
    sim = Simulation(mesh, preset("demo_brittle"), obstacles=[sphere], integrator=integrator)
    p0 = sim.state.momentum()
    sim.run(duration=0.02, frames=1)
    J = np.asarray(sim.impulses()["impactor"])
    assert J[2] < -0.1  # a real blow, pushing the bar down
    assert abs(J[0]) > 1e-3 * abs(J[2])  # friction drags it along x
    assert np.abs(sim.state.momentum() - p0 - J).max() < 1e-10 * np.linalg.norm(J)


def test_sliding_block_decelerates_at_mu_g(coarse_cube):
    # Coulomb friction on a sliding block: the tangential impulse is
    # mu * (normal impulse) and the normal impulse over t is M g t (the block
    # starts and ends at rest vertically, up to the small settling motion), so
    # the centre-of-mass speed falls as v0 - mu g t while it slides. The
    # contact is damped near-critically (zeta = 0.5), so f_n stays positive
    # and max(f_n, 0) = f_n. Tolerance 2% of the speed lost (vertical
    # settling and the elastic rocking of the block).
    mat = preset("demo_brittle")
    k = 1e7
    c = 0.5 * 2 * math.sqrt(k * mat.density * H)
    mu, v0, t = 0.3, 0.5, 0.08
    ground = HalfSpace((0, 0, 0), (0, 0, 1), stiffness=k, damping=c, friction=mu)
    sim = Simulation(coarse_cube, mat, obstacles=[ground], gravity=(0, 0, -9.81),
                     conditions=[InitialVelocity(Box((-1, -1, -1), (1, 1, 1)), value=(v0, 0, 0))])
    sim.run(duration=t, frames=1)
    M = sim.state.mass.sum()
    v = sim.state.momentum()[0] / M
    assert v0 - v == pytest.approx(mu * 9.81 * t, rel=0.02)
    # the friction impulse is what the ground delivered along x
    assert sim.impulses()["ground"][0] == pytest.approx(M * (v - v0), rel=1e-10)
