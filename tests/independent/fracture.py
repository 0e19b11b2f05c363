"""The fracture oracle from docs/oracle-fracture.md: one event, steps 0-8 of "The event"."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

PLANE_RTOL = 1e-12
#: |quality| at or below this is degenerate (docs/oracle-fracture.md step 4: sqrt(2) * 128 * 2^-53)
DEGENERATE_QUALITY = math.sqrt(2.0) * 128.0 * 2.0 ** -53
#: local faces, face k opposite local node k, outward for a positively oriented element
FACES = [(1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)]
PAIRS = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]


def det4(p: list[np.ndarray]) -> float:
    return float(np.linalg.det(np.column_stack([p[1] - p[0], p[2] - p[0], p[3] - p[0]])))


def quality(p: list[np.ndarray]) -> float:
    vol = det4(p) / 6.0
    lmax = max(float(np.linalg.norm(p[j] - p[i])) for i, j in PAIRS)
    return vol / lmax ** 3 * 6.0 * math.sqrt(2.0)


class Event:
    def __init__(self, doc: dict[str, Any]) -> None:
        self.rest = [np.array(p, float) for p in doc["points"]]
        self.x = [np.array(p, float) for p in doc.get("positions", doc["points"])]
        self.v = [np.array(p, float) for p in doc["velocities"]] if "velocities" in doc else \
            [np.zeros(3) for _ in self.rest]
        self.tets = []
        for t in doc["tets"]:                          # step 0: orientation
            t = [int(i) for i in t]
            if det4([self.rest[i] for i in t]) < 0:
                t[2], t[3] = t[3], t[2]
            self.tets.append(t)
        self.node = int(doc["node"])
        nrm = np.array(doc["normal"], float)
        nrm = nrm / np.abs(nrm).max()
        self.nrm = nrm / np.linalg.norm(nrm)
        self.snap = float(doc.get("snap", 0.1))
        self.min_quality = float(doc.get("min_quality", 0.0))
        self.density = float(doc.get("density", 1.0))
        self.n0, self.m0 = len(self.rest), len(self.tets)

    def signs(self) -> None:
        """Steps 1-2: distances, signs, candidate edges."""
        star = [e for e, t in enumerate(self.tets) if self.node in t]
        self.star = star
        pn = self.x[self.node]
        self.d = {self.node: 0.0}
        for e in star:
            for j in self.tets[e]:
                if j != self.node:
                    dx = self.x[j] - pn
                    self.d[j] = dx[0] * self.nrm[0] + dx[1] * self.nrm[1] + dx[2] * self.nrm[2]
        box = np.array([self.x[j] for e in star for j in self.tets[e]])
        tol = PLANE_RTOL * float((box.max(axis=0) - box.min(axis=0)).max())
        self.sign = {j: (0 if abs(dj) <= tol else (1 if dj > 0 else -1)) for j, dj in self.d.items()}
        edges = set()
        for e in star:
            o = [j for j in self.tets[e] if j != self.node]
            for i in range(3):
                for k in range(i + 1, 3):
                    edges.add((min(o[i], o[k]), max(o[i], o[k])))

        def order(ab: tuple[int, int]) -> tuple:
            ka, kb = (self.key(j) for j in ab)
            return (min(ka, kb), max(ka, kb), ab)
        self.edges = sorted(edges, key=order)

    def key(self, j: int) -> tuple:
        """A node's geometric key: rest then world coordinates (compared lexicographically)."""
        return tuple(self.rest[j].tolist()) + tuple(self.x[j].tolist())

    def cuts(self) -> list[tuple[int, int, float]]:
        return [(a, b, self.d[a] / (self.d[a] - self.d[b])) for a, b in self.edges
                if self.sign[a] * self.sign[b] < 0]

    def bisect(self, cuts: list[tuple[int, int, float]]) -> tuple[dict[int, list[int]], dict[int, int], dict[int, int]]:
        """Step 5 on a copy: new connectivity, parents, and the last cut that touched each element."""
        tets = {e: list(t) for e, t in enumerate(self.tets)}
        parent = {e: e for e in tets}
        last: dict[int, int] = {}
        for ci, (a, b, _) in enumerate(cuts):
            q = self.n0 + ci
            for e in sorted(e for e, t in tets.items() if a in t and b in t):
                t = tets[e]
                t2 = list(t)
                t2[t.index(a)] = q
                t[t.index(b)] = q
                f = max(tets) + 1
                tets[f] = t2
                parent[f] = parent[e]
                last[e] = last[f] = ci
        return tets, parent, last

    def coords(self, cuts: list[tuple[int, int, float]], table: list[np.ndarray]) -> list[np.ndarray]:
        return list(table) + [(1 - s) * table[a] + s * table[b] for a, b, s in cuts]

    def plan(self) -> tuple[list, dict, dict]:
        """Steps 3-4: snapping, then the quality and positivity loop."""
        for a, b, s in self.cuts():                      # one pass over the original cuts
            if s < self.snap:
                self.sign[a] = 0
            elif s > 1 - self.snap:
                self.sign[b] = 0
        while True:
            cuts = self.cuts()
            tets, parent, last = self.bisect(cuts)
            R, X = self.coords(cuts, self.rest), self.coords(cuts, self.x)
            bad = set()
            for e in sorted(last):
                q = quality([R[j] for j in tets[e]])
                qw = quality([X[j] for j in tets[e]])
                vw = det4([X[j] for j in tets[e]])
                vp = det4([self.x[j] for j in self.tets[parent[e]]])
                if not (q >= self.min_quality and q > 0 and np.sign(vw) == np.sign(vp) and vw != 0
                        and abs(q) > DEGENERATE_QUALITY and abs(qw) > DEGENERATE_QUALITY):
                    bad.add(last[e])
            if not bad:
                return cuts, tets, parent
            for ci in sorted(bad):
                a, b, _ = cuts[ci]
                # near end: measured from the end with the smaller rest-then-world key, at most 1/2
                p, q = (a, b) if self.key(a) <= self.key(b) else (b, a)
                self.sign[p if self.d[p] / (self.d[p] - self.d[q]) <= 0.5 else q] = 0

    def sides(self, tets: dict[int, list[int]]) -> dict[int, int]:
        """Step 6: the side of every element at the failing node."""
        side = {}
        for e, t in tets.items():
            if self.node not in t:
                continue
            sg = {self.sign.get(j, 0) for j in t if j != self.node}
            if 1 in sg:
                side[e] = 1
            elif -1 in sg:
                side[e] = -1
            else:
                side[e] = -1 if sum(self.d.get(j, 0.0) for j in t if j != self.node) < 0 else 1
        return side

    def replicate(self, tets: dict[int, list[int]], side: dict[int, int], copy: int) -> list[list[int]]:
        """Steps 7-8: negative elements take the copy; the crack faces, positive face first."""
        pos_faces = {}
        for e in sorted(side):
            if side[e] > 0:
                for f in FACES:
                    tri = [tets[e][i] for i in f]
                    if self.node in tri:
                        pos_faces[tuple(sorted(tri))] = tri
        crack = []
        for e in sorted(side):
            if side[e] < 0:
                t = tets[e]
                t[t.index(self.node)] = copy
                for f in FACES:
                    tri = [t[i] for i in f]
                    k = tuple(sorted(self.node if j == copy else j for j in tri))
                    if copy in tri and k in pos_faces:
                        crack += [pos_faces[k], tri]
        return crack

    def run(self) -> dict[str, Any]:
        self.signs()
        cuts, tets, parent = self.plan()
        side = self.sides(tets)
        split = 1 in side.values() and -1 in side.values()
        if not split:
            cuts, tets, parent = [], {e: list(t) for e, t in enumerate(self.tets)}, {e: e for e in range(self.m0)}
        R, X, V = (self.coords(cuts, tab) for tab in (self.rest, self.x, self.v))
        copy = None
        crack: list[list[int]] = []
        if split:
            copy = len(R)
            R.append(R[self.node])
            X.append(X[self.node])
            V.append(V[self.node])
            crack = self.replicate(tets, side, copy)
        order = sorted(tets)
        T = [tets[e] for e in order]
        esides = [1 if self.node in t else (-1 if copy is not None and copy in t else 0) for t in T]
        return {
            "points": [p.tolist() for p in R], "positions": [p.tolist() for p in X],
            "velocities": [p.tolist() for p in V], "tets": T,
            "node_origin": list(range(self.n0)) + ([-1] * len(cuts) + [self.node] if split else []),
            "crack_faces": crack, "status": "split" if split else "unchanged", "reason": "",
            "node": self.node, "copy": copy,
            "edge_nodes": [{"node": self.n0 + i, "edge": [a, b], "parameter": s} for i, (a, b, s) in enumerate(cuts)],
            "element_parent": [parent[e] for e in order], "element_side": esides,
            "invariants": self.invariants(R, T, esides, crack, copy),
        }

    def invariants(self, R: list[np.ndarray], T: list[list[int]], esides: list[int], crack: list[list[int]],
                   copy: int | None) -> dict[str, Any]:
        vol = [abs(det4([R[j] for j in t])) / 6.0 for t in T]
        mass = np.zeros(len(R))
        for t, w in zip(T, vol):
            for j in t:
                mass[j] += self.density * w / 4.0
        area = sum(0.5 * float(np.linalg.norm(np.cross(R[c[1]] - R[c[0]], R[c[2]] - R[c[0]]))) for c in crack)
        return {"crack_triangles": [[R[j].tolist() for j in c] for c in crack], "crack_area": area / 2.0,
                "volume": {"positive": sum(w for w, s in zip(vol, esides) if s > 0),
                           "negative": sum(w for w, s in zip(vol, esides) if s < 0), "total": sum(vol)},
                "mass": {"positive": float(mass[self.node]),
                         "negative": float(mass[copy]) if copy is not None else 0.0, "total": float(mass.sum())}}


def fracture_oracle(doc: dict[str, Any]) -> dict[str, Any]:
    """Output document of ``ductile oracle fracture`` for ``doc``."""
    return Event(doc).run()
