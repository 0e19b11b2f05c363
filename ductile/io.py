"""Mesh and result files at the edges: meshio import/export, VTU series.

* :func:`read_mesh` reads any tetrahedral file meshio reads (``.msh``,
  ``.vtu``, ``.vtk``, ``.xdmf``, ...); gmsh physical surface groups become
  node sets.
* :func:`write_mesh` / :func:`write_vtu` write a mesh with point and cell
  data (ParaView opens the files).
* :func:`write_pvd` writes the ``.pvd`` index of a VTU time series.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from .mesh import MeshError, TetMesh

__all__ = ["read_mesh", "write_mesh", "write_vtu", "write_pvd", "to_jsonable"]


def read_mesh(path: str | os.PathLike) -> TetMesh:
    """Read a tetrahedral mesh with meshio.

    Parameters
    ----------
    path : path
        Any format meshio reads. Only ``tetra`` cells are used; nodes used by
        no tetrahedron are dropped (with the node sets renumbered).

    Returns
    -------
    TetMesh

    Raises
    ------
    FileNotFoundError, MeshError
    """
    import meshio

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such mesh file: {path}")
    # For ".msh" meshio first tries the ANSYS reader and print()s its failure
    # (a blank line on stdout, which would corrupt machine-read output such as
    # the oracles' JSON); name the gmsh format explicitly.
    m = meshio.read(path, file_format="gmsh" if path.suffix.lower() == ".msh" else None)
    blocks = [c.data for c in m.cells if c.type == "tetra"]
    if not blocks:
        raise MeshError(f"{path}: no tetrahedra (cell types: {sorted({c.type for c in m.cells})})")
    tets = np.concatenate(blocks).astype(np.int64)
    used = np.unique(tets)
    remap = np.full(len(m.points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    node_sets: dict[str, np.ndarray] = {}
    phys = m.cell_data.get("gmsh:physical")
    if phys is not None and m.field_data:
        names = {(int(v[1]), int(v[0])): k for k, v in m.field_data.items()}
        dims = {"vertex": 0, "line": 1, "triangle": 2, "quad": 2}
        for cb, tags in zip(m.cells, phys):
            d = dims.get(cb.type)
            if d is None:
                continue
            for tag in np.unique(tags):
                name = names.get((d, int(tag)), f"physical_{d}_{int(tag)}")
                ids = remap[np.unique(cb.data[tags == tag])]
                ids = ids[ids >= 0]
                node_sets[name] = np.union1d(node_sets.get(name, np.empty(0, np.int64)), ids)
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.shape[1] == 2:
        raise MeshError(f"{path}: 2-D points cannot carry tetrahedra")
    return TetMesh(pts[used], remap[tets], node_sets=node_sets)


def write_vtu(path: str | os.PathLike, points: np.ndarray, tets: np.ndarray,
              point_data: Mapping[str, np.ndarray] | None = None,
              cell_data: Mapping[str, np.ndarray] | None = None) -> Path:
    """Write one unstructured-grid file (format from the suffix, VTU usually).

    Parameters
    ----------
    path : path
    points : (n, 3) array
        Node coordinates to write (e.g. world positions).
    tets : (m, 4) int array
    point_data, cell_data : dict of name to array, optional
        Per-node arrays of shape ``(n, ...)`` and per-element arrays of
        shape ``(m, ...)``; 3x3 tensors are written as 9 components.

    Returns
    -------
    Path
    """
    import meshio

    m = len(tets)
    pdata = {k: np.asarray(v) for k, v in (point_data or {}).items()}
    cdata = {}
    for k, v in (cell_data or {}).items():
        v = np.asarray(v)
        if v.shape[0] != m:
            raise ValueError(f"cell field '{k}' has {v.shape[0]} rows for {m} elements")
        cdata[k] = [v.reshape(m, -1) if v.ndim > 2 else v]
    for k, v in pdata.items():
        if v.shape[0] != len(points):
            raise ValueError(f"point field '{k}' has {v.shape[0]} rows for {len(points)} nodes")
        if v.ndim > 2:
            pdata[k] = v.reshape(len(points), -1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.write(path, meshio.Mesh(np.asarray(points, dtype=np.float64), [("tetra", np.asarray(tets))],
                                   point_data=pdata, cell_data=cdata))
    return path


def write_mesh(path: str | os.PathLike, mesh: TetMesh,
               point_data: Mapping[str, np.ndarray] | None = None,
               cell_data: Mapping[str, np.ndarray] | None = None) -> Path:
    """Write a :class:`TetMesh` (rest configuration) with optional data."""
    return write_vtu(path, mesh.points, mesh.tets, point_data, cell_data)


def write_pvd(path: str | os.PathLike, files: Sequence[str | os.PathLike], times: Sequence[float]) -> Path:
    """Write a ParaView ``.pvd`` collection indexing a VTU time series.

    File names are stored relative to the ``.pvd``'s folder.
    """
    path = Path(path)
    if len(files) != len(times):
        raise ValueError("files and times must have the same length")
    rows = []
    for f, t in zip(files, times):
        rel = os.path.relpath(Path(f), path.parent)
        rows.append(f'    <DataSet timestep="{float(t):.17g}" part="0" file={quoteattr(rel)}/>')
    text = ('<?xml version="1.0"?>\n'
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            '  <Collection>\n' + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    path.write_text(text)
    return path


def to_jsonable(o: Any) -> Any:
    """Plain-JSON copy of nested dicts, lists, numpy arrays and scalars.

    NaN becomes ``None`` (JSON ``null``), infinities the strings ``"inf"`` /
    ``"-inf"``; numpy booleans and integers become Python ones; anything else
    unknown is written as its ``str``. Used for ``summary.json`` and the
    verification results, so both files read the same way.
    """
    if isinstance(o, dict):
        return {str(k): to_jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [to_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return to_jsonable(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return f if math.isfinite(f) else (None if math.isnan(f) else ("inf" if f > 0 else "-inf"))
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, str) or o is None:
        return o
    return str(o)
