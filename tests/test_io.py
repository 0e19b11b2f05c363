"""meshio import/export: round trips with point and cell data, node sets, PVD."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from helpers import (MESHES, add_cell_data, add_point_data, assert_roundtrip_equal, committed_mesh,
                     write_read)

from ductile.io import read_mesh, write_mesh, write_pvd, write_vtu
from ductile.mesh import MeshError


@pytest.mark.parametrize("extension", [".vtu", ".vtk"])  # .xdmf needs h5py, not a dependency
def test_write_read_roundtrip_with_point_and_cell_data(tmp_path, extension):
    m = committed_mesh("cube_coarse.msh")
    x = m.points * 1.1 + 0.2
    pdata = {"displacement": add_point_data(x, (3,)), "mass": add_point_data(x, ()),
             "separation": add_point_data(x, (3, 3), seed=5)}
    cdata = {"plastic_strain": add_cell_data(m.tets, (3, 3)), "quality": add_cell_data(m.tets, (), seed=2)}
    back = write_read(tmp_path, write_vtu, x, m.tets, pdata, cdata, extension)
    # binary float64 formats store the numbers exactly: atol 0
    assert_roundtrip_equal(back, x, m.tets, pdata, cdata, atol=0.0)


def test_read_mesh_of_written_vtu_gives_the_same_mesh(tmp_path):
    m = committed_mesh("sphere.msh")
    write_mesh(tmp_path / "s.vtu", m)
    r = read_mesh(tmp_path / "s.vtu")
    assert np.array_equal(r.points, m.points) and np.array_equal(r.tets, m.tets)


def test_msh_physical_groups_become_node_sets():
    m = read_mesh(MESHES / "bar.msh")
    assert set(m.node_sets) == {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"}
    lo, hi = m.bounding_box()
    for ax, a in enumerate("xyz"):
        assert np.abs(m.points[m.node_sets[f"{a}min"], ax] - lo[ax]).max() <= 1e-12
        assert np.abs(m.points[m.node_sets[f"{a}max"], ax] - hi[ax]).max() <= 1e-12
    # every boundary node lies in some set, and no interior node does
    in_sets = np.unique(np.concatenate(list(m.node_sets.values())))
    assert np.array_equal(in_sets, m.boundary_nodes())


def test_unused_nodes_dropped_and_sets_renumbered(tmp_path):
    pts = np.array([[9.0, 9, 9], [0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    cells = [("tetra", np.array([[1, 2, 3, 4]])), ("triangle", np.array([[2, 3, 4]]))]
    mm = meshio.Mesh(pts, cells, cell_data={"gmsh:physical": [np.array([1]), np.array([2])],
                                            "gmsh:geometrical": [np.array([1]), np.array([1])]},
                     field_data={"body": np.array([1, 3]), "slanted": np.array([2, 2])})
    meshio.write(tmp_path / "t.msh", mm, file_format="gmsh22", binary=False)
    m = read_mesh(tmp_path / "t.msh")
    assert m.n_nodes == 4 and np.array_equal(m.points, pts[1:])
    assert m.node_sets["slanted"].tolist() == [1, 2, 3]


def test_read_mesh_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such mesh file"):
        read_mesh(tmp_path / "missing.vtu")
    meshio.write(tmp_path / "tri.vtu", meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(MeshError, match=r"no tetrahedra \(cell types: \['triangle'\]\)"):
        read_mesh(tmp_path / "tri.vtu")


def test_write_vtu_rejects_mismatched_data(tmp_path):
    m = committed_mesh("cube_coarse.msh")
    with pytest.raises(ValueError, match=r"cell field 'q' has 3 rows for 386 elements"):
        write_vtu(tmp_path / "x.vtu", m.points, m.tets, cell_data={"q": np.zeros(3)})
    with pytest.raises(ValueError, match=r"point field 'p' has 2 rows for 143 nodes"):
        write_vtu(tmp_path / "x.vtu", m.points, m.tets, point_data={"p": np.zeros((2, 3))})


def test_write_pvd_indexes_the_series(tmp_path):
    files = [tmp_path / "frames" / f"f{i:03d}.vtu" for i in range(3)]
    times = [0.0, 0.1, 1 / 3]
    p = write_pvd(tmp_path / "series.pvd", files, times)
    ds = ET.parse(p).getroot().find("Collection").findall("DataSet")
    assert [d.get("file") for d in ds] == ["frames/f000.vtu", "frames/f001.vtu", "frames/f002.vtu"]
    assert [float(d.get("timestep")) for d in ds] == times  # written with 17 digits: exact
    with pytest.raises(ValueError, match="same length"):
        write_pvd(tmp_path / "bad.pvd", files, times[:2])


def test_read_msh_prints_nothing(capfd):
    """meshio's format guessing used to print a blank line to stdout for .msh."""
    read_mesh(MESHES / "bar.msh")
    out, _ = capfd.readouterr()
    assert out == ""
