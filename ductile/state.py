"""Simulation state: growable per-node and per-element arrays.

A :class:`State` holds everything that evolves during a run: rest and world
coordinates, velocities, connectivity, plastic strain, the per-element shape
gradients and volumes, the lumped masses and the boundary-condition node
masks.  Fracture adds nodes and elements; storage grows by doubling so that
a fracture event costs time proportional to what it touches, not to the
mesh size.  Attributes are *views* of the active part of the storage: take
them again after :meth:`State.add_nodes` / :meth:`State.add_elements`.

Rules for fields when the mesh changes (docs/method.md §7.9, project rules):

* node float fields (``rest``, ``x``, ``v``) are interpolated on a cut edge
  with the cut's edge parameter and copied when a node is replicated;
* node masks (boundary-condition sets) are copied on replication, and a new
  edge node is in a set only when both end nodes are (logical AND);
* element fields (``plastic_strain`` and any in ``element_fields``) are
  inherited from the parent element;
* ``B``, ``vol`` and ``mass`` are derived and recomputed locally.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, BinaryIO, Iterable, Mapping, Sequence

import numpy as np

from . import element as el
from .errors import InputError, MeshError, UnknownNameError
from .mesh import TetMesh

__all__ = ["State", "load_state"]


class _Pool:
    """Arrays sharing one leading length that grow by doubling."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.cap = max(n, 1)
        self.arrays: dict[str, np.ndarray] = {}

    def put(self, name: str, a: np.ndarray) -> None:
        a = np.asarray(a)
        if len(a) != self.n:
            raise InputError(f"field '{name}' has {len(a)} rows, expected {self.n}")
        buf = np.zeros((self.cap,) + a.shape[1:], dtype=a.dtype)
        buf[: self.n] = a
        self.arrays[name] = buf

    def get(self, name: str) -> np.ndarray:
        return self.arrays[name][: self.n]

    def grow(self, k: int) -> np.ndarray:
        """Append ``k`` rows (zero-filled); return their indices."""
        need = self.n + k
        if need > self.cap:
            cap = max(need, 2 * self.cap)
            for name, a in self.arrays.items():
                b = np.zeros((cap,) + a.shape[1:], dtype=a.dtype)
                b[: self.n] = a[: self.n]
                self.arrays[name] = b
            self.cap = cap
        idx = np.arange(self.n, need)
        self.n = need
        return idx


class State:
    """Mutable simulation state over a tetrahedral mesh.

    Parameters
    ----------
    mesh : TetMesh
        Rest configuration (its node sets become node masks).
    density : float
        Rest density for the lumped masses [kg/m^3].
    x, v : (n, 3) arrays, optional
        World positions (default: rest) and velocities (default: zero).
    plastic_strain : (m, 3, 3) array, optional
        Initial plastic strain (default: zero).
    dtype : numpy dtype
        Floating type of the dynamic fields (float64 by default; float32 only
        for precision studies).

    Attributes
    ----------
    t : float
        Simulated time [s].
    step : int
        Number of completed time steps.
    """

    def __init__(self, mesh: TetMesh, density: float, x: np.ndarray | None = None,
                 v: np.ndarray | None = None, plastic_strain: np.ndarray | None = None,
                 dtype: np.dtype | type = np.float64) -> None:
        self.density = float(density)
        self.dtype = np.dtype(dtype)
        n, m = mesh.n_nodes, mesh.n_elements
        self._nodes = _Pool(n)
        self._elems = _Pool(m)
        self._nodes.put("rest", mesh.points.astype(np.float64))
        self._nodes.put("x", (mesh.points if x is None else np.asarray(x)).astype(self.dtype))
        self._nodes.put("v", (np.zeros((n, 3)) if v is None else np.asarray(v)).astype(self.dtype))
        self._nodes.put("mass", np.zeros(n))
        self.mask_names: list[str] = []
        for name, ids in mesh.node_sets.items():
            mask = np.zeros(n, dtype=bool)
            mask[ids] = True
            self.set_mask(name, mask)
        self._elems.put("tets", mesh.tets.astype(np.int64))
        eps_p = np.zeros((m, 3, 3)) if plastic_strain is None else np.asarray(plastic_strain, dtype=float)
        self._elems.put("plastic_strain", eps_p)
        self._elems.put("B", np.zeros((m, 4, 3), dtype=self.dtype))
        self._elems.put("vol", np.zeros(m, dtype=self.dtype))
        self.element_field_names: list[str] = []
        self.extra: dict[str, np.ndarray] = {}  # arrays saved beside the state (load_state fills it)
        self.t = 0.0
        self.step = 0
        self.recompute_elements(np.arange(m))
        self.recompute_mass()

    # ---- views -------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        """Number of active nodes."""
        return self._nodes.n

    @property
    def n_elements(self) -> int:
        """Number of active elements."""
        return self._elems.n

    rest = property(lambda self: self._nodes.get("rest"), doc="Rest coordinates (n, 3), float64.")
    x = property(lambda self: self._nodes.get("x"), doc="World positions (n, 3).")
    v = property(lambda self: self._nodes.get("v"), doc="Velocities (n, 3).")
    mass = property(lambda self: self._nodes.get("mass"), doc="Lumped masses (n,).")
    tets = property(lambda self: self._elems.get("tets"), doc="Connectivity (m, 4).")
    B = property(lambda self: self._elems.get("B"), doc="Shape gradients (m, 4, 3).")
    vol = property(lambda self: self._elems.get("vol"), doc="Rest volumes (m,).")
    plastic_strain = property(lambda self: self._elems.get("plastic_strain"),
                              doc="Plastic strain (m, 3, 3), doubled-strain convention.")

    @x.setter  # type: ignore[no-redef]
    def x(self, value: np.ndarray) -> None:
        self._nodes.get("x")[...] = value

    @v.setter  # type: ignore[no-redef]
    def v(self, value: np.ndarray) -> None:
        self._nodes.get("v")[...] = value

    @plastic_strain.setter  # type: ignore[no-redef]
    def plastic_strain(self, value: np.ndarray) -> None:
        self._elems.get("plastic_strain")[...] = value

    def mask(self, name: str) -> np.ndarray:
        """Boolean node mask of a named node set (view)."""
        if name not in self.mask_names:
            raise UnknownNameError(f"no node set '{name}' (known: {', '.join(self.mask_names) or 'none'})")
        return self._nodes.get("mask:" + name)

    def set_mask(self, name: str, mask: np.ndarray) -> None:
        """Add or replace a named node mask (follows the node rules above)."""
        mask = np.asarray(mask, dtype=bool)
        if name in self.mask_names:
            self._nodes.get("mask:" + name)[...] = mask
        else:
            self._nodes.put("mask:" + name, mask)
            self.mask_names.append(name)

    def element_field(self, name: str) -> np.ndarray:
        """An extra per-element field (view), inherited on splits."""
        return self._elems.get("field:" + name)

    def set_element_field(self, name: str, values: np.ndarray) -> None:
        """Add or replace an extra per-element field."""
        if name in self.element_field_names:
            self._elems.get("field:" + name)[...] = values
        else:
            self._elems.put("field:" + name, np.asarray(values))
            self.element_field_names.append(name)

    def element_points(self, which: str = "x") -> np.ndarray:
        """Per-element node coordinates ``(m, 4, 3)`` of ``rest``, ``x`` or ``v``."""
        return self._nodes.get(which)[self.tets]

    # ---- growth ------------------------------------------------------------
    def add_nodes(self, parents_a: np.ndarray, parents_b: np.ndarray | None = None,
                  s: np.ndarray | None = None) -> np.ndarray:
        """Append nodes: copies of ``parents_a``, or points on edges.

        Parameters
        ----------
        parents_a : (k,) int array
        parents_b : (k,) int array, optional
            Second end of each edge; with ``s`` the new node sits at
            ``(1 - s) a + s b`` in rest, world and velocity space.
        s : (k,) float array, optional
            Edge parameters in (0, 1).

        Returns
        -------
        (k,) int array
            Indices of the new nodes. Their mass is zero until
            :meth:`recompute_mass` is called for them.
        """
        a = np.asarray(parents_a, dtype=np.int64)
        idx = self._nodes.grow(len(a))
        arr = self._nodes.arrays
        for name in ("rest", "x", "v"):
            buf = arr[name]
            if parents_b is None:
                buf[idx] = buf[a]
            else:
                b = np.asarray(parents_b, dtype=np.int64)
                w = np.asarray(s, dtype=np.float64)[:, None]
                buf[idx] = (1.0 - w) * buf[a] + w * buf[b]
        for name in self.mask_names:
            buf = arr["mask:" + name]
            buf[idx] = buf[a] if parents_b is None else (buf[a] & buf[np.asarray(parents_b)])
        arr["mass"][idx] = 0.0
        return idx

    def add_elements(self, tets: np.ndarray, parents: np.ndarray) -> np.ndarray:
        """Append elements inheriting plastic strain and extra fields from ``parents``.

        ``B`` and ``vol`` of the new elements are computed here.

        Returns
        -------
        (k,) int array
            Indices of the new elements.
        """
        tets = np.asarray(tets, dtype=np.int64).reshape(-1, 4)
        parents = np.asarray(parents, dtype=np.int64)
        idx = self._elems.grow(len(tets))
        arr = self._elems.arrays
        arr["tets"][idx] = tets
        arr["plastic_strain"][idx] = arr["plastic_strain"][parents]
        for name in self.element_field_names:
            arr["field:" + name][idx] = arr["field:" + name][parents]
        self.recompute_elements(idx)
        return idx

    def set_element_nodes(self, elems: np.ndarray, tets: np.ndarray) -> None:
        """Replace the connectivity of existing elements and recompute ``B``, ``vol``."""
        elems = np.asarray(elems, dtype=np.int64)
        self._elems.arrays["tets"][elems] = tets
        self.recompute_elements(elems)

    def recompute_elements(self, elems: np.ndarray) -> None:
        """Recompute shape gradients and rest volumes of the given elements."""
        elems = np.asarray(elems, dtype=np.int64)
        if elems.size == 0:
            return
        rest = self._nodes.arrays["rest"][self._elems.arrays["tets"][elems]]
        B, vol = el.shape_gradients(rest)
        self._elems.arrays["B"][elems] = B
        self._elems.arrays["vol"][elems] = vol

    def recompute_mass(self, nodes: np.ndarray | Sequence[int] | None = None,
                       incident: Mapping[int, Iterable[int]] | Sequence[Iterable[int]] | None = None) -> None:
        """Lumped masses ``rho vol / 4`` per element and node (docs/method.md §9.1).

        With ``nodes`` and ``incident`` (node -> its elements), only those
        nodes are recomputed; otherwise all nodes are.
        """
        if nodes is None:
            w = np.repeat(self.density * self.vol[:, None] / 4.0, 4, axis=1)
            self._nodes.arrays["mass"][: self.n_nodes] = el.scatter(w, self.tets, self.n_nodes)
            return
        m = self._nodes.arrays["mass"]
        vol = self.vol
        assert incident is not None  # given with nodes (the topology's incidence)
        for i in nodes:  # local: only the nodes a fracture event touched
            # summed in element order: a set's iteration order depends on its history (adds and
            # removals), and a rebuilt topology (a resumed run) must give the same bits
            m[i] = self.density * float(np.sum(vol[np.fromiter(sorted(incident[i]), dtype=np.int64)])) / 4.0

    # ---- diagnostics ---------------------------------------------------------
    def kinetic_energy(self) -> float:
        """Lumped kinetic energy ``1/2 sum m |v|^2`` [J]."""
        return 0.5 * float(np.sum(self.mass * np.einsum("ij,ij->i", self.v, self.v)))

    def momentum(self) -> np.ndarray:
        """Linear momentum ``sum m v`` [kg m/s]."""
        return (self.mass[:, None] * self.v).sum(axis=0)

    def angular_momentum(self, origin: np.ndarray | None = None) -> np.ndarray:
        """Angular momentum ``sum m (x - origin) x v`` [kg m^2/s]."""
        r = self.x - (0.0 if origin is None else origin)
        return np.cross(r, self.mass[:, None] * self.v).sum(axis=0)

    def center_of_mass(self) -> np.ndarray:
        """Mass-weighted mean world position [m]."""
        return (self.mass[:, None] * self.x).sum(axis=0) / self.mass.sum()

    def to_mesh(self) -> TetMesh:
        """The current rest mesh as a :class:`TetMesh` (validates it)."""
        sets = {k: np.flatnonzero(self.mask(k)) for k in self.mask_names}
        return TetMesh(self.rest.copy(), self.tets.copy(), node_sets=sets)

    # ---- files -------------------------------------------------------------
    def save(self, path: str | os.PathLike | BinaryIO, **extra: np.ndarray) -> Path | BinaryIO:
        """Write the full state to ``.npz`` (see :func:`load_state`)."""
        data = {
            "rest": self.rest, "x": self.x, "v": self.v, "tets": self.tets,
            "plastic_strain": self.plastic_strain, "t": np.float64(self.t), "step": np.int64(self.step),
            "density": np.float64(self.density), "dtype": np.array(self.dtype.str),
            # derived, but saved: local recomputation after fracture sums in another order than a fresh one,
            # and a loaded state must continue bitwise as the saved one would
            "mass": self.mass,
        }
        for k in self.mask_names:
            data["mask:" + k] = self.mask(k)
        for k in self.element_field_names:
            data["field:" + k] = self.element_field(k)
        for k, val in extra.items():
            data["extra:" + k] = np.asarray(val)
        if not hasattr(path, "write"):  # a path (a file object is written as it is)
            path = Path(path)
        np.savez_compressed(path, **data)
        return path  # type: ignore[return-value]


def _check_saved(path: str | os.PathLike, d: Any) -> TetMesh:
    """The rest mesh of a saved state, validated; :class:`MeshError` names the file, element and rule."""
    missing = [k for k in ("rest", "x", "v", "tets", "plastic_strain", "t", "step", "density", "dtype")
               if k not in d]
    if missing:
        raise MeshError(f"{path}: not a saved state: missing array '{missing[0]}'")
    n, m = len(d["rest"]), len(d["tets"])
    for key, shape in (("x", (n, 3)), ("v", (n, 3)), ("plastic_strain", (m, 3, 3))):
        a = d[key]
        if a.shape != shape:
            raise MeshError(f"{path}: array '{key}' has shape {a.shape}, expected {shape}")
        bad = np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).all(axis=1))
        if bad.size:
            what = "node" if key != "plastic_strain" else "element"
            raise MeshError(f"{path}: {what} {int(bad[0])}: non-finite '{key}' ({bad.size} rows)")
    masks = {k[5:]: np.flatnonzero(d[k]) for k in d.files if k.startswith("mask:")}
    try:
        # the simulation writes positively oriented, non-degenerate elements only: refuse, never repair
        return TetMesh(d["rest"], d["tets"], node_sets=masks, fix_orientation=False)
    except MeshError as e:
        raise MeshError(f"{path}: state refused: {e}") from None


def load_state(path: str | os.PathLike) -> State:
    """Load a :class:`State` written by :meth:`State.save`.

    Extra arrays saved with the state are returned in ``state.extra``. The
    rest mesh is validated as :class:`~ductile.mesh.TetMesh` validates any
    mesh (:func:`ductile.mesh.degenerate` is the rule for zero volume), and
    negatively oriented elements are refused rather than flipped.

    Raises
    ------
    MeshError
        The file is not a saved state or fails validation; the message
        names the file, the element (or node) and the rule.
    """
    with np.load(path, allow_pickle=False) as d:
        mesh = _check_saved(path, d)
        s = State(mesh, float(d["density"]), x=d["x"], v=d["v"], plastic_strain=d["plastic_strain"],
                  dtype=np.dtype(str(d["dtype"])))
        s.t = float(d["t"])
        s.step = int(d["step"])
        for k in d.files:
            if k.startswith("field:"):
                s.set_element_field(k[6:], d[k])
        s.extra = {k[6:]: d[k] for k in d.files if k.startswith("extra:")}
        if "mass" in d.files:
            _restore_mass(path, s, d["mass"])
    return s


#: Saved lumped masses must equal a fresh ``rho vol / 4`` sum to this relative
#: tolerance: they differ only in summation order (local recomputation after
#: fracture events), a few ulps per node.
MASS_RTOL = 1e-12


def _restore_mass(path: str | os.PathLike, s: State, saved: np.ndarray) -> None:
    """Use the saved masses (bitwise the run's), after checking them against a fresh computation."""
    fresh = s.mass
    if saved.shape != fresh.shape:
        raise MeshError(f"{path}: array 'mass' has shape {saved.shape}, expected {fresh.shape}")
    bad = np.flatnonzero(~(np.abs(saved - fresh) <= MASS_RTOL * np.abs(fresh)))
    if bad.size:
        i = int(bad[0])
        raise MeshError(f"{path}: node {i}: saved mass {saved[i]:.17g} differs from the lumped mass rho vol / 4 = "
                        f"{fresh[i]:.17g} of its elements ({bad.size} nodes)")
    fresh[...] = saved
