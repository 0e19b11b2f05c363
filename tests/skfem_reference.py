"""Reference St. Venant-Kirchhoff residual assembled with scikit-fem ONLY.

This module must stay independent of the code under test: it imports numpy
and scikit-fem and nothing of ``ductile`` (a test checks this by parsing the
imports). It assembles, with vector P1 on ``MeshTet``,

    r_e(v) = integral over the rest body of (F S) : grad(v)  dX

with ``F = I + grad(u)``, ``u = x - X`` the displacement field,
``E = (F^T F - I)/2`` the Green strain and ``S = lam tr(E) I + 2 mu E`` the
second Piola-Kirchhoff stress of St. Venant-Kirchhoff, and the viscous part

    r_v(v) = integral of (F S_v) : grad(v)  dX,
    S_v = phi tr(Edot) I + 2 psi Edot,  Edot = (F^T Fdot + Fdot^T F)/2,
    Fdot = grad(w), w the velocity field.

The assembled vector is the internal force with the sign of a residual: it
equals minus the nodal forces the elements exert on the nodes.
"""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementTetP1, ElementVector, LinearForm, MeshTet, asm
from skfem.helpers import ddot, grad, identity, mul, trace, transpose


def _nodal(basis: Basis, values: np.ndarray) -> np.ndarray:
    """Global DOF vector of a nodal (n, 3) field (DOFs interleaved: use nodal_dofs)."""
    dofs = np.zeros(basis.N)
    dofs[basis.nodal_dofs] = np.asarray(values, dtype=np.float64).T
    return dofs


def svk_residual(points: np.ndarray, tets: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                 lam: float, mu: float, phi: float, psi: float) -> tuple[np.ndarray, np.ndarray]:
    """Assemble the elastic and the viscous residual; return them as (n, 3) nodal arrays.

    Parameters
    ----------
    points : (n, 3) rest coordinates; tets : (m, 4) connectivity.
    positions, velocities : (n, 3) world positions and velocities.
    lam, mu : Lame constants of S = lam tr(E) I + 2 mu E.
    phi, psi : viscous constants of S_v = phi tr(Edot) I + 2 psi Edot.
    """
    mesh = MeshTet(np.ascontiguousarray(np.asarray(points, dtype=np.float64).T),
                   np.ascontiguousarray(np.asarray(tets).T))
    basis = Basis(mesh, ElementVector(ElementTetP1()), intorder=1)
    u = basis.interpolate(_nodal(basis, np.asarray(positions) - np.asarray(points)))
    w = basis.interpolate(_nodal(basis, velocities))

    @LinearForm
    def elastic(v, p):
        F = identity(grad(p["u"])) + grad(p["u"])
        E = 0.5 * (mul(transpose(F), F) - identity(F))
        S = lam * trace(E) * identity(E) + 2.0 * mu * E
        return ddot(mul(F, S), grad(v))

    @LinearForm
    def viscous(v, p):
        F = identity(grad(p["u"])) + grad(p["u"])
        Fdot = grad(p["w"])
        Ed = 0.5 * (mul(transpose(F), Fdot) + mul(transpose(Fdot), F))
        Sv = phi * trace(Ed) * identity(Ed) + 2.0 * psi * Ed
        return ddot(mul(F, Sv), grad(v))

    re = asm(elastic, basis, u=u, w=w)
    rv = asm(viscous, basis, u=u, w=w)
    return re[basis.nodal_dofs].T.copy(), rv[basis.nodal_dofs].T.copy()
