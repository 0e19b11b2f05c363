"""Shared test helpers: committed meshes, affine maps, random elements,
meshio round trips (in the style of meshio's own ``tests/helpers.py``) and a
tiny JSON Schema validator for the subset of JSON Schema our schemas use.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "meshes"
#: Unit roundoff of float64.
U = np.finfo(np.float64).eps / 2


@functools.lru_cache(maxsize=None)
def _load(name: str):
    import warnings

    from ductile.io import read_mesh

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_mesh(MESHES / name)


def committed_mesh(name: str):
    """A committed mesh under ``meshes/`` (read once per session; do not mutate)."""
    return _load(name)


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (Rodrigues) about ``axis`` by ``angle``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


#: The reference right-angled tetrahedron and its exact shape gradients.
UNIT_TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
UNIT_TET_B = np.array([[-1.0, -1, -1], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def regular_tet(edge: float = 1.0) -> np.ndarray:
    """A positively oriented regular tetrahedron with the given edge length."""
    t = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    t = t[[0, 2, 1, 3]]  # positive orientation
    return t * edge / (2 * math.sqrt(2))


def outward_boundary_triangles(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Boundary triangles with outward normals, computed by brute force.

    Independent of ``ductile.mesh``: a face is on the boundary if exactly one
    element has it; it is oriented so that its normal points away from that
    element's fourth node.
    """
    from collections import defaultdict

    owner: dict[tuple[int, ...], list[tuple[int, int]]] = defaultdict(list)
    for e, t in enumerate(tets):
        for k in range(4):
            face = tuple(sorted(int(t[j]) for j in range(4) if j != k))
            owner[face].append((e, int(t[k])))
    tris = []
    for face, users in owner.items():
        if len(users) != 1:
            continue
        a, b, c = face
        opp = users[0][1]
        n = np.cross(points[b] - points[a], points[c] - points[a])
        if np.dot(n, points[opp] - points[a]) > 0:
            b, c = c, b
        tris.append((a, b, c))
    return np.array(tris, dtype=np.int64)


# ---- meshio round trips, after meshio's tests/helpers.py ---------------------

def add_point_data(points: np.ndarray, shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    """Random point data of shape ``(n,) + shape``."""
    return np.random.default_rng(seed).random((len(points),) + shape)


def add_cell_data(tets: np.ndarray, shape: tuple[int, ...], seed: int = 1) -> np.ndarray:
    """Random cell data of shape ``(m,) + shape``."""
    return np.random.default_rng(seed).random((len(tets),) + shape)


def write_read(tmp_path: Path, writer, points, tets, point_data, cell_data, extension: str = ".vtu"):
    """Write with ``writer(path, points, tets, point_data, cell_data)``, read back with meshio."""
    import meshio

    p = Path(tmp_path) / f"roundtrip{extension}"
    writer(p, points, tets, point_data, cell_data)
    return meshio.read(p)


def assert_roundtrip_equal(mesh, points, tets, point_data, cell_data, atol: float = 0.0) -> None:
    """The meshio mesh read back holds the same points, tetrahedra and data."""
    assert np.allclose(mesh.points, points, atol=atol, rtol=0)
    blocks = [c.data for c in mesh.cells if c.type == "tetra"]
    assert len(blocks) == 1 and np.array_equal(blocks[0], tets)
    for k, v in point_data.items():
        got = np.asarray(mesh.point_data[k])
        assert np.allclose(got.reshape(v.shape), v, atol=atol, rtol=0), k
    for k, v in cell_data.items():
        got = np.asarray(mesh.cell_data[k][0])
        assert np.allclose(got.reshape(v.shape), v, atol=atol, rtol=0), k


# ---- tiny JSON Schema validator ----------------------------------------------

_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}
SUPPORTED_KEYWORDS = {
    "$schema", "$id", "title", "description", "type", "properties", "required",
    "additionalProperties", "items", "minItems", "maxItems", "minimum",
    "exclusiveMinimum", "oneOf",
}


def schema_errors(  # noqa: C901  (one branch per JSON Schema keyword)
        instance: Any, schema: dict, where: str = "$") -> list[str]:
    """Errors of ``instance`` against ``schema`` (subset of JSON Schema 2020-12).

    Supports exactly :data:`SUPPORTED_KEYWORDS`; any other keyword in the
    schema is reported as an error so the validator never silently ignores
    part of a schema.
    """
    errs: list[str] = []
    unknown = set(schema) - SUPPORTED_KEYWORDS
    if unknown:
        return [f"{where}: schema uses unsupported keywords {sorted(unknown)}"]
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[t](instance) for t in types):
            return [f"{where}: expected type {types}, got {type(instance).__name__}"]
    if "oneOf" in schema:
        n = sum(not schema_errors(instance, s, where) for s in schema["oneOf"])
        if n != 1:
            errs.append(f"{where}: matches {n} of oneOf, expected exactly 1")
    if isinstance(instance, (int, float)) and not isinstance(instance, bool):
        if "minimum" in schema and not instance >= schema["minimum"]:
            errs.append(f"{where}: {instance} < minimum {schema['minimum']}")
        if "exclusiveMinimum" in schema and not instance > schema["exclusiveMinimum"]:
            errs.append(f"{where}: {instance} <= exclusiveMinimum {schema['exclusiveMinimum']}")
    if isinstance(instance, dict):
        for k in schema.get("required", []):
            if k not in instance:
                errs.append(f"{where}: missing required '{k}'")
        props = schema.get("properties", {})
        for k, v in instance.items():
            if k in props:
                errs += schema_errors(v, props[k], f"{where}.{k}")
            elif schema.get("additionalProperties", True) is False:
                errs.append(f"{where}: additional property '{k}'")
    if isinstance(instance, list):
        if "minItems" in schema and len(instance) < schema["minItems"]:
            errs.append(f"{where}: {len(instance)} items < minItems {schema['minItems']}")
        if "maxItems" in schema and len(instance) > schema["maxItems"]:
            errs.append(f"{where}: {len(instance)} items > maxItems {schema['maxItems']}")
        if "items" in schema:
            for i, v in enumerate(instance):
                errs += schema_errors(v, schema["items"], f"{where}[{i}]")
    return errs


def fd_gradient(energy, x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference gradient of ``energy(x)`` with respect to the node
    positions ``x[0]`` of a one-element batch ``(1, 4, 3)``; truncation O(h^2)."""
    g = np.zeros((4, 3))
    for i in range(4):
        for a in range(3):
            xp, xm = x.copy(), x.copy()
            xp[0, i, a] += h
            xm[0, i, a] -= h
            g[i, a] = (energy(xp) - energy(xm)) / (2 * h)
    return g


def deformed_mesh(mesh_name: str, seed: int, rest: int = 0):
    """A committed mesh under a random smooth deformation ``x``, random velocities ``v`` and a
    deviatoric plastic strain; the nodes of the first ``rest`` elements stay at rest (their stress is
    then zero or isotropic: the eigensolver's fallback). Returns ``(mesh, x, v, eps_p)``."""
    m = committed_mesh(mesh_name)
    rng = np.random.default_rng(seed)
    X = m.points
    Y = (X - X.mean(0)) / np.ptp(X, axis=0).max()
    x = X + 0.1 * np.ptp(X, axis=0).max() * np.sin(Y @ rng.standard_normal((3, 3)) * 3 + rng.uniform(0, 6, 3))
    v = rng.standard_normal((len(X), 3))
    if rest:
        nodes = np.unique(m.tets[:rest])
        x[nodes], v[nodes] = X[nodes], 0.0
    eps_p = 0.02 * rng.standard_normal((m.n_elements, 3, 3))
    eps_p = 0.5 * (eps_p + np.swapaxes(eps_p, 1, 2))
    return m, x, v, eps_p - np.trace(eps_p, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3


# ---- the small scenes several test files start from ------------------------------------------------
#: The coarse bar of the run tests (1 m long, one element size h = 0.1 m across its 0.1 m side).
SMALL_BOX = "box = { size = [1.0, 0.2, 0.1], h = 0.1 }"


def run_scene_text(name: str = "small", mesh: str = SMALL_BOX, bc_group: str = "xmax") -> str:
    """A small, quick scene to run: ``mesh``, the brittle demo material, 2 ms in 2 frames, no pictures,
    the nodes of ``bc_group`` pulled at 0.1 m/s along x (the run-directory and life-cycle tests)."""
    return (f'\n[scene]\nname = "{name}"\n[mesh]\n{mesh}\n[material]\npreset = "demo_brittle"\n'
            f'[time]\nduration = 0.002\nframes = 2\n[output]\npictures = false\n'
            f'[[bc]]\ntype = "velocity"\nnodes = {{ group = "{bc_group}" }}\nvalue = [0.1, 0.0, 0.0]\n')


def bar_scene(material: str = 'preset = "demo_brittle"', name: str = "ok") -> str:
    """The head of the scene-parsing tests' scenes: ``[scene]`` named ``name``, the committed bar mesh
    (``file = "bar.msh"``, beside the scene) and a ``[material]`` table of the lines ``material``; text
    appended to it continues the material table (a later ``[table]`` header starts another)."""
    return f'[scene]\nname = "{name}"\n\n[mesh]\nfile = "bar.msh"\n\n[material]\n{material}\n'


#: The opening of the sweep tests' sweeps: bar_pull shortened to a 0.4 m bar, one frame, no output files;
#: a sweep appends its own ``[set]`` lines, ``[grid]``/``[zip]`` and ``[results]``.
TINY_SWEEP_HEAD = ('[sweep]\nname = "tiny"\nscene = "bar_pull"\n\n[set]\n"output.vtu" = false\n'
                   '"output.pictures" = false\n"time.frames" = 1\n"mesh.box.size" = [0.4, 0.1, 0.1]\n')
