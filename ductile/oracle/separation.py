"""The separation oracle: per-node separation tensors of a mesh, JSON in, JSON out.

``ductile oracle separation [FILE|-]`` calls :func:`separation_oracle`. For a
mesh with world positions, velocities, a material and (optionally) a plastic
strain per element, it evaluates every element as the element oracle does
(viscosity, plastic update and the tensile/compressive split on), scatters the
tensile and compressive element forces to the nodes and reports, per node, the
separation tensor, its eigenvalues, the eigenvector of the largest one by the
sign rule, and whether that direction is determined. The contract is in
``docs/oracle-separation.md`` and the schemas
``ductile/schemas/separation_oracle_input.json`` / ``..._output.json``.

Each output field is computed by one small function (``_separation``,
``_eigenvalues``, ``_eigenvector``, ``_determined``) from the same
:class:`_Mesh`, so that a further per-node field is one more function.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._json import _shape_of, check_keys, index_matrix, matrix, point_rows, require, type_name
from ._schema import load_schema, validate

__all__ = ["separation_oracle", "ZERO_FORCE_RTOL", "GAP_RTOL", "GAP_FLOOR_RTOL"]

#: ``m(a) = 0`` when ``|a|`` is at most this fraction of the largest element-force
#: component of the mesh (``ductile.element.separation_tensors``): forces that are
#: rounding noise have no direction.
ZERO_FORCE_RTOL = 1e-14
#: The largest eigenvector is reported as determined only when the two largest
#: eigenvalues differ by more than this fraction of the node's largest ``|eigenvalue|`` ...
GAP_RTOL = 1e-6
#: ... and by more than this fraction of the mesh's force scale (:func:`force_scale`): a
#: node whose tensor is rounding noise (rigid motion) has no direction. 1e-8 lies above the
#: absolute floor of the separation field (about 1e-9 of the force scale, docs/oracle-tolerance.md)
#: and far below the tensor of any strain a simulation resolves.
GAP_FLOOR_RTOL = 1e-8


@dataclass
class _Mesh:
    """Parsed input and the per-node quantities every output field is computed from."""

    n: int
    zeta: np.ndarray          # (n, 3, 3) separation tensors
    values: np.ndarray        # (n, 3) eigenvalues, ascending
    vectors: np.ndarray       # (n, 3, 3) eigenvectors, columns, same order
    scale: float              # force scale of the mesh (force_scale)
    criterion: str = "force"  # "stress" adds a_proj and stress_measure (docs/method.md §16)
    x: np.ndarray | None = None     # world positions per node
    tets: np.ndarray | None = None
    averaged: np.ndarray | None = None  # (n, 3, 3) averaged Cauchy stress (averaging_radius > 0 only)


def _plastic(data: Mapping[str, Any], m: int) -> np.ndarray | None:
    p = data.get("plastic_strain")
    if "plastic_strain" not in data:
        return None
    if not isinstance(p, list) or len(p) != m:
        raise OracleInputError(f"plastic_strain: expected one 3x3 matrix per element ({m}), got {_shape_of(p)}")
    from .element import SYMMETRY_RTOL

    out = np.empty((m, 3, 3))
    for e, pe in enumerate(p):
        out[e] = matrix(pe, 3, 3, f"plastic_strain[{e}]")
        if np.abs(out[e] - out[e].T).max() > SYMMETRY_RTOL * max(1.0, np.abs(out[e]).max()):
            raise OracleInputError(f"plastic_strain[{e}]: must be symmetric")
    return out


def _parse(data: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Shared shape and range checks first (their messages), then the schema (nothing else slips through)."""
    from ..material import Material

    if not isinstance(data, Mapping):
        raise OracleInputError(f"input: expected a JSON object, got {type_name(data)}")
    schema = load_schema("separation_oracle_input")
    check_keys(data, schema["properties"], "input")
    for key in schema["required"]:
        require(data, key, "input")
    pts = point_rows(data, "points")
    n = len(pts)
    x = point_rows(data, "positions", n) if "positions" in data else pts.copy()
    v = point_rows(data, "velocities", n) if "velocities" in data else np.zeros_like(pts)
    tets = index_matrix(data["tets"], 4, n, "tets")
    try:
        material = Material.from_json(data["material"])
    except OracleInputError:
        raise
    except (ValueError, TypeError) as e:
        raise OracleInputError(str(e).splitlines()[0]) from None
    eps_p = _plastic(data, len(tets))
    validate(data, schema)
    return material, pts, x, v, tets, eps_p


def _element_state(material: Any, pts: np.ndarray, x: np.ndarray, v: np.ndarray, tets: np.ndarray,
                   eps_p: np.ndarray | None) -> Any:
    """The element evaluation (forces split into tensile and compressive parts), as the element oracle's."""
    from .. import element as el
    from ..physics import evaluate
    from .element import _check_finite, _check_rest

    rest = pts[tets]
    try:
        _check_rest(rest)
    except OracleInputError as e:
        raise OracleInputError(str(e).replace("elements[", "tets[", 1)) from None
    B, vol = el.shape_gradients(rest)
    with np.errstate(all="ignore"):
        pre = evaluate(B, vol, x[tets], v[tets], material, eps_p, viscosity=True, plasticity=True, split=False)
        try:
            _check_finite(len(tets), {"stress": pre.stress, "forces": pre.forces})
        except OracleInputError as e:
            raise OracleInputError(str(e).replace("elements[", "tets[", 1)) from None
        return evaluate(B, vol, x[tets], v[tets], material, eps_p, viscosity=True, plasticity=True, split=True)


def force_scale(material: Any, pts: np.ndarray, tets: np.ndarray) -> float:
    """``max_e (3 lambda + 2 mu) vol_e |B_e|``: about the nodal force a strain of one would produce."""
    from .. import element as el

    B, vol = el.shape_gradients(pts[tets])
    return float(((3 * material.lam + 2 * material.mu) * vol * np.abs(B).max(axis=(1, 2))).max(initial=0.0))


def _mesh(data: Any) -> _Mesh:
    from .. import element as el

    material, pts, x, v, tets, eps_p = _parse(data)
    es = _element_state(material, pts, x, v, tets, eps_p)
    zeta = el.separation_tensors(es.forces_tensile, es.forces_compressive, tets, len(pts), rtol=ZERO_FORCE_RTOL)
    w, vec = np.linalg.eigh(0.5 * (zeta + np.swapaxes(zeta, 1, 2)))
    return _Mesh(n=len(pts), zeta=zeta, values=w, vectors=vec, scale=force_scale(material, pts, tets),
                 criterion=data.get("criterion", "force"), x=x, tets=tets,
                 averaged=_averaged(data, pts, tets, es))


def _averaged(data: Mapping[str, Any], pts: np.ndarray, tets: np.ndarray, es: Any) -> np.ndarray | None:
    """The nonlocal stress of every node (docs/method.md §16.4) when ``averaging_radius > 0``, else None."""
    from .. import element as el
    from ..fracture.averaging import averaged_stress, averaging_operator

    r = float(data.get("averaging_radius", 0.0))
    if not r > 0:
        return None
    if data.get("criterion", "force") != "stress":
        raise OracleInputError(f"averaging_radius: needs criterion \"stress\" (got {data.get('criterion', 'force')!r})")
    _, vol = el.shape_gradients(pts[tets])
    with np.errstate(all="ignore"):
        avg = averaged_stress(averaging_operator(pts, tets, vol, r), es.F, es.stress)
    if not np.isfinite(avg).all():
        raise OracleInputError(f"node {int(np.flatnonzero(~np.isfinite(avg).all(axis=(1, 2)))[0])}: the averaged "
                               "stress is not finite")
    return avg


def _separation(m: _Mesh) -> np.ndarray:
    """``separation``: the tensor zeta of each node."""
    return m.zeta


def _eigenvalues(m: _Mesh) -> np.ndarray:
    """``eigenvalues``: the three eigenvalues of zeta, ascending."""
    return m.values


def _eigenvector(m: _Mesh) -> np.ndarray:
    """``eigenvector``: unit eigenvector of the largest eigenvalue, largest-magnitude component positive."""
    from .. import element as el

    return el.largest_eigenpairs(m.zeta)[1]


def _determined(m: _Mesh) -> np.ndarray:
    """``direction_determined``: the two largest eigenvalues are separated by the stated gap."""
    gap = m.values[:, 2] - m.values[:, 1]
    node_scale = np.abs(m.values).max(axis=1)
    return (gap > GAP_RTOL * node_scale) & (gap > GAP_FLOOR_RTOL * m.scale)


def _a_proj(m: _Mesh) -> np.ndarray:
    """``a_proj`` (criterion ``"stress"``): ``1/2 sum_e |a_e . n|`` over the node's star, world areas."""
    from .. import element as el

    return el.projected_star_areas(m.x[m.tets], m.tets, _eigenvector(m))  # type: ignore[arg-type, index]


def _stress_measure(m: _Mesh) -> np.ndarray:
    """``stress_measure`` (criterion ``"stress"``): ``lambda_max / (c a_proj)``, c = 1/3 [Pa]; NaN (written
    as null) where ``a_proj = 0``: no area, no stress (the simulation's threshold ``c fracture_stress a_proj``
    is then 0, so such a node fails exactly when ``lambda_max > 0``)."""
    from ..fracture.model import STRESS_CONSTANT

    a = _a_proj(m)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, m.values[:, 2] / (STRESS_CONSTANT * np.where(a > 0, a, 1.0)), np.nan)


def _stress_defined(m: _Mesh) -> np.ndarray:
    """``stress_defined`` (criterion ``"stress"``): ``a_proj > 0``, i.e. ``stress_measure`` is a number."""
    return _a_proj(m) > 0


def _averaged_stress(m: _Mesh) -> np.ndarray:
    """``averaged_stress`` (``averaging_radius > 0``): the volume-weighted average of the elements' Cauchy
    stress over the node's connected material within the radius [Pa] (docs/method.md §16.4)."""
    return m.averaged  # type: ignore[return-value]


def _averaged_measure(m: _Mesh) -> np.ndarray:
    """``averaged_stress_measure`` (``averaging_radius > 0``): the largest eigenvalue of ``averaged_stress``
    [Pa], what the criterion compares with ``fracture_stress`` (``FractureModel.detect_averaged``)."""
    from .. import element as el

    return el.largest_eigenpairs(m.averaged)[0]  # type: ignore[arg-type]


#: output field -> function of the parsed mesh (one per field)
FIELDS = {"separation": _separation, "eigenvalues": _eigenvalues, "eigenvector": _eigenvector,
          "direction_determined": _determined}
#: further fields of criterion "stress" (the force criterion's output stays as it is)
STRESS_FIELDS = {"a_proj": _a_proj, "stress_measure": _stress_measure, "stress_defined": _stress_defined}
#: further fields with ``averaging_radius > 0`` (criterion "stress" only)
AVERAGED_FIELDS = {"averaged_stress": _averaged_stress, "averaged_stress_measure": _averaged_measure}


def _value(c: np.ndarray, i: int) -> Any:
    """Entry ``i`` of a column as JSON: booleans as booleans, NaN (an undefined stress_measure) as null."""
    if c.dtype == bool:
        return bool(c[i])
    if c.ndim == 1 and not np.isfinite(c[i]):
        return None
    return c[i].tolist()


def separation_oracle(data: Any) -> dict[str, Any]:
    """The separation oracle: per-node separation tensor and its largest eigenpair.

    Parameters
    ----------
    data : dict
        ``points`` (n x 3 rest), ``positions`` (n x 3, default ``points``),
        ``velocities`` (n x 3, default 0), ``tets`` (m x 4), ``material`` (as
        for the element oracle), ``plastic_strain`` (m x 3 x 3, optional),
        ``criterion`` (``"force"``, default, or ``"stress"``), ``averaging_radius`` [m] (criterion
        ``"stress"`` only; default 0) (see ``docs/oracle-separation.md``).

    Returns
    -------
    dict
        ``{"nodes": [{"separation", "eigenvalues", "eigenvector",
        "direction_determined"}, ...]}`` (one entry per node, in input order);
        criterion ``"stress"`` adds ``a_proj`` [m^2], ``stress_measure`` [Pa] (null where ``a_proj = 0``)
        and ``stress_defined`` (``a_proj > 0``); ``averaging_radius > 0`` adds ``averaged_stress`` (3x3)
        and ``averaged_stress_measure`` [Pa].

    Raises
    ------
    OracleInputError
        Bad input, with what and where.
    """
    m = _mesh(data)
    fields = {**FIELDS, **STRESS_FIELDS} if m.criterion == "stress" else FIELDS
    if m.averaged is not None:
        fields = {**fields, **AVERAGED_FIELDS}
    cols = {name: fn(m) for name, fn in fields.items()}
    return {"nodes": [{name: _value(c, i) for name, c in cols.items()} for i in range(m.n)]}
