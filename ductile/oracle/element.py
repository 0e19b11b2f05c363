"""The element oracle: per-element reference numbers, JSON in, JSON out.

``ductile oracle element [FILE|-]`` calls :func:`element_oracle`: for each
element of the input it computes, with the library's own kernels, the
deformation gradient, strain, strain rate, stresses, their tensile and
compressive split and the nodal forces. The contract is documented in
``docs/oracle-element.md`` and as JSON Schemas in
``ductile/schemas/element_oracle_input.json`` and ``element_oracle_output.json``.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import OracleInputError
from ._json import check_keys, matrix, require, type_name
from ._schema import load_schema, validate

__all__ = ["element_oracle", "DEGENERATE_RTOL", "SYMMETRY_RTOL"]



_ELEMENT_KEYS = ("rest", "position", "velocity", "plastic_strain")
_TOP_KEYS = ("material", "elements", "comment")
#: A rest tetrahedron counts as degenerate when ``|det Dm|`` is at most this
#: fraction of the product of its three edge lengths from node 1 (the sine
#: of the solid angle at node 1). 1e-13 is a few hundred times the rounding
#: of the determinant itself (~1e-16 relative), so a well-posed element of
#: any size is accepted and only numerically flat ones are refused.
DEGENERATE_RTOL = 1e-13
#: plastic_strain must be symmetric to this relative tolerance.
SYMMETRY_RTOL = 1e-12


def _parse_elements(data: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    elems = require(data, "elements", "input")
    if not isinstance(elems, list):
        raise OracleInputError(f"elements: expected a list of elements, got {type_name(elems)}")
    m = len(elems)
    rest = np.empty((m, 4, 3))
    pos = np.empty((m, 4, 3))
    vel = np.empty((m, 4, 3))
    eps_p = np.zeros((m, 3, 3))
    for e, item in enumerate(elems):
        w = f"elements[{e}]"
        check_keys(item, _ELEMENT_KEYS, w)
        rest[e] = matrix(require(item, "rest", w), 4, 3, f"{w}.rest")
        pos[e] = matrix(require(item, "position", w), 4, 3, f"{w}.position")
        vel[e] = matrix(require(item, "velocity", w), 4, 3, f"{w}.velocity")
        if item.get("plastic_strain") is not None:
            p = matrix(item["plastic_strain"], 3, 3, f"{w}.plastic_strain")
            if np.abs(p - p.T).max() > SYMMETRY_RTOL * max(1.0, np.abs(p).max()):
                raise OracleInputError(f"{w}.plastic_strain: must be symmetric")
            eps_p[e] = p
    return rest, pos, vel, eps_p


def _check_rest(rest: np.ndarray) -> None:
    from .. import element as el

    D = el.edge_matrix(rest)
    det = np.linalg.det(D)
    lengths = np.linalg.norm(D, axis=1).prod(axis=1)
    bad = np.flatnonzero(~(np.abs(det) > DEGENERATE_RTOL * lengths))
    if bad.size:
        e = int(bad[0])
        rel = abs(det[e]) / lengths[e] if lengths[e] > 0 else 0.0
        raise OracleInputError(
            f"elements[{e}].rest: degenerate rest tetrahedron (|det Dm| / product of edge lengths = {rel:.3g}, "
            f"must exceed {DEGENERATE_RTOL:g})")


def _check_finite(m: int, fields: Mapping[str, np.ndarray]) -> None:
    for name, a in fields.items():
        bad = np.flatnonzero(~np.isfinite(np.asarray(a).reshape(m, -1)).all(axis=1))
        if bad.size:
            raise OracleInputError(f"elements[{int(bad[0])}]: {name} overflowed to a non-finite value "
                                   "(input magnitudes too large for float64)")


def element_oracle(data: Any) -> dict[str, Any]:
    """The element oracle: per-element kinematics, stresses and forces.

    Parameters
    ----------
    data : dict
        ``{"material": {...}, "elements": [{"rest": 4x3, "position": 4x3,
        "velocity": 4x3, "plastic_strain": 3x3 (optional)}, ...]}`` (see
        ``docs/oracle-element.md``).

    Returns
    -------
    dict
        ``{"elements": [{"volume", "beta", "F", "strain", "strain_rate",
        "plastic_strain", "elastic_strain", "stress", "stress_tensile",
        "stress_compressive", "forces", "forces_tensile",
        "forces_compressive"}, ...]}``, computed by
        :func:`ductile.physics.evaluate` with viscosity, plasticity and the
        tensile/compressive split on (plastic update first, then the stress
        from ``strain - plastic_strain``).

    Raises
    ------
    OracleInputError
        Bad input, with what and where.
    """
    from .. import element as el
    from ..material import Material
    from ..physics import evaluate

    if not isinstance(data, Mapping):
        raise OracleInputError(f"input: expected a JSON object, got {type_name(data)}")
    check_keys(data, _TOP_KEYS, "input")
    try:
        material = Material.from_json(require(data, "material", "input"))
    except OracleInputError:
        raise
    except (ValueError, TypeError) as e:
        raise OracleInputError(str(e).splitlines()[0]) from None
    rest, pos, vel, eps_p = _parse_elements(data)
    # the hand-written checks above give the shape messages; the schema check makes sure that
    # nothing they let through (a numeric comment or material name, ...) violates the schema
    validate(data, load_schema("element_oracle_input"))
    if len(rest) == 0:
        return {"elements": []}
    _check_rest(rest)
    B, vol = el.shape_gradients(rest)
    beta = el.beta_matrices(rest)
    with np.errstate(all="ignore"):
        # Overflow check before the split: the eigen-decomposition cannot take
        # non-finite stresses, and the message should name the element.
        pre = evaluate(B, vol, pos, vel, material, eps_p, viscosity=True, plasticity=True, split=False)
        nu = el.strain_rate(pre.F, el.deformation_gradient(vel, B))
        _check_finite(len(rest), {"F": pre.F, "strain": pre.strain, "strain_rate": nu,
                                  "plastic_strain": pre.plastic_strain, "stress": pre.stress, "forces": pre.forces})  # type: ignore[dict-item]
        es = evaluate(B, vol, pos, vel, material, eps_p, viscosity=True, plasticity=True, split=True)
        if es.strain_rate is not None:  # inviscid materials skip it in evaluate; the oracle reports it anyway
            nu = es.strain_rate
    fields = {
        "volume": vol,
        "beta": beta,
        "F": es.F,
        "strain": es.strain,
        "strain_rate": nu,
        "plastic_strain": es.plastic_strain,
        "elastic_strain": es.elastic_strain,
        "stress": es.stress,
        "stress_tensile": es.stress_tensile,
        "stress_compressive": es.stress_compressive,
        "forces": es.forces,
        "forces_tensile": es.forces_tensile,
        "forces_compressive": es.forces_compressive,
    }
    _check_finite(len(rest), fields)  # type: ignore[arg-type]
    return {"elements": [{k: a[e] for k, a in fields.items()} for e in range(len(rest))]}  # type: ignore[index]


