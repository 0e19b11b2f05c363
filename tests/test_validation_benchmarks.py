"""The validation benchmarks' own measuring tools (verification/cases/validation.py) and scene files.

Each tool is checked against an independent closed form; each shipped scene is read and built as
``ductile run`` would (mesh, selections, fracture settings) without stepping it.
"""

import math

import numpy as np
import pytest

from ductile_verification.cases import validation as V


def test_rayleigh_root_of_the_poisson_solid():
    # nu = 1/4 (lambda = mu): the Rayleigh equation factors and c_R / c_s = sqrt(2 - 2 / sqrt(3))
    # (Rayleigh 1885). brentq at xtol 1e-14: the root to 1e-12 relative.
    w = V.rayleigh_speed(2.5, 0.25, 1.0)
    assert w["c_s"] == pytest.approx(1.0, rel=1e-14)
    assert w["c_R"] / w["c_s"] == pytest.approx(math.sqrt(2 - 2 / math.sqrt(3)), rel=1e-12)
    # any nu: squaring the Rayleigh equation gives the cubic in xi^2
    # xi^6 - 8 xi^4 + (24 - 16 k) xi^2 - 16 (1 - k) = 0, k = c_s^2 / c_p^2, whose root in (0, 1) is the
    # one Rayleigh root; numpy's companion-matrix roots to 1e-12 relative
    for nu in (0.0, 0.2, 0.3, 0.45):
        w = V.rayleigh_speed(1.0, nu, 1.0)
        k = (w["c_s"] / w["c_p"]) ** 2
        r = np.roots([1.0, -8.0, 24.0 - 16.0 * k, -16.0 * (1.0 - k)])
        xi2 = [z.real for z in r if abs(z.imag) < 1e-12 and 0 < z.real < 1]
        assert len(xi2) == 1
        assert w["c_R"] / w["c_s"] == pytest.approx(math.sqrt(xi2[0]), rel=1e-12)


def test_hondros_factor_limits():
    # point loads (alpha -> 0): the centre stress is 2 P / (pi D t); series 1 - 4 alpha^2 / 3 + O(alpha^4)
    for a in (1e-3, 1e-2):
        assert V.hondros_factor(a) == pytest.approx(1 - 4 * a * a / 3, abs=a ** 4)


def test_tip_speed_of_a_steady_crack():
    # a tip advancing by 4 mm every 0.1 ms (40 m/s) from x = 0.03 m: every full window fits 40 m/s to
    # rounding (1e-9 relative); splits outside the crack band and behind the tip are ignored
    t = np.arange(20) * 1e-4
    splits = [(ti, 0.03 + 40.0 * ti, V.CRACK_LINE_Y + 0.002) for ti in t]
    splits += [(1e-4, 0.19, 0.07), (5e-4, 0.031, V.CRACK_LINE_Y)]
    tip = V.tip_history(sorted(splits))
    assert len(tip) == len(t)
    v = V.tip_speeds(tip)
    assert len(v) > 0
    np.testing.assert_allclose(v[:, 1], 40.0, rtol=1e-9)


@pytest.mark.parametrize("name", ["torsion", "brazilian", "crack_speed"])
def test_validation_scene_builds(name):
    sim = V.quiet_build(V.scene_variant(name))
    assert sim.model is not None and sim.model.criterion == "stress"
    # every condition selects nodes (an empty selection would load nothing)
    for c in sim.conditions:
        assert len(c.nodes(sim.state)) > 0, c.name


def test_scene_variant_replaces_keys_and_refuses_unknown_ones():
    sc = V.scene_variant("brazilian", mesh={"h": 0.02}, fracture={"averaging_radius": 0.0})
    assert sc.data["mesh"]["cylinder"]["h"] == 0.02 and sc.data["fracture"]["averaging_radius"] == 0.0
    with pytest.raises(Exception, match="no_such_key"):
        V.scene_variant("brazilian", fracture={"no_such_key": 1.0})
