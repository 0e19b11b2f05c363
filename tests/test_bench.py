"""``ductile bench``: its meshes, its scikit-fem side and its output (no timing asserted).

The speed figures are measured and printed by the benchmark itself; here only
what must hold for them to mean something: the meshes have the stated sizes
and volume, and the scikit-fem assembly it times computes the very force
vector the time step computes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ductile import element as el
from ductile.bench import _skfem_assembly, bar_mesh, bench_events
from ductile.cli import main
from ductile.material import preset
from ductile.physics import evaluate


@pytest.mark.parametrize("n,expected", [(2000, 1920), (15000, 15360), (1000, 810)])
def test_bar_mesh_sizes_and_volume(n, expected):
    m = bar_mesh(n)
    assert m.n_elements == expected
    # 1 x 0.2 x 0.2 m exactly (a sum of rest volumes: rounding only)
    assert m.volumes().sum() == pytest.approx(0.04, rel=1e-12)


def test_skfem_assembly_is_the_same_force_vector():
    m = bar_mesh(2000)
    rng = np.random.default_rng(4)
    x = m.points * np.array([1.01, 0.997, 0.997]) + 1e-3 * rng.standard_normal(m.points.shape)
    r = _skfem_assembly(m, x)()  # DOF vector, interleaved (x, y, z) per node for vector P1
    B, vol = el.shape_gradients(m.points[m.tets])
    es = evaluate(B, vol, x[m.tets], None, preset("demo_ductile"), viscosity=False, plasticity=False)
    f = el.scatter(es.forces, m.tets, m.n_nodes)
    # the residual int P : grad v is minus the nodal forces (paper sigma = 2 S); two float64
    # assemblies of the same P1 integrals agree to rounding, 1e-10 of the largest entry
    assert np.abs(r.reshape(-1, 3) + f).max() <= 1e-10 * np.abs(f).max()


def test_bench_cli_writes_json_and_figure(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--sizes", "200", "--repeats", "1", "--no-events", "--backend", "numpy",
                 "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert (tmp_path / "bench.png").stat().st_size > 0
    row = res["sizes"][0]
    assert row["elements"] == 240
    assert set(row["elements_per_second"]) == {"elastic/numpy", "fracture/numpy", "ductile/numpy", "skfem"}
    assert all(v > 0 for v in row["elements_per_second"].values())
    assert row["ratios"]["fracture/numpy : skfem"] == pytest.approx(
        row["elements_per_second"]["fracture/numpy"] / row["elements_per_second"]["skfem"])
    assert row["peak_memory_bytes_per_element"]["fracture/numpy"] > 0
    # every case is also timed on its own (consecutive steps)
    sus = row["elements_per_second_sustained"]
    assert set(sus) == set(row["elements_per_second"]) == set(row["seconds_per_step_sustained"])
    assert all(np.isfinite(v) and v > 0 for v in sus.values())
    assert res["machine"]["cores"] >= 1 and res["machine"]["numpy"] == np.__version__
    assert "elements/s" in capsys.readouterr().out


def test_bench_bad_options_one_line_exit_2(capsys):
    assert main(["bench", "--sizes", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ductile bench: error:")


def test_fracture_event_timing_runs_real_events():
    r = bench_events(1000, n_events=4)
    assert r["elements"] == 810 and r["events"] == 4 and r["splits"] >= 1 and r["median_ms"] > 0
    assert r["refresh_ms_by_backend"] == {"numpy": r["refresh_ms"]} and r["refresh_ms"] > 0
