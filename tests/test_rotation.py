"""Prescribed rotation (``type = "rotation"``): exact rigid motion, angle laws, scene checks."""

import math

import numpy as np
import pytest

from ductile import Material
from ductile.errors import SceneError
from ductile.io import read_mesh
from ductile.loads import Box, Group, PrescribedRotation, rotation_matrix
from ductile.scene import build_simulation, load_scene
from ductile.simulation import Simulation

from helpers import rotation as independent_rotation

MAT = Material(lam=1.0e6, mu=1.0e6, density=1000.0, name="soft")
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
POINT = np.array([0.3, -0.1, 0.05])


@pytest.fixture(scope="module")
def bar():
    return read_mesh("meshes/bar_coarse.msh")


def test_rotation_matrix_matches_an_independent_rodrigues_and_is_orthogonal():
    # tests/helpers.rotation builds K from the axis independently; both are
    # R = I + sin K + (1 - cos) K^2: equal to rounding (1e-15 absolute on
    # entries of size 1), R^T R = I and det R = 1 to the same.
    for angle in (0.0, 0.3, -2.0, math.pi, 7.0):
        R = rotation_matrix(AXIS, angle)
        assert np.allclose(R, independent_rotation(AXIS, angle), rtol=0, atol=1e-15)
        assert np.allclose(R.T @ R, np.eye(3), rtol=0, atol=1e-15)
        assert abs(np.linalg.det(R) - 1.0) < 1e-15
    # right-handed about z: x turns towards y (cos(pi/2) = 6e-17 in float64, doubled by K^2)
    assert np.allclose(rotation_matrix(np.array([0, 0, 1.0]), math.pi / 2) @ [1, 0, 0], [0, 1, 0], rtol=0, atol=2e-16)


@pytest.mark.parametrize("law", [dict(angular_velocity=2.0, ramp_time=0.01), dict(angle=0.4, ramp_time=0.02),
                                 dict(angular_velocity=-1.5)])
def test_angle_rate_is_the_derivative_of_the_angle(law):
    # rate(t) against a central difference of theta(t) with h = 1e-6 s away
    # from the ramp's kink: theta is piecewise quadratic, so the difference is
    # exact up to rounding, 1e-12/h ~ 1e-6 relative of rates of order 1.
    c = PrescribedRotation(Group("xmax"), axis=AXIS, point=POINT, **law)
    h = 1e-6
    for t in (0.003, 0.007, 0.013, 0.05, 0.2):
        fd = (c.theta(t + h) - c.theta(t - h)) / (2 * h)
        assert abs(c.rate(t) - fd) <= 1e-6 * max(1.0, abs(fd)), t
    # continuous angle at the ramp's end
    T = law.get("ramp_time", 0.0)
    if T > 0:
        assert abs(c.theta(T * (1 - 1e-12)) - c.theta(T * (1 + 1e-12))) < 1e-9


@pytest.mark.parametrize("integrator", ["euler", "verlet"])
def test_a_body_that_rotates_alone_follows_the_rotation_exactly_and_has_no_strain(bar, integrator):
    # Every node rotated about an oblique axis through an off-centre point:
    # positions p + R(theta(t)) (X - p) exactly (rounding: 1e-14 m on a 1 m
    # bar after 60 steps of a few ulps each), the strain F^T F - I of every
    # element is R^T R - I = 0 to rounding (1e-13 absolute, from x rounded at
    # 1e-16 m over element sizes of 0.1 m), so the elastic energy is zero to
    # rounding (below 1e-18 J against 0.5 rho |w r|^2 V ~ 1 J of kinetic energy).
    cond = PrescribedRotation(Box((-1, -1, -1), (2, 2, 2)), axis=AXIS, point=POINT, angular_velocity=3.0,
                              ramp_time=0.005)
    sim = Simulation(bar, MAT, conditions=[cond], gravity=None, integrator=integrator)
    sim.step(60)
    s = sim.state
    R = independent_rotation(AXIS, cond.theta(s.t))
    expected = POINT + (s.rest - POINT) @ R.T
    assert np.abs(s.x - expected).max() < 1e-14
    es = sim.evaluate()
    assert np.abs(es.strain).max() < 1e-13
    assert abs(sim.energy()["elastic"]) < 1e-18
    if integrator == "verlet":
        # Verlet ends a step with the prescribed rate: v = w a x (x - p) (1e-13 m/s of ~3 m/s)
        w = cond.rate(s.t)
        assert np.abs(s.v - w * np.cross(AXIS, s.x - POINT)).max() < 1e-13


SCENE = """
[mesh]
file = "{mesh}"
[material]
preset = "demo_brittle"
[[bc]]
type = "fixed"
nodes = {{ group = "xmin" }}
[[bc]]
type = "rotation"
nodes = {{ group = "xmax" }}
{extra}
[time]
duration = 0.001
"""


def _scene(tmp_path, extra):
    from helpers import MESHES

    p = tmp_path / "twist.toml"
    p.write_text(SCENE.format(mesh=MESHES / "bar_coarse.msh", extra=extra))
    return p


def test_scene_rotation_builds_the_condition(tmp_path):
    sim = build_simulation(_scene(tmp_path, 'axis = [1, 0, 0]\npoint = [1, 0.1, 0.05]\nangular_velocity = 2.0'))
    (rot,) = [c for c in sim.conditions if isinstance(c, PrescribedRotation)]
    assert rot.angular_velocity == 2.0 and np.allclose(rot.point, [1, 0.1, 0.05])


@pytest.mark.parametrize("extra, message", [
    ("point = [0, 0, 0]\nangle = 0.1", "needs 'axis'"),
    ("axis = [1, 0, 0]", "exactly one of 'angular_velocity'"),
    ("axis = [1, 0, 0]\nangle = 0.1\nangular_velocity = 1.0", "exactly one of 'angular_velocity'"),
    ("axis = [1, 0, 0]\nangle = 0.1\nvalue = [0, 0, 1]", "not allowed for type 'rotation'"),
    ("axis = [0, 0, 0]\nangle = 0.1", "rotation axis must be non-zero"),
])
def test_scene_rotation_refusals_name_the_condition(tmp_path, extra, message):
    with pytest.raises(SceneError, match=message) as e:
        build_simulation(load_scene(_scene(tmp_path, extra)))
    assert "twist.toml" in str(e.value) and "bc[1]" in str(e.value)
