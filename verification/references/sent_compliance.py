"""Geometry factor of a single-edge-notched plate from its elastic compliance, with scikit-fem and gmsh only.

The independent side of the LEFM estimate of the notched-plate benchmark
(:mod:`verification.studies.notched_plate`): handbooks give ``f(a/W)`` of
``K_I = sigma sqrt(pi a) f`` for a strip in remote tension with ends free to
rotate (Tada's formula); the study's plate is short (grips 0.24 m apart,
W = 0.1 m) and its grips are clamped. Here ``f`` is computed for either end
condition in 2D plane stress (linear elasticity, P2 triangles, a gmsh mesh
graded to 0.2 mm at the slot root) from Irwin-Kies: the energy release rate
``G = P^2 / (2 B) dC/da`` (``C`` the compliance, central difference over
``a +- da``) and ``K_I = sqrt(E G)``. Imports numpy, scipy, gmsh and
scikit-fem, nothing of ductile.

End conditions: ``"clamped"``, the grips' faces held, one displaced by
``delta`` along x (``C = delta / P``, ``P = 2 U / delta``); ``"traction"``,
uniform tension on both ends, rigid motion removed by three point constraints
that carry no load (``C = 2 U / P^2``), the handbook's configuration once
the strip is long.
"""

from __future__ import annotations

import math

import numpy as np
from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, FacetBasis, LinearForm, MeshTri, asm, condense, solve
from skfem.helpers import ddot, sym_grad, trace

__all__ = ["compliance", "geometry_factor"]


def _mesh(length: float, width: float, a: float, slot: float, h: float, h_root: float) -> MeshTri:
    """gmsh triangles of the plate ``[0, length] x [0, width]`` minus the slot (root at y = width - a)."""
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        occ = gmsh.model.occ
        plate = occ.addRectangle(0, 0, 0, length, width)
        cut = occ.addRectangle(length / 2 - slot / 2, width - a, 0, slot, a + 0.01)
        occ.cut([(2, plate)], [(2, cut)])
        occ.synchronize()
        root = gmsh.model.occ.addPoint(length / 2, width - a, 0)
        occ.synchronize()
        f = gmsh.model.mesh.field
        f.add("Distance", 1)
        f.setNumbers(1, "PointsList", [root])
        f.add("Threshold", 2)
        f.setNumber(2, "InField", 1)
        for k, v in (("SizeMin", h_root), ("SizeMax", h), ("DistMin", 2 * slot), ("DistMax", 0.4 * width)):
            f.setNumber(2, k, v)
        f.setAsBackgroundMesh(2)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        _, el = gmsh.model.mesh.getElementsByType(2)
    finally:
        gmsh.finalize()
    lookup = np.full(int(tags.max()) + 1, -1)
    lookup[tags.astype(int)] = np.arange(len(tags))
    tri = lookup[np.asarray(el, dtype=int).reshape(-1, 3)]
    used = np.unique(tri)
    remap = np.full(len(tags), -1)
    remap[used] = np.arange(len(used))
    p = np.asarray(xyz).reshape(-1, 3)[used, :2]
    return MeshTri(p.T.copy(), remap[tri].T.copy())


def compliance(a: float, ends: str, length: float = 0.24, width: float = 0.1, thickness: float = 0.04,
               slot: float = 0.002, young: float = 5e6, poisson: float = 0.3, h: float = 0.004,
               h_root: float = 2e-4) -> float:
    """Compliance [m/N] of the plate in plane stress with the end condition ``ends`` (module docstring)."""
    mesh = _mesh(length, width, a, slot, h, h_root)
    lam = young * poisson / (1 - poisson**2)  # plane stress: lam* = 2 lam mu / (lam + 2 mu)
    mu = young / (2 * (1 + poisson))
    basis = Basis(mesh, ElementVector(ElementTriP2()))

    @BilinearForm
    def stiffness(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return thickness * (lam * trace(eu) * trace(ev) + 2 * mu * ddot(eu, ev))

    K = asm(stiffness, basis)
    tol = 1e-9
    left = basis.get_dofs(lambda x: x[0] < tol)
    right = basis.get_dofs(lambda x: x[0] > length - tol)
    if ends == "clamped":
        delta = 1e-4
        u = basis.zeros()
        u[right.nodal["u^1"]] = delta
        u[right.facet["u^1"]] = delta
        D = np.concatenate([left.all(), right.all()])
        u = solve(*condense(K, np.zeros_like(u), x=u, D=D))
        return delta / (u @ (K @ u) / delta)
    if ends != "traction":
        raise ValueError(f"ends must be 'clamped' or 'traction', got {ends!r}")
    sigma = 1e3
    fb = FacetBasis(mesh, basis.elem, facets=mesh.facets_satisfying(lambda x: (x[0] < tol) | (x[0] > length - tol)))

    @LinearForm
    def tension(v, w):
        return thickness * sigma * np.sign(w.x[0] - length / 2) * v[0]

    f = asm(tension, fb)
    corner = basis.get_dofs(lambda x: (x[0] < tol) & (x[1] < tol))  # (0, 0): both components
    other = basis.get_dofs(lambda x: (x[0] > length - tol) & (x[1] < tol))  # (L, 0): y only
    D = np.concatenate([corner.nodal["u^1"], corner.nodal["u^2"], other.nodal["u^2"]])
    u = solve(*condense(K, f, D=D))
    P = sigma * width * thickness
    return float(u @ f) / P**2


def geometry_factor(a: float = 0.05, ends: str = "clamped", da: float = 1e-3, **kw) -> dict[str, float]:
    """``f = K_I / (sigma sqrt(pi a))`` with ``sigma = P / (B W)``, from ``G = P^2 / (2 B) dC/da``, plane stress.

    Returns ``f`` and the compliances at ``a - da, a, a + da`` [m/N].
    """
    c = [compliance(a + s * da, ends, **kw) for s in (-1, 0, 1)]
    dcda = (c[2] - c[0]) / (2 * da)
    B, W, E = kw.get("thickness", 0.04), kw.get("width", 0.1), kw.get("young", 5e6)
    # per unit load: G = dC/da / (2 B), K = sqrt(E G), sigma = 1 / (B W)
    k = math.sqrt(E * dcda / (2 * B))
    return {"f": k * B * W / math.sqrt(math.pi * a), "C_minus": c[0], "C": c[1], "C_plus": c[2]}
