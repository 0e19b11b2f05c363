"""Fracture: detection from the separation tensor, events, fragments.

:class:`FractureModel` is called by the time loop once per step, after the
force evaluation (docs/method.md §6 and §7, project rules):

1. per-node separation tensors from the tensile/compressive element forces
   (:func:`ductile.element.separation_tensors`) and their largest eigenpairs
   (:func:`ductile.element.largest_eigenpairs`, deterministic sign);
2. nodes whose largest eigenvalue exceeds the threshold fail: the toughness
   (criterion ``"force"``, the papers') or ``fracture_stress * A_proj(n) / 3``
   (criterion ``"stress"``, docs/method.md §16), in decreasing order of the
   eigenvalue, or of the stress measure for ``"stress"`` (ties: lowest node
   index first; eigenvalues within ``TIE_RTOL`` relative of the
   previous one count as tied, so that rounding does not decide between
   symmetric nodes); the plane goes
   through the node's world position with the eigenvector as normal; at most
   one fracture per node per step, and a node created or touched by an event
   of this step (the failing node, its copy and every node of an element
   split or created) waits for the next force evaluation;
3. each event is one call of :func:`ductile.fracture.remesh.split_node`;
4. after a step with fractures, the *fragment pass*: a touched node whose
   elements fall into several face-connected groups is replicated once per
   group, so pieces touching only at a node or along an edge separate.

Budgets (the thesis' proposal for real-time use, off by default):
``max_events_per_step`` and ``max_elements``; when one binds, the event log
says so. Contact between fragments is out of scope: fragments may
interpenetrate.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..errors import InputError, TopologyError
from .. import element as el
from ..material import Material
from ..mesh import boundary_faces, boundary_faces_and_elements
from ..physics import ElementState, check_finite
from ..params import FractureParams
from .averaging import averaged_stress, averaging_operator, update_rows
from .cohesive import CohesiveInterface, law_from
from .remesh import Event, split_node
from ..state import State
from .fragments import fragments, separate_fragments
from .topology import Topology

__all__ = ["FractureModel", "DEFAULTS", "SIZE_FIELD", "TIE_RTOL", "STRESS_CONSTANT", "event_order", "conserved_quantities"]

#: Element field holding the local initial element size [m]: the smallest rest
#: height of the initial element each element descends from.
SIZE_FIELD = "initial_size"

#: Eigenvalues this close (relative) count as a tie in the order of a step's events: rounding
#: differences of equal values (symmetric nodes, another summation order) are ~1e-15.
TIE_RTOL = 1e-12

#: ``c`` of the stress criterion ``lambda_max(zeta) > c * fracture_stress * A_proj(n)``: the
#: element force on a node is ``sigma_c a / 3`` (Nanson), docs/method.md §16.
STRESS_CONSTANT = 1.0 / 3.0

#: A node that shielding holds (``shielding_radius > 0``, docs/method.md §18.7) fails all the same when its
#: measure exceeds this many times its threshold: twice is beyond the +30-50 % that linear tetrahedra
#: scatter the stress in a gradient field (§16), so it is load the material carries (a bridge between the
#: crack's faces), not scatter.
SHIELD_MARGIN = 2.0

#: Default fracture parameters (scene keys of the ``[fracture]`` table), from
#: :class:`ductile.params.FractureParams` (where their ranges and meaning are).
DEFAULTS: dict[str, Any] = {k: v for k, v in FractureParams().as_dict().items() if k != "enabled"}


def event_order(nodes: np.ndarray, values: np.ndarray, rtol: float = TIE_RTOL) -> np.ndarray:
    """Order of the failing nodes: decreasing eigenvalue, ties in increasing node index.

    After sorting by decreasing value, a value within ``rtol`` (relative) of
    the one before it joins that one's tie group; groups keep their order and
    are sorted by node inside.
    """
    nodes = np.asarray(nodes)
    values = np.asarray(values, dtype=float)
    o = np.lexsort((nodes, -values))
    v = values[o]
    new_group = np.ones(len(v), dtype=bool)
    new_group[1:] = v[1:] < v[:-1] - rtol * np.abs(v[:-1])
    group = np.cumsum(new_group)
    o = o[np.lexsort((nodes[o], group))]
    return nodes[o]


class FractureModel:
    """Detection, remeshing and fragment bookkeeping for one simulation.

    Parameters
    ----------
    state : State
        The simulation state (the model keeps its topology in step with it;
        change the mesh only through the model).
    material : Material
        ``material.toughness`` is the threshold (N) of the force criterion,
        ``material.fracture_stress`` (Pa) that of the stress criterion.
    params : FractureParams or dict
        :class:`ductile.params.FractureParams` or a dict of its fields:
        ``criterion`` (``"force"`` or ``"stress"``), ``snap`` (edge parameter, default 0.1), ``min_quality`` (default
        0.01), ``min_size`` (size bound relative to the local initial element
        size, default 0.1, 0 = off), ``max_events_per_step`` (None = off), ``max_elements``
        (None = off), ``check_topology`` (False; compares the incremental
        topology with a rebuild after every event). ``enabled`` is the
        switch and is ignored here. Bad values raise
        :class:`ductile.errors.ParamError`.

    Attributes
    ----------
    events : list of dict
        Every event so far (the event log).
    last_separation : (n,) array
        Largest separation eigenvalue per node at the last :meth:`step`
        (nodes created during that step get 0: they are evaluated next step).
        For VTU output (``separation_eigenvalue``).
    last_normals : (n, 3) array
        The corresponding unit eigenvectors (world space).
    last_a_proj : (n,) array or None
        Criterion ``"stress"`` only: the projected star area ``A_proj(n)`` per
        node at the last :meth:`step` (docs/method.md §16); None otherwise.
    on_event : list of callables
        Called with each event dict as it happens (Python API hook).
    origin : list of int
        For each node, the node of the initial mesh it was copied from, or,
        for a node created on a cut edge, the first node created at the same
        point of the same origin edge: a node made on edge ``(a, b)`` at
        parameter ``t`` (measured from the end with the lower origin) shares
        its origin with any earlier edge node of the key
        ``(min(origin[a], origin[b]), max(...), t)``, so the two coincident
        edge nodes made when the edges on both sides of a crack are bisected
        are twins (and the faces they bound are recognised as crack faces).
        Keyed by exact parameter, not by rest position: both sides compute
        the parameter from bitwise equal distances (see
        :mod:`ductile.fracture.remesh`), whereas interpolated rest positions may differ
        in the last bit.
    """

    def __init__(self, state: State, material: Material,
                 params: FractureParams | Mapping[str, Any] | None = None) -> None:
        p = params if isinstance(params, FractureParams) else FractureParams.from_mapping(params)
        self.params = p
        self.snap = p.snap
        self.min_quality = p.min_quality
        self.min_size = p.min_size
        if SIZE_FIELD not in state.element_field_names:
            # local initial element size, inherited by every child (element-field rule of State)
            state.set_element_field(SIZE_FIELD, el.min_heights(state.element_points("rest")))
        self.max_events_per_step = p.max_events_per_step
        self.max_elements = p.max_elements
        self.check_topology = p.check_topology
        self.criterion = p.criterion
        self.averaging_radius = p.averaging_radius
        self._averaging: tuple[tuple[int, int, int], Any] | None = None  # (mesh key, operator)
        #: rows of the averaging operator computed so far (full builds and local updates): its cost
        self.averaging_rows = 0
        self.last_a_proj: np.ndarray | None = None
        self.material = material
        self.topology = Topology(state.tets, state.n_nodes)
        self.events: list[dict[str, Any]] = []
        self.on_event: list[Callable[[dict[str, Any]], None]] = []
        self.last_separation = np.zeros(state.n_nodes)
        self.last_normals = np.zeros((state.n_nodes, 3))
        self.origin: list[int] = list(range(state.n_nodes))
        self._edge_origin: dict[tuple[int, int, float], int] = {}
        # support of an edge-node origin: the initial-mesh nodes spanning the smallest initial simplex
        # (edge, face or element) it lies in; initial nodes are their own support
        self._support: dict[int, tuple[int, ...]] = {}
        self._n_initial = int(state.n_nodes)
        surf = np.sort(boundary_faces(state.tets), axis=1).astype(np.int64)
        self._surface_codes = np.unique((surf[:, 0] * self._n_initial + surf[:, 1]) * self._n_initial + surf[:, 2])
        self.kinetic_energy_change = 0.0
        self.last_event: Event | None = None
        self.fragment_history: list[tuple[float, int]] = []
        self.initial_elements = int(state.n_elements)
        self.initial_min_volume = float(np.min(state.vol))
        #: the cohesive crack faces (``cohesive = true``, docs/method.md §18), None otherwise
        self.cohesive: CohesiveInterface | None = CohesiveInterface(law_from(material, p)) if p.cohesive else None
        self._shield: tuple[tuple[int, int], np.ndarray, np.ndarray, Any] | None = None  # key, flank, on a face, tree

    @property
    def needs_split_forces(self) -> bool:
        """Whether :meth:`step` reads the tensile and compressive element forces of the evaluation.

        The separation tensor (the papers' detection and the local stress criterion, docs/method.md
        §5, §16) is built from them; the averaged stress measure (``averaging_radius > 0``, §16.4)
        reads only ``F`` and the stress, so the simulation evaluates without the split then (the
        eigen-decomposition and two force assemblies per element it would cost).
        """
        return not self.averaging_radius > 0

    def _log(self, ev: dict[str, Any]) -> None:
        self.events.append(ev)
        for cb in self.on_event:
            cb(ev)

    def detect(self, state: State, es: ElementState, scatter_op: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Largest separation eigenvalue and unit eigenvector per node.

        ``scatter_op`` is the mesh's element-to-node sum of the simulation's backend
        (:meth:`ductile.backends.Backend.node_sum`: :class:`ductile.element.NodeScatter` or
        :class:`ductile.backends.numba_driver.NodeGather`); its ``separation_eigenpairs`` gives the
        values (built here from the state when None).
        """
        if es.forces_tensile is None or es.forces_compressive is None:
            raise InputError("fracture detection needs physics.evaluate(..., split=True)")
        fp, fm = es.forces_tensile, es.forces_compressive
        big = el.max_abs(fp, fm) if es.split_force_scale is None else es.split_force_scale  # None: a hand-made state
        # zeta is homogeneous of degree one in the forces. Its norms square
        # them, which overflows float64 above ~1e154 N (a huge Young's
        # modulus) and underflows below ~1e-154 N; only then are the forces
        # scaled by a power of two (exact) and zeta scaled back, so ordinary
        # runs stay bit for bit what they were.
        k = 0 if not (0.0 < big < math.inf) or 1e-140 < big < 1e140 else -math.frexp(big)[1]
        if k:
            fp, fm = np.ldexp(fp, k), np.ldexp(fm, k)
        scale = math.ldexp(big, k)  # the scaled forces' largest entry (exact: the factor 2**k is a power of two)
        op = el.NodeScatter(state.tets, state.n_nodes) if scatter_op is None else scatter_op
        vals, vecs = op.separation_eigenpairs(fp, fm, scale=scale)
        if k:
            vals = np.ldexp(vals, -k)
        check_finite("separation eigenvalue", vals, index_name="node")
        self.last_separation = vals
        self.last_normals = vecs
        return vals, vecs

    def detect_averaged(self, state: State, es: ElementState) -> tuple[np.ndarray, np.ndarray]:
        """Largest eigenpair of the nonlocal stress of every node (``averaging_radius > 0``).

        The average of :func:`ductile.fracture.averaging.averaged_stress` over
        the node's connected material within the radius (docs/method.md
        §16.4). The eigenvalue [Pa] is compared with ``fracture_stress`` and
        kept in ``last_separation`` (in place of the separation eigenvalue);
        the eigenvector is the crack normal.
        """
        vals, vecs = el.largest_eigenpairs(averaged_stress(self.averaging(state), es.F, es.stress))
        check_finite("averaged stress eigenvalue", vals, index_name="node")
        self.last_separation = vals
        self.last_normals = vecs
        return vals, vecs

    def averaging(self, state: State) -> Any:
        """The averaging operator of the current mesh (built when missing or stale: another mesh, new events)."""
        key = (state.n_nodes, state.n_elements, len(self.events))
        if self._averaging is None or self._averaging[0] != key:
            self._averaging = (key, averaging_operator(state.rest, state.tets, state.vol, self.averaging_radius))
            self.averaging_rows += state.n_nodes
        return self._averaging[1]

    def _update_averaging(self, state: State, key: tuple[int, int, int], changed: set[int]) -> None:
        """After this step's events: recompute only the operator rows near ``changed`` nodes.

        ``key`` is the mesh's before the events. A split always adds a node, so a mesh of the same size is
        the same mesh (the events split nothing), and every row stays as it was.
        """
        if self._averaging is None or self._averaging[0] != key:
            return  # no operator of the mesh before the events: the next detection builds one
        W = self._averaging[1]
        if (state.n_nodes, state.n_elements) != key[:2]:
            W, k = update_rows(W, state.rest, state.tets, state.vol, self.averaging_radius,
                               np.fromiter(changed, dtype=np.int64, count=len(changed)))
            self.averaging_rows += k
        self._averaging = ((state.n_nodes, state.n_elements, len(self.events)), W)

    def thresholds(self, state: State, normals: np.ndarray) -> float | np.ndarray:
        """The fracture threshold per node [N] for the largest separation eigenvalue.

        Criterion ``"force"``: the toughness (one number). Criterion ``"stress"``:
        ``c * fracture_stress * A_proj(n)`` with ``c = 1/3`` and ``A_proj`` the
        projected area of the node's star on the plane with normal ``n``, in
        world positions (docs/method.md §16); also kept in ``last_a_proj``.
        """
        if self.criterion == "force":
            return self.material.toughness
        a = el.projected_star_areas(state.element_points("x"), state.tets, normals)
        self.last_a_proj = a
        return STRESS_CONSTANT * self.material.fracture_stress * a

    def fracture_node(self, state: State, node: int, normal: np.ndarray, *, step: int = 0, t: float = 0.0,
                      eigenvalue: float = math.nan, pinned: Sequence[int] = ()) -> dict[str, Any]:
        """One fracture event at ``node`` (plane through ``x[node]``), logged; returns its dict.

        ``pinned``: star nodes put on the plane first (:func:`ductile.fracture.remesh.split_node`). The
        full :class:`ductile.fracture.remesh.Event` is kept in ``self.last_event``.
        """
        ev = split_node(state, self.topology, node, normal, self.snap, self.min_quality, self.max_elements,
                        min_size=self.min_size, size_ref=state.element_field(SIZE_FIELD), pinned=pinned)
        d = {"kind": "fracture", "time": float(t), "step": int(step), "eigenvalue": float(eigenvalue),
             **ev.to_dict(), "cap": "max_elements" if ev.status == "refused" else None}
        if ev.status == "split":
            self._extend_edge_origins(ev)
            self.origin.append(self.origin[node])
            self.kinetic_energy_change += ev.kinetic_energy_change
            if self.check_topology:
                self.topology.check_against_rebuild(state.tets, state.n_nodes)
        self.last_event = ev
        self._log(d)
        return d

    def _extend_edge_origins(self, ev: Any) -> None:
        """Append the origins of an event's edge nodes (see the ``origin`` attribute)."""
        o = self.origin
        for q, a, b, s, t in zip(ev.new_nodes.tolist(), ev.edge_a.tolist(), ev.edge_b.tolist(),
                                 ev.edge_s.tolist(), ev.edge_t.tolist()):
            oa, ob = o[a], o[b]
            key = (oa, ob, s) if oa < ob else (ob, oa, t)
            oq = self._edge_origin.setdefault(key, int(q))
            o.append(oq)
            if oq == q:
                self._support[oq] = tuple(sorted(set(self._support_of(oa)) | set(self._support_of(ob))))

    def _support_of(self, o: int) -> tuple[int, ...]:
        return (o,) if o < self._n_initial else self._support[o]

    def step(self, state: State, es: ElementState, step: int, t: float,
             scatter_op: Any = None) -> list[dict[str, Any]]:
        """Detect and process the fractures of one step; return the event dicts.

        ``es`` must come from ``physics.evaluate(..., split=self.needs_split_forces)`` on the
        current state (before any remeshing of this step); ``scatter_op`` as
        in :meth:`detect`.
        """
        if self.averaging_radius > 0:
            vals, vecs = self.detect_averaged(state, es)
            tau: float | np.ndarray = self.material.fracture_stress
            mesh_key = (state.n_nodes, state.n_elements, len(self.events))
        else:
            vals, vecs = self.detect(state, es, scatter_op)
            tau = self.thresholds(state, vecs)
        shield = self.params.shielding_radius > 0
        failing, beyond = self.failing_nodes(state, vals, tau)
        out: list[dict[str, Any]] = []
        if failing.size == 0:
            return out
        # the stress criterion processes the most overstressed node first (measure = vals / (c A_proj))
        key = vals[failing] if self.criterion == "force" else vals[failing] / np.broadcast_to(tau, vals.shape)[failing]
        order = event_order(failing, key)
        touched: set[int] = set()
        candidates: set[int] = set()
        n_events = 0
        for i, node in enumerate(order.tolist()):
            if node in touched:
                continue
            if self.max_events_per_step is not None and n_events >= self.max_events_per_step:
                out.append(self._cap_entry("max_events_per_step", step, t, order[i:].tolist(), touched))
                break
            d = self.fracture_node(state, node, vecs[node], step=step, t=t, eigenvalue=float(vals[node]),
                                   pinned=self.front_pins(node) if shield and node not in beyond else ())
            assert self.last_event is not None  # fracture_node always records its event
            touched.update(self.last_event.touched_nodes)
            touched.add(node)
            candidates.update(self.last_event.fragment_candidates)
            if d["status"] == "split":
                n_events += 1
            out.append(d)
            if d["status"] == "refused":
                # the element budget binds: the other failing nodes of this step wait too
                rest = order[i + 1:].tolist()
                if rest:
                    out.append(self._cap_entry("max_elements", step, t, rest, touched))
                break
        self._pad_fields(state)
        if n_events:
            sep = separate_fragments(state, self.topology, sorted(candidates), self.origin)
            if sep:
                if self.check_topology:
                    self.topology.check_against_rebuild(state.tets, state.n_nodes)
                fd = {"kind": "fragment", "time": float(t), "step": int(step),
                      "nodes": [int(v) for v, _ in sep], "copies": [[int(c) for c in cs] for _, cs in sep],
                      "reason": f"{len(sep)} nodes joined pieces that share no face; replicated once per piece"}
                self._log(fd)
                out.append(fd)
                touched.update(int(u) for v, cs in sep for u in (v, *cs))
            self._pad_fields(state)
        if self.averaging_radius > 0:
            self._update_averaging(state, mesh_key, touched)
        if self.cohesive is not None and n_events:
            self.rebuild_cohesive(state)
        return out

    def failing_nodes(self, state: State, vals: np.ndarray, tau: float | np.ndarray) -> tuple[np.ndarray, set[int]]:
        """The nodes that fail this step, and those of them that shielding held but whose measure passed
        ``SHIELD_MARGIN`` times the threshold (docs/method.md §18.7; empty without shielding).

        A node fails when ``vals > tau``; with ``shielding_radius > 0`` a :meth:`shielded` node only when
        ``vals > SHIELD_MARGIN * tau``. The second set's nodes are cut without front pins.
        """
        failing = np.flatnonzero(vals > tau)
        if self.params.shielding_radius <= 0 or not failing.size:
            return failing, set()
        held = self.shielded(state, failing)
        past = held & (vals[failing] > SHIELD_MARGIN * np.broadcast_to(tau, vals.shape)[failing])
        return failing[~held | past], set(failing[past].tolist())

    def shielded(self, state: State, nodes: np.ndarray) -> np.ndarray:
        """Which ``nodes`` may not fail this step (``shielding_radius > 0``, docs/method.md §18.7): a node on
        a crack face that is not on the crack's front (a node of one side only), and a node off the crack
        within ``shielding_radius`` (rest distance) of a crack-face node."""
        assert self.cohesive is not None
        faces = self.cohesive.faces
        if not len(faces):
            return np.zeros(len(nodes), dtype=bool)
        key = (state.n_nodes, len(faces))
        if self._shield is None or self._shield[0] != key:
            on = np.zeros(state.n_nodes, dtype=bool)
            on[faces.ravel()] = True
            # the front: nodes a face shares with the face its points pair with on the other side
            own, twin = np.repeat(faces, 3, axis=0), self.cohesive.twin
            own, other = own[twin >= 0], faces[twin[twin >= 0]]
            front = np.zeros(state.n_nodes, dtype=bool)
            front[own[(own[:, :, None] == other[:, None, :]).any(axis=2)]] = True
            self._shield = (key, on & ~front, on, cKDTree(state.rest[on]))
        _, flank, on, tree = self._shield
        d, _ = tree.query(state.rest[nodes], distance_upper_bound=self.params.shielding_radius)
        return flank[nodes] | (np.isfinite(d) & ~on[nodes])

    def front_pins(self, node: int) -> list[int]:
        """The other nodes of the cohesive crack faces at ``node`` (as the faces were at the step's start):
        pinned to a front node's plane so the crack continues from its front (docs/method.md §18.7)."""
        assert self.cohesive is not None
        f = self.cohesive.faces
        near = f[(f == node).any(axis=1)]
        return sorted(set(near.ravel().tolist()) - {int(node)})

    def cohesive_bonds(self, state: State) -> np.ndarray:
        """Pairs ``(k, 2)`` of elements that a crack face pair still holds together (docs/method.md §18.8):
        the elements of a cohesive point and of the face its twin point lies on, for every paired
        point short of full separation (``kappa < delta_c``: it still carries traction). Empty without
        cohesive faces."""
        if self.cohesive is None or not self.cohesive.n_points:
            return np.zeros((0, 2), dtype=np.int64)
        ifc = self.cohesive
        tri, owner = self.crack_face_table(state)
        if not np.array_equal(tri, ifc.faces):
            raise TopologyError(f"step {state.step}: the cohesive faces ({len(ifc.faces)}) are not the mesh's "
                               f"crack faces ({len(tri)}); they are rebuilt after every step with events")
        p = np.flatnonzero((ifc.twin >= 0) & (ifc.kappa < ifc.law.delta_c))
        return np.stack([owner[p // 3], owner[ifc.twin[p]]], axis=1)

    def rebuild_cohesive(self, state: State) -> None:
        """Put the cohesive points on the current crack faces, carrying their history (docs/method.md §18.3)."""
        assert self.cohesive is not None
        tri, owner = self.crack_face_table(state)
        self.cohesive.rebuild(state.rest, state.x, tri, state.element_field(SIZE_FIELD)[owner])

    def _cap_entry(self, cap: str, step: int, t: float, waiting: list[int], touched: set[int]) -> dict[str, Any]:
        """Log that a budget binds; ``waiting`` failing nodes are not processed this step."""
        pending = sum(1 for u in waiting if u not in touched)
        limit = self.max_events_per_step if cap == "max_events_per_step" else self.max_elements
        entry = {"kind": "cap", "cap": cap, "time": float(t), "step": int(step), "pending": int(pending),
                 "reason": f"{cap} cap ({limit}) binds: {pending} failing nodes wait for the next step"}
        self._log(entry)
        return entry

    def _pad_fields(self, state: State) -> None:
        """Extend the per-node detection fields to nodes created this step (value 0 until the next evaluation)."""
        k = state.n_nodes - len(self.last_separation)
        if k > 0:
            self.last_separation = np.concatenate([self.last_separation, np.zeros(k)])
            self.last_normals = np.concatenate([self.last_normals, np.zeros((k, 3))])
            if self.last_a_proj is not None:
                self.last_a_proj = np.concatenate([self.last_a_proj, np.zeros(k)])

    def fragments(self, state: State, record: bool = False) -> dict[str, np.ndarray]:
        """Fragment id per element and per-fragment mass, volume, centre of mass, momentum.

        With ``record``, ``(state.t, count)`` is appended to ``fragment_history``
        (the run directory calls this at every frame).
        """
        fr = fragments(state)
        if record:
            self.fragment_history.append((float(state.t), int(fr["count"])))
        return fr

    def crack_faces(self, state: State) -> np.ndarray:
        """Triangles of the current crack surface (both sides): every boundary face off the initial surface.

        A boundary triangle lies on the initial surface exactly when the supports of its three nodes
        (the initial nodes spanning the initial edge, face or element each lies in; copies share
        their origin's) together are the three nodes of an initial boundary face. Purely
        combinatorial, so it also finds the crack faces whose twin on the other side is triangulated
        differently (a later event bisected an edge on one side of an old crack only), which the
        twin test (a boundary face whose three nodes' origins match another boundary face) cannot see.
        """
        return self.crack_face_table(state)[0]

    def crack_face_table(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """The crack faces of :meth:`crack_faces` (outward oriented) and the element each belongs to."""
        o = np.asarray(self.origin, dtype=np.int64)
        table = np.full((max(int(o.max()) + 1, self._n_initial), 4), -1, dtype=np.int64)
        table[:self._n_initial, 0] = np.arange(self._n_initial)
        for k, sup in self._support.items():
            table[k, :len(sup)] = sup
        tri, elem = boundary_faces_and_elements(state.tets)
        if len(tri) == 0:
            return tri, elem
        u = np.sort(table[o[tri]].reshape(len(tri), 12), axis=1)
        first = np.concatenate([np.ones((len(u), 1), bool), u[:, 1:] != u[:, :-1]], axis=1) & (u >= 0)
        three = first.sum(axis=1) == 3
        on_surface = np.zeros(len(tri), bool)
        if three.any():
            v = u[three][first[three]].reshape(-1, 3)
            n0 = self._n_initial
            on_surface[three] = np.isin((v[:, 0] * n0 + v[:, 1]) * n0 + v[:, 2], self._surface_codes)
        return tri[~on_surface], elem[~on_surface]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The model's state as named arrays for a checkpoint (``model:*``, and the cohesive interface's
        ``cohesive:*``); :meth:`load_arrays` reads them back into a model built on the restored state."""
        from ..checkpoint import json_array

        eo, sup = self._edge_origin, self._support
        return {
            "model:origin": np.asarray(self.origin, dtype=np.int64),
            "model:edge_origin_ends": np.array([k[:2] for k in eo], dtype=np.int64).reshape(-1, 2),
            "model:edge_origin_s": np.array([k[2] for k in eo], dtype=float),
            "model:edge_origin_node": np.array(list(eo.values()), dtype=np.int64),
            "model:support_node": np.array(list(sup), dtype=np.int64),
            "model:support_len": np.array([len(v) for v in sup.values()], dtype=np.int64),
            "model:support_ids": np.array([i for v in sup.values() for i in v], dtype=np.int64),
            "model:surface_codes": self._surface_codes,
            "model:scalars": json_array({"n_initial": self._n_initial, "initial_elements": self.initial_elements,
                                         "initial_min_volume": self.initial_min_volume,
                                         "kinetic_energy_change": self.kinetic_energy_change}),
            "model:fragment_history": np.array(self.fragment_history, dtype=float).reshape(-1, 2),
            "model:events": json_array(self.events),
            "model:last_separation": self.last_separation,
            "model:last_normals": self.last_normals,
            **self._averaging_arrays(),
            **(self.cohesive.to_arrays() if self.cohesive is not None else {}),
        }

    def _averaging_arrays(self) -> dict[str, np.ndarray]:
        """The averaging operator as it is (``model:averaging_*``): rows updated after events hold their
        entries in another order than a rebuild, and the order is the summation order of the average,
        so a continued run needs this operator, not a new one, to stay bit for bit the uninterrupted run."""
        if self._averaging is None:
            return {}
        key, W = self._averaging
        return {"model:averaging_key": np.array(key, dtype=np.int64), "model:averaging_indptr": W.indptr,
                "model:averaging_indices": W.indices, "model:averaging_data": W.data,
                "model:averaging_shape": np.array(W.shape, dtype=np.int64)}

    def load_arrays(self, ex: Mapping[str, np.ndarray], rest: np.ndarray) -> None:
        """Take the state :meth:`to_arrays` saved (``rest``: the restored rest positions, for the cohesive
        points)."""
        from ..checkpoint import json_value

        self.origin = ex["model:origin"].tolist()
        ends, s, node = (ex["model:edge_origin_ends"].tolist(), ex["model:edge_origin_s"].tolist(),
                         ex["model:edge_origin_node"].tolist())
        self._edge_origin = {(a, b, t): q for (a, b), t, q in zip(ends, s, node)}
        ids, pos = ex["model:support_ids"].tolist(), 0
        self._support = {}
        for k, n in zip(ex["model:support_node"].tolist(), ex["model:support_len"].tolist()):
            self._support[k] = tuple(ids[pos:pos + n])
            pos += n
        self._surface_codes = ex["model:surface_codes"]
        sc = json_value(ex["model:scalars"])
        self._n_initial, self.initial_elements = int(sc["n_initial"]), int(sc["initial_elements"])
        self.initial_min_volume, self.kinetic_energy_change = (float(sc["initial_min_volume"]),
                                                               float(sc["kinetic_energy_change"]))
        self.fragment_history = [(float(t), int(c)) for t, c in ex["model:fragment_history"].tolist()]
        self.events = json_value(ex["model:events"])
        self.last_separation = np.array(ex["model:last_separation"])
        self.last_normals = np.array(ex["model:last_normals"])
        if "model:averaging_key" in ex:
            W = sp.csr_matrix((np.array(ex["model:averaging_data"]), np.array(ex["model:averaging_indices"]),
                               np.array(ex["model:averaging_indptr"])),
                              shape=tuple(ex["model:averaging_shape"].tolist()))
            self._averaging = (tuple(ex["model:averaging_key"].tolist()), W)
        if self.cohesive is not None:
            self.cohesive.load_arrays(ex, rest)

    def write_event_log(self, path: str | os.PathLike) -> Path:
        """Write the event log as JSON lines (one event per line)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", encoding="utf-8") as fh:
            for ev in self.events:
                fh.write(json.dumps(ev, sort_keys=True) + "\n")
        return path


def conserved_quantities(state: State, material: Material) -> dict[str, Any]:
    """Quantities a fracture event must not change (docs/method.md §7.13), plus kinetic energy.

    ``volume`` (rest), ``mass`` (lumped), ``momentum``, ``center_of_mass``,
    ``elastic_energy`` (with the stored plastic strain) and
    ``kinetic_energy`` (lumped; changes slightly on a split).
    """
    from ..physics import evaluate

    es = evaluate(state.B, state.vol, state.element_points("x"), None, material,
                  plastic_strain=state.plastic_strain, viscosity=False, plasticity=False)
    W = el.elastic_energy(es.elastic_strain, state.vol, material.lam, material.mu)
    return {"volume": float(np.sum(state.vol)), "mass": float(np.sum(state.mass)),
            "momentum": state.momentum(), "center_of_mass": state.center_of_mass(),
            "elastic_energy": float(np.sum(W)), "kinetic_energy": state.kinetic_energy()}

