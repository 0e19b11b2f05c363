"""gmsh front end: boxes, cylinders, spheres and ``.geo`` files to :class:`TetMesh`.

Each function opens a private gmsh session, meshes with a target element
size ``h`` (``Mesh.MeshSizeMin = 0.5 h``, ``Mesh.MeshSizeMax = h``), names the
boundary surfaces as physical groups (they become ``TetMesh.node_sets``),
optionally writes the mesh (``.msh`` through gmsh itself, keeping physical
groups; any other suffix through :mod:`ductile.io`), and returns the mesh.
gmsh output differs between gmsh versions, so tests use meshes generated
once and committed under ``meshes/``.
"""

from __future__ import annotations

import atexit
import contextlib
import contextvars
import math
import numbers
import os
import warnings
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from .errors import MeshError, MissingFileError, CoarseMeshWarning
from .mesh import TetMesh

__all__ = ["box", "cylinder", "sphere", "from_geo", "estimate_elements", "element_limit", "MAX_ELEMENTS"]

#: Volume of the regular tetrahedron of edge 1 (1 / (6 sqrt 2)).
_REGULAR_TET = 1.0 / (6.0 * math.sqrt(2.0))
#: gmsh's count at ``MeshSizeMax = h`` over ``V / (h^3 / (6 sqrt 2))``: measured 0.55-0.90 on two
#: boxes, a cylinder and a sphere at h = 0.05, 0.025, 0.0125 (1032 to 64184 tetrahedra; the ratio
#: falls towards 0.55 as the mesh gets finer), so 1 is a rounded upper value.
_COUNT_FACTOR = 1.0
#: Meshes estimated above this many tetrahedra are refused unless forced (:func:`element_limit`):
#: about 1.5 GB of gmsh memory while meshing and, at the ~1000 steps/s of a thousand-element mesh,
#: days of stepping; the largest built-in scene has about 20 000.
MAX_ELEMENTS = 2_000_000
#: The limit in force (per thread and task: concurrent sweep cases do not see each other's).
_limit: contextvars.ContextVar[float | None] = contextvars.ContextVar("ductile_element_limit", default=None)
_UNSET = -1.0


@contextlib.contextmanager
def element_limit(limit: float | None) -> Iterator[None]:
    """Within the block, refuse meshes estimated above ``limit`` tetrahedra (None: no limit; ``--force``)."""
    token = _limit.set(_UNSET if limit is None else limit)
    try:
        yield
    finally:
        _limit.reset(token)


def _current_limit() -> float | None:
    """The limit in force: :func:`element_limit`'s, else :data:`MAX_ELEMENTS`."""
    v = _limit.get()
    return MAX_ELEMENTS if v is None else None if v == _UNSET else v


def estimate_elements(volume: float, h: float) -> float:
    """Tetrahedra gmsh makes for a body of ``volume`` [m^3] at element size ``h`` [m] (an estimate).

    ``volume / (h^3 / (6 sqrt 2))``, the count of regular tetrahedra of edge ``h``, times
    the measured ratio of gmsh's count to it (:data:`_COUNT_FACTOR`).
    """
    with np.errstate(over="ignore", divide="ignore"):
        return float(_COUNT_FACTOR * np.float64(volume) / (_REGULAR_TET * np.float64(h) ** 3))


def _check_estimate(volume: float, h: float | None, what: str) -> None:
    """Refuse, before gmsh meshes, a body whose element estimate is above the limit."""
    limit = _current_limit()
    if limit is None or not (isinstance(h, numbers.Real) and 0 < h < math.inf):
        return  # no limit, or an h the gmsh session refuses with its own message
    n = estimate_elements(volume, h)
    if n > limit:
        raise MeshError(f"{what} at h = {h:.3g} m would have about {n:.3g} tetrahedra (volume {volume:.3g} m^3), "
                        f"over the limit of {limit:.3g}: give a larger h, or --force (`ductile run`, `ductile mesh`; "
                        f"meshing.element_limit(None) in Python) to mesh it anyway")


def _check_output(output: str | os.PathLike | None) -> None:
    """Refuse an output path that cannot be written, before any meshing.

    Raises
    ------
    MeshError
        Unknown file extension (see :func:`ductile.io.mesh_format`) or the
        path is a directory.
    """
    if output is None:
        return
    from .io import mesh_format

    p = Path(output)
    if p.is_dir():
        raise MeshError(f"output {p} is a directory; give a file name such as {p / 'mesh.msh'}")
    mesh_format(p)


@contextlib.contextmanager
def _session(h: float | None) -> Iterator[Any]:
    import gmsh

    if h is not None and not (np.isfinite(h) and h > 0):
        raise MeshError(f"element size h must be a positive number, got {h}")
    if any(not done.is_set() for done in _left):
        raise MeshError("gmsh is still meshing the mesh a Ctrl-C interrupted, in the background (gmsh meshes "
                        "one model at a time and cannot be stopped): wait until it ends, or start a new process")
    if _left:  # that thread has ended since: its session can be finalized now
        _left.clear()
        gmsh.finalize()
    # not interruptible: gmsh would otherwise set SIGINT to the default action (kill the
    # process) for good, so Ctrl-C could never reach the run's own interrupt handling
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 1)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        if h is not None:
            gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * h)
            gmsh.option.setNumber("Mesh.MeshSizeMax", h)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
            # OCC gives every geometry point a size of about a tenth of the
            # bounding-box diagonal; on bodies smaller than ~10 h that size,
            # clamped to [0.5 h, h], overrode h (a 0.2 m cube had the same
            # mesh for every h from 0.035 to 0.07). Sizes come from h alone.
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.model.add("ductile")
        try:
            yield gmsh
        except Exception as e:
            # The gmsh API raises bare Exception (syntax errors in a .geo,
            # failed meshing); make it an expected error so the command line
            # prints one line instead of a traceback.
            if type(e) is Exception:
                raise MeshError(f"gmsh: {e}") from None
            raise
    finally:
        if not _left:  # else interrupted while gmsh meshes in its thread: finalizing now could crash it
            gmsh.finalize()


def _generate(gmsh) -> None:
    """``gmsh.model.mesh.generate(3)`` in a worker thread, so that Ctrl-C reaches Python while gmsh meshes.

    The main thread waits in short joins, where a KeyboardInterrupt is raised at once; gmsh then
    goes on in the (daemon) thread until it ends or the process exits. Its session is not finalized
    while it runs (``_session`` skips it, and refuses to open another), and a process that exits
    before it ends leaves through :func:`_exit_while_meshing`.
    """
    import threading

    failure: list[BaseException] = []
    done = threading.Event()  # not Thread.is_alive: a join that Ctrl-C interrupts marks the thread stopped

    def work() -> None:
        try:
            gmsh.model.mesh.generate(3)
        except BaseException as e:  # handed to the main thread
            failure.append(e)
        finally:
            done.set()

    t = threading.Thread(target=work, name="gmsh-generate", daemon=True)
    try:
        t.start()
        while not done.is_set():
            t.join(0.05)
    except KeyboardInterrupt:
        global _exit_registered
        if not _exit_registered:
            atexit.register(_exit_while_meshing)
            _exit_registered = True
        _left.append(done)
        raise
    if failure:
        raise failure[0]


#: the end-of-meshing event of the gmsh thread a Ctrl-C left meshing (at most one: no session opens
#: while it runs), until the next session finalizes it
_left: list[Any] = []
_exit_registered = False


def _exit_while_meshing() -> None:
    """At interpreter exit, while a gmsh thread left by a Ctrl-C still meshes: end the process at once.

    Exiting normally runs the C library's exit handlers (OpenSSL's cleanup, C++ static destructors)
    under the running thread; that crashed the process with SIGSEGV in 3 of 25 exits (an interrupted
    1 m box at h = 0.03, both cores loaded), and in none of 60 with this handler. So standard
    output, standard error and logging are flushed, and the process ends with
    ``os._exit(130)``, the status of an interrupted command, whatever status it was leaving with;
    the other exit handlers do not run and other open files are not flushed. Once the thread has
    ended, the exit is the ordinary one.
    """
    if all(done.is_set() for done in _left):
        return
    import logging
    import sys

    try:
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
    finally:
        os._exit(130)


def _extract(gmsh, output: str | os.PathLike | None) -> TetMesh:
    """Turn the current gmsh model's tetrahedra into a TetMesh."""
    _generate(gmsh)
    if output is not None:
        p = Path(output)
        if p.suffix.lower() == ".msh":
            p.parent.mkdir(parents=True, exist_ok=True)
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            gmsh.option.setNumber("Mesh.Binary", 0)
            gmsh.write(str(p))
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    tags = np.asarray(tags, dtype=np.int64)
    _, etags = gmsh.model.mesh.getElementsByType(4)
    etags = np.asarray(etags, dtype=np.int64).reshape(-1, 4)
    if etags.size == 0:
        raise MeshError("gmsh produced no tetrahedra (is the geometry a closed volume?)")
    lookup = np.full(tags.max() + 1, -1, dtype=np.int64)
    lookup[tags] = np.arange(len(tags))
    tet_idx = lookup[etags]
    used = np.unique(tet_idx)
    remap = np.full(len(tags), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    node_sets = {}
    for dim, ptag in gmsh.model.getPhysicalGroups():
        if dim == 3:
            continue
        name = gmsh.model.getPhysicalName(dim, ptag) or f"physical_{dim}_{ptag}"
        ntags, _ = gmsh.model.mesh.getNodesForPhysicalGroup(dim, ptag)
        ids = remap[lookup[np.asarray(ntags, dtype=np.int64)]]
        node_sets[name] = np.unique(ids[ids >= 0])
    mesh = TetMesh(coords[used], remap[tet_idx], node_sets=node_sets)
    if output is not None and Path(output).suffix.lower() != ".msh":
        from .io import write_mesh

        write_mesh(output, mesh)
    return mesh


def _name_box_faces(gmsh, lo: np.ndarray, hi: np.ndarray, vol_tag: int) -> None:
    names = {}
    for dim, tag in gmsh.model.getBoundary([(3, vol_tag)], oriented=False):
        c = np.asarray(gmsh.model.occ.getCenterOfMass(dim, tag))
        for ax, a in enumerate("xyz"):
            tol = 1e-9 * max(1.0, float(np.abs(hi - lo).max()))
            if abs(c[ax] - lo[ax]) < tol:
                names[f"{a}min"] = tag
            if abs(c[ax] - hi[ax]) < tol:
                names[f"{a}max"] = tag
    for name, tag in names.items():
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [tag]), name)


def _body(gmsh, vol_tag: int) -> None:
    gmsh.model.setPhysicalName(3, gmsh.model.addPhysicalGroup(3, [vol_tag]), "body")


def box(size: Sequence[float], h: float, origin: Sequence[float] = (0.0, 0.0, 0.0),
        output: str | os.PathLike | None = None) -> TetMesh:
    """Mesh an axis-aligned box.

    Parameters
    ----------
    size : (3,) sequence of float
        Edge lengths along x, y, z [m].
    h : float
        Target element size [m].
    origin : (3,) sequence of float
        The minimum corner.
    output : path, optional
        Also write the mesh here (``.msh`` keeps physical groups).

    Returns
    -------
    TetMesh
        With node sets ``xmin, xmax, ymin, ymax, zmin, zmax``.

    Examples
    --------
    >>> from ductile.meshing import box
    >>> m = box((1.0, 0.2, 0.1), h=0.05)
    >>> bool(abs(m.volumes().sum() - 0.02) < 1e-12)
    True
    """
    size_ = np.asarray(size, dtype=float)
    origin_ = np.asarray(origin, dtype=float)
    if size_.shape != (3,) or not np.all(np.isfinite(size_) & (size_ > 0)):
        raise MeshError(f"box size must be three positive numbers (finite), got {size_.tolist()}")
    if origin_.shape != (3,) or not np.all(np.isfinite(origin_)):
        raise MeshError(f"box origin must be three finite numbers, got {origin_.tolist()}")
    _check_output(output)
    if isinstance(h, numbers.Real) and math.isfinite(h) and h > 0:  # else _session refuses h
        _warn_if_coarse(size_, float(h))
    _check_estimate(float(np.prod(size_)), h, f"a box of {' x '.join(f'{x:g}' for x in size_)} m")
    with _session(h) as gmsh:
        v = gmsh.model.occ.addBox(*origin_, *size_)
        gmsh.model.occ.synchronize()
        _name_box_faces(gmsh, origin_, origin_ + size_, v)
        _body(gmsh, v)
        return _extract(gmsh, output)


def _warn_if_coarse(size: np.ndarray, h: float) -> None:
    """Warn (:class:`CoarseMeshWarning`) if ``h`` exceeds the box's smallest dimension or gives
    fewer than two elements across it (often a length in the wrong unit: h = 20 for a 0.2 m box)."""
    axis = int(np.argmin(size))
    across = float(size[axis]) / h
    if across < 2:
        smallest = f"the smallest box dimension {size[axis]:g} m ({'xyz'[axis]})"
        what = (f"exceeds {smallest}: {across:.3g} element sizes across it" if across < 1
                else f"gives {across:.3g} element size{'' if across == 1 else 's'} across {smallest}")
        warnings.warn(f"box mesh size h = {h:g} m {what}; lengths are in metres: give h <= "
                      f"{size[axis] / 2:g} m for at least two elements across", CoarseMeshWarning, stacklevel=3)


def cylinder(radius: float, length: float, h: float, axis: int = 0,
             output: str | os.PathLike | None = None) -> TetMesh:
    """Mesh a circular cylinder whose axis runs along ``axis`` from the origin.

    Returns
    -------
    TetMesh
        With node sets ``bottom`` (at 0), ``top`` (at ``length``) and ``side``.
    """
    if not (0 < radius < math.inf and 0 < length < math.inf):
        raise MeshError(f"cylinder radius and length must be positive (finite), got {radius}, {length}")
    _check_output(output)
    _check_estimate(math.pi * radius**2 * length, h, f"a cylinder of radius {radius:g} m and length {length:g} m")
    d = np.zeros(3)
    d[axis] = length
    with _session(h) as gmsh:
        v = gmsh.model.occ.addCylinder(0, 0, 0, *d, radius)
        gmsh.model.occ.synchronize()
        for dim, tag in gmsh.model.getBoundary([(3, v)], oriented=False):
            c = np.asarray(gmsh.model.occ.getCenterOfMass(dim, tag))
            t = c[axis]
            name = "bottom" if abs(t) < 1e-9 * length else "top" if abs(t - length) < 1e-9 * length else "side"
            gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [tag]), name)
        _body(gmsh, v)
        return _extract(gmsh, output)


def sphere(radius: float, h: float, center: Sequence[float] = (0.0, 0.0, 0.0),
           output: str | os.PathLike | None = None) -> TetMesh:
    """Mesh a ball. Node set ``surface`` holds its boundary nodes."""
    if not 0 < radius < math.inf:
        raise MeshError(f"sphere radius must be positive (finite), got {radius}")
    if not np.all(np.isfinite(np.asarray(center, dtype=float))) or np.shape(center) != (3,):
        raise MeshError(f"sphere center must be three finite numbers, got {list(center)}")
    _check_output(output)
    _check_estimate(4.0 / 3.0 * math.pi * radius**3, h, f"a sphere of radius {radius:g} m")
    with _session(h) as gmsh:
        v = gmsh.model.occ.addSphere(*center, radius)
        gmsh.model.occ.synchronize()
        tags = [t for _, t in gmsh.model.getBoundary([(3, v)], oriented=False)]
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, tags), "surface")
        _body(gmsh, v)
        return _extract(gmsh, output)


def from_geo(path: str | os.PathLike, h: float | None = None,
             output: str | os.PathLike | None = None) -> TetMesh:
    """Mesh a gmsh ``.geo`` (or ``.brep``/``.step``) file.

    Physical surface groups become node sets. If the file defines physical
    groups but no physical volume, all volumes are meshed anyway.
    """
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"{path} is a directory, not a geometry file")
    if not path.is_file():
        raise MissingFileError(f"no such geometry file: {path}")
    _check_output(output)
    with _session(h) as gmsh:
        gmsh.open(str(path))
        if gmsh.model.getPhysicalGroups() and not gmsh.model.getPhysicalGroups(3):
            vols = [t for _, t in gmsh.model.getEntities(3)]
            if vols:
                gmsh.model.addPhysicalGroup(3, vols)
        if h is not None:  # the bounding box's volume: an upper bound of the body's
            x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(-1, -1)
            _check_estimate(max(0.0, (x1 - x0) * (y1 - y0) * (z1 - z0)), h, f"{path.name} (its bounding box)")
        return _extract(gmsh, output)
