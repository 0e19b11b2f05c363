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
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from .errors import InputError, MissingFileError, MixedMeshWarning
from .mesh import MeshError, TetMesh

__all__ = ["read_mesh", "mesh_format", "write_mesh", "write_vtu", "write_pvd", "to_jsonable", "MixedMeshWarning"]


#: Cell types of dimension lower than three: gmsh physical groups (node sets), never dropped volume.
_SURFACE_CELLS = ("vertex", "line", "triangle", "quad", "polygon")


def mesh_format(path: str | os.PathLike) -> str:
    """The meshio format name of a mesh file, from its suffix.

    Raises
    ------
    MeshError
        When no reader or writer knows the suffix (lists the known ones).
    """
    import meshio

    name = Path(path).name.lower()
    exts = meshio.extension_to_filetypes
    # longest match first: "x.vol.gz" is ".vol.gz", not ".gz"
    for ext in sorted(exts, key=len, reverse=True):
        if name.endswith(ext) and len(name) > len(ext):
            return "gmsh" if ext == ".msh" else exts[ext][0]
    raise MeshError(f"{path}: unknown mesh file extension '{Path(path).suffix}' "
                    f"(known: {', '.join(sorted(e for e in exts if e.count('.') == 1))})")


def read_mesh(path: str | os.PathLike) -> TetMesh:
    """Read a tetrahedral mesh with meshio.

    Parameters
    ----------
    path : path
        Any format meshio reads. Only ``tetra`` cells are used; other volume
        cells (hexahedra, wedges, ...) are dropped with a warning that counts
        them; nodes used by no tetrahedron are dropped (with the node sets
        renumbered).

    Returns
    -------
    TetMesh

    Raises
    ------
    MissingFileError
        No such file.
    MeshError
        The path is a directory, the extension is unknown, the file cannot be
        parsed, holds no tetrahedra, or a cell uses a node index outside the
        file's node list (named with the file); and every refusal of
        :class:`~ductile.mesh.TetMesh`.
    """
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"{path} is a directory, not a mesh file")
    if not path.is_file():
        raise MissingFileError(f"no such mesh file: {path}")
    m = _meshio_read(path, mesh_format(path))
    blocks = [c.data for c in m.cells if c.type == "tetra"]
    if not blocks:
        raise MeshError(f"{path}: no tetrahedra (cell types: {sorted({c.type for c in m.cells}) or 'none'})")
    dropped: dict[str, int] = {}
    for c in m.cells:
        if c.type != "tetra" and not c.type.startswith(_SURFACE_CELLS):
            dropped[c.type] = dropped.get(c.type, 0) + len(c.data)
    if dropped:
        warnings.warn(f"{path}: dropped {sum(dropped.values())} non-tetrahedral volume cells "
                      f"({', '.join(f'{n} {k}' for k, n in sorted(dropped.items()))}); only tetrahedra are simulated",
                      MixedMeshWarning, stacklevel=2)
    pts = np.asarray(m.points)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.issubdtype(pts.dtype, np.number):
        raise MeshError(f"{path}: points must be three coordinates per node, got shape {pts.shape}")
    pts = pts.astype(np.float64)
    n = len(pts)
    for cb in m.cells:  # every index is checked before any is used (remapping, node sets)
        d = np.asarray(cb.data)
        if not d.size:
            continue
        if not np.issubdtype(d.dtype, np.integer):
            raise MeshError(f"{path}: {cb.type} cells hold non-integer node indices")
        out = np.flatnonzero(((d < 0) | (d >= n)).reshape(len(d), -1).any(axis=1))
        if out.size:
            raise MeshError(f"{path}: {cb.type} cell {int(out[0])} of its block uses node indices "
                            f"{d[out[0]].tolist()}, outside the file's {n} nodes ({out.size} such cells)")
    tets = np.concatenate(blocks).astype(np.int64)
    used = np.unique(tets)
    remap = np.full(n, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    node_sets = _physical_node_sets(m, remap)
    try:
        return TetMesh(pts[used], remap[tets], node_sets=node_sets)
    except MeshError as e:  # name the file; ids are those of the file's tetrahedra in order
        raise MeshError(f"{path}: {e}") from None


def _meshio_read(path: Path, fmt: str):
    """``meshio.read`` with a reader failure (garbage, empty, truncated file) as a MeshError."""
    import contextlib
    import io as _io

    import meshio

    # meshio print()s a reader's failure (on stdout, which would corrupt
    # machine-read output such as the oracles' JSON), then prints "Couldn't
    # read file" to stderr and calls sys.exit(1); both streams are captured
    # and the reason becomes one MeshError.
    out, err = _io.StringIO(), _io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), np.errstate(all="ignore"), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")  # readers warn about what they skip; the checks after reading decide
        try:
            return meshio.read(path, file_format=fmt)
        except (Exception, SystemExit) as e:  # noqa: BLE001 - a reader may fail any way on a bad file: input
            text = out.getvalue() + ("" if isinstance(e, SystemExit) else "\n" + str(e))
            why = [ln.strip() for ln in text.splitlines() if ln.strip()]
            what = why[0] if why else "empty, truncated or not in this format"
    raise MeshError(f"{path}: cannot read as a {fmt} mesh file ({what})")


def _physical_node_sets(m, remap: np.ndarray) -> dict[str, np.ndarray]:
    """gmsh physical groups of points, lines and surfaces as node sets (renumbered)."""
    node_sets: dict[str, np.ndarray] = {}
    phys = m.cell_data.get("gmsh:physical")
    if phys is None or not m.field_data:
        return node_sets
    names = {}
    for k, v in m.field_data.items():
        v = np.asarray(v).ravel()
        if v.size >= 2:
            names[(int(v[1]), int(v[0]))] = k
    dims = {"vertex": 0, "line": 1, "triangle": 2, "quad": 2}
    for cb, tags in zip(m.cells, phys):
        d = dims.get(cb.type)
        if d is None:
            continue
        tags = np.asarray(tags)
        for tag in np.unique(tags):
            name = names.get((d, int(tag)), f"physical_{d}_{int(tag)}")
            ids = remap[np.unique(cb.data[tags == tag])]
            ids = ids[ids >= 0]
            node_sets[name] = np.union1d(node_sets.get(name, np.empty(0, np.int64)), ids)
    return node_sets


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
            raise InputError(f"cell field '{k}' has {v.shape[0]} rows for {m} elements")
        cdata[k] = [v.reshape(m, -1) if v.ndim > 2 else v]
    for k, v in pdata.items():
        if v.shape[0] != len(points):
            raise InputError(f"point field '{k}' has {v.shape[0]} rows for {len(points)} nodes")
        if v.ndim > 2:
            pdata[k] = v.reshape(len(points), -1)
    path = Path(path)
    fmt = mesh_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.write(path, meshio.Mesh(np.asarray(points, dtype=np.float64), [("tetra", np.asarray(tets))],
                                   point_data=pdata, cell_data=cdata), file_format=fmt)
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
        raise InputError("files and times must have the same length")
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
