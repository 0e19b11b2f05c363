"""Penalty contact of the body's boundary nodes with rigid obstacles.

Obstacles: a half-space (:class:`HalfSpace`, a ground plane) and a rigid
sphere moving on a prescribed path (:class:`Sphere`, an impactor). A boundary node that penetrates an obstacle
by depth ``d > 0`` feels the normal force

    f_n = A_i (k d + c d_dot)        (k [Pa/m], c [Pa s/m])

along the obstacle's outward normal, with ``d_dot`` the penetration rate
relative to the obstacle. ``A_i`` is the node's share of the boundary area
*facing* the obstacle: with ``a_i`` the sum over the boundary triangles at
the node of a third of their outward area vector (current configuration),
``A_i = max(0, -a_i . n)``. A node on the bottom edge of a block resting on
the ground so counts its bottom faces only, not the vertical side faces.
This is the linear spring-dashpot (Kelvin-Voigt)
contact law: the dashpot acts for as long as the node penetrates, also while
it leaves (no clamping of f_n at zero), which is the model whose
coefficient of restitution is ``e = exp(-pi zeta / sqrt(1 - zeta^2))`` with
``zeta = c / (2 sqrt(k m'))`` for a rigid body of mass per contact area
``m'``. Coulomb friction opposes the tangential relative velocity with
magnitude ``min(mu max(f_n, 0), m_i |v_t| / dt)``: the cap is the force that
would stop the slip within one step (regularised stick).

:func:`contact_forces` also returns the total force each obstacle puts on
the body; the integrator sums ``force * dt`` into the obstacle's
``impulse`` (the impulse delivered to the body).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .errors import LoadError
from . import element as el
from .params import ContactParams

__all__ = ["HalfSpace", "Sphere", "area_vectors", "contact_forces", "contact_time_step"]


def _vec(value, what: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise LoadError(f"{what} must be three finite numbers, got {value!r}")
    return a


def _check_law(stiffness: float, damping: float, friction: float) -> None:
    # the ranges of ContactParams (a scene's [[obstacle]] keys); ParamError names the key
    ContactParams(stiffness=stiffness, damping=damping, friction=friction)


@dataclass
class HalfSpace:
    """The rigid, fixed half-space ``(x - point) . normal < 0``.

    Parameters
    ----------
    point, normal : 3-vectors
        A point on the surface and the outward normal (into the free space).
    stiffness : float
        Penalty stiffness ``k`` per reference area [Pa/m].
    damping : float
        Dashpot ``c`` per reference area [Pa s/m].
    friction : float
        Coulomb coefficient ``mu``.
    """

    point: Sequence[float] = (0.0, 0.0, 0.0)
    normal: Sequence[float] = (0.0, 0.0, 1.0)
    stiffness: float = ContactParams.stiffness
    damping: float = ContactParams.damping
    friction: float = ContactParams.friction
    name: str = "ground"
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self._p = _vec(self.point, "plane point")
        n = _vec(self.normal, "plane normal")
        if not np.linalg.norm(n) > 0:
            raise LoadError("plane normal must be non-zero")
        self._n = n / np.linalg.norm(n)
        _check_law(self.stiffness, self.damping, self.friction)

    def probe(self, x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Penetration depth ``(n,)``, outward normals ``(n, 3)`` and obstacle velocity ``(n, 3)``."""
        d = -(x - self._p) @ self._n
        return d, np.broadcast_to(self._n, x.shape), np.zeros_like(x)

    def describe(self, t: float) -> dict:
        """JSON-ready description."""
        return {"type": "plane", "name": self.name, "point": self._p.tolist(), "normal": self._n.tolist(),
                "stiffness": self.stiffness, "damping": self.damping, "friction": self.friction}


@dataclass
class Sphere:
    """A rigid sphere whose centre moves on a prescribed path.

    The path is ``center + velocity t`` (default), or piecewise linear
    through ``path = [[t0, x, y, z], [t1, ...], ...]`` (held at the ends), or
    ``center_function(t)`` (Python API; its velocity by central difference
    unless ``velocity_function`` is given).
    """

    radius: float = 0.05
    center: Sequence[float] = (0.0, 0.0, 0.0)
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    path: Sequence[Sequence[float]] | None = None
    stiffness: float = ContactParams.stiffness
    damping: float = ContactParams.damping
    friction: float = ContactParams.friction
    name: str = "sphere"
    center_function: Callable[[float], np.ndarray] | None = None
    velocity_function: Callable[[float], np.ndarray] | None = None
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise LoadError(f"sphere radius must be > 0, got {self.radius}")
        self._c0 = _vec(self.center, "sphere center")
        self._v0 = _vec(self.velocity, "sphere velocity")
        if self.path is not None:
            p = np.asarray(self.path, dtype=float)
            if p.ndim != 2 or p.shape[1] != 4 or len(p) < 2 or not np.all(np.diff(p[:, 0]) > 0):
                raise LoadError("sphere path must be rows [t, x, y, z] with increasing t (at least two)")
            self._path = p
        _check_law(self.stiffness, self.damping, self.friction)

    def position(self, t: float) -> np.ndarray:
        """Centre at time ``t``."""
        if self.center_function is not None:
            return _vec(self.center_function(t), "sphere center function value")
        if self.path is not None:
            p = self._path
            return np.array([np.interp(t, p[:, 0], p[:, k]) for k in (1, 2, 3)])
        return self._c0 + self._v0 * t

    def speed(self, t: float) -> np.ndarray:
        """Centre velocity at time ``t``."""
        if self.velocity_function is not None:
            return _vec(self.velocity_function(t), "sphere velocity function value")
        if self.center_function is not None:
            h = 1e-7 * max(1.0, abs(t))
            return (self.position(t + h) - self.position(t - h)) / (2 * h)
        if self.path is not None:
            p = self._path
            k = np.searchsorted(p[:, 0], t, side="right") - 1
            if k < 0 or k >= len(p) - 1:
                return np.zeros(3)
            return (p[k + 1, 1:] - p[k, 1:]) / (p[k + 1, 0] - p[k, 0])
        return self._v0

    def probe(self, x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Penetration depth ``(n,)``, outward normals ``(n, 3)`` and obstacle velocity ``(n, 3)``."""
        c = self.position(t)
        r = x - c
        dist = np.linalg.norm(r, axis=1)
        safe = np.where(dist > 0, dist, 1.0)
        n = r / safe[:, None]
        n[dist == 0] = (0.0, 0.0, 1.0)
        return self.radius - dist, n, np.broadcast_to(self.speed(t), x.shape)

    def describe(self, t: float) -> dict:
        """JSON-ready description (centre at time ``t``)."""
        return {"type": "sphere", "name": self.name, "radius": self.radius,
                "center": self.position(t).tolist(), "stiffness": self.stiffness,
                "damping": self.damping, "friction": self.friction}


Obstacle = HalfSpace | Sphere


def area_vectors(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-node outward area vectors ``(n, 3)``: a third of each boundary triangle's ``A n``."""
    a = el.triangle_area_vectors(x[faces]) / 3.0
    idx = faces.ravel()
    n = len(x)
    return np.stack([np.bincount(idx, weights=np.repeat(a[:, j], 3), minlength=n) for j in range(3)], axis=1)


def contact_forces(obstacles: Sequence[Obstacle], x: np.ndarray, v: np.ndarray, area: np.ndarray,
                   mass: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, list[np.ndarray], float]:
    """Penalty forces of all obstacles on the nodes.

    Parameters
    ----------
    obstacles : sequence of HalfSpace or Sphere
    x, v : (n, 3) arrays
        Node positions and velocities.
    area : (n, 3) array
        Outward boundary area vector per node (:func:`area_vectors`; zero
        for interior nodes).
    mass : (n,) array
        Lumped masses (for the friction stick cap).
    t, dt : float
        Time and step (the step sets the stick cap).

    Returns
    -------
    forces : (n, 3) array
    per_obstacle : list of (3,) arrays
        Total force of each obstacle on the body.
    max_depth : float
        Largest penetration depth (0 when nothing touches).
    """
    f = np.zeros_like(x)
    per = []
    max_depth = 0.0
    on = np.flatnonzero(np.any(area != 0, axis=1))
    xs, vs = x[on], v[on]
    for ob in obstacles:
        d, n, vo = ob.probe(xs, t)
        hit = d > 0
        if not hit.any():
            per.append(np.zeros(3))
            continue
        idx = on[hit]
        d, n, vrel = d[hit], n[hit], vs[hit] - vo[hit]
        max_depth = max(max_depth, float(d.max()))
        a = np.maximum(0.0, -np.einsum("ij,ij->i", area[idx], n))
        vn = np.einsum("ij,ij->i", vrel, n)
        fn = a * (ob.stiffness * d - ob.damping * vn)  # d_dot = -vn
        fi = fn[:, None] * n
        if ob.friction > 0:
            vt = vrel - vn[:, None] * n
            s = np.linalg.norm(vt, axis=1)
            cap = mass[idx] * s / dt
            mag = np.minimum(ob.friction * np.maximum(fn, 0.0), cap)
            safe = np.where(s > 0, s, 1.0)
            fi = fi - (mag / safe)[:, None] * vt
        np.add.at(f, idx, fi)
        per.append(fi.sum(axis=0))
    return f, per, max_depth


def contact_time_step(obstacles: Sequence[Obstacle], area: np.ndarray, mass: np.ndarray) -> float:
    """Stable step of the stiffest penalty spring-dashpot on a single node.

    Per node ``omega = sqrt(k A / m)`` and ``zeta = c A / (2 sqrt(k A m))``;
    the explicit limit of a damped oscillator is
    ``2 / omega (sqrt(1 + zeta^2) - zeta)``. Returns ``inf`` without
    obstacles. The caller applies the safety factor.
    """
    area = np.linalg.norm(area, axis=1) if np.ndim(area) == 2 else np.asarray(area)
    on = area > 0
    if not obstacles or not on.any():
        return np.inf
    a, m = area[on], mass[on]
    best = np.inf
    for ob in obstacles:
        k = ob.stiffness * a
        c = ob.damping * a
        w = np.sqrt(k / m)
        z = c / (2 * np.sqrt(k * m))
        best = min(best, float(np.min(2.0 / w * (np.sqrt(1 + z**2) - z))))
    return best
