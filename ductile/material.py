"""Material parameters: a validated object and named presets with sources.

Units are SI throughout: Lame constants ``lam``, ``mu`` in Pa, damping
``phi``, ``psi`` in Pa s, ``density`` in kg/m^3, ``toughness`` in N (the
separation tensor has units of force, docs/method.md §6.1), ``fracture_stress``
in Pa (the threshold of the stress criterion, docs/method.md §16), ``fracture_energy``
in J/m^2 (the cohesive crack faces, docs/method.md §18), and the plastic
limits ``elastic_limit`` (gamma1) and ``plastic_limit`` (gamma2) are
dimensionless bounds on the Frobenius norm of the *doubled* strain of the
papers' convention (docs/method.md §8.5).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from .errors import MaterialError, UnknownNameError

__all__ = [
    "Material",
    "PRESETS",
    "preset",
    "lame_from_young",
    "elastic_limit_from_yield",
    "plastic_limit_from_elongation",
]

_FIELDS = ("lam", "mu", "phi", "psi", "density", "toughness", "elastic_limit", "plastic_limit",
           "fracture_stress", "fracture_energy")
#: Fields for which ``math.inf`` (JSON ``null``) is allowed: "never fractures" (for the fracture
#: energy: not given, the cohesive model refuses it).
_INF_OK = ("toughness", "fracture_stress", "fracture_energy")
#: Fields left out of the JSON when infinite (absent = infinite): added after the first golden files.
_ABSENT_WHEN_INF = ("fracture_stress", "fracture_energy")
# JSON / scene spelling of each field ("lambda" is a Python keyword).
_JSON_NAMES = {"lam": "lambda"}


def lame_from_young(E: float, nu: float) -> tuple[float, float]:
    """Lame constants ``(lam, mu)`` from Young's modulus and Poisson's ratio."""
    if not (-1.0 < nu < 0.5):
        raise MaterialError(f"Poisson's ratio must lie in (-1, 0.5), got {nu}")
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    return lam, mu


def elastic_limit_from_yield(sigma_y: float, E: float, nu: float) -> float:
    """Elastic limit gamma1 for a von Mises yield stress (docs/method.md §8.5).

    The limit applies to the deviator of the paper's doubled strain
    ``eps = 2E``. In uniaxial tension at yield the small-strain deviator of the
    Green strain has Frobenius norm ``sqrt(2/3) (1 + nu) sigma_y / E``; the
    paper's strain doubles it: ``gamma1 = 2 sqrt(2/3) (1 + nu) sigma_y / E``.
    """
    return 2.0 * math.sqrt(2.0 / 3.0) * (1.0 + nu) * sigma_y / E


def plastic_limit_from_elongation(elongation: float) -> float:
    """Plastic limit gamma2 that allows a given permanent uniaxial elongation.

    In uniaxial loading the plastic strain stays proportional to
    ``N = diag(2, -1, -1) / sqrt(6)`` (unit Frobenius norm), so at the cap
    ``eps_p = gamma2 N``. Released, the bar is stress-free when
    ``F^T F = I + eps_p``: its axial stretch is ``sqrt(1 + 2 gamma2 / sqrt(6))``.
    Setting that stretch to ``1 + elongation`` gives
    ``gamma2 = sqrt(6) / 2 ((1 + elongation)^2 - 1)``.

    Parameters
    ----------
    elongation : float
        Permanent (plastic) elongation, e.g. 0.12 for 12 %.

    Returns
    -------
    float
        gamma2 on the doubled strain of the papers' convention.
    """
    if not elongation >= 0:
        raise MaterialError(f"elongation must be >= 0, got {elongation}")
    return math.sqrt(6.0) / 2.0 * ((1.0 + elongation) ** 2 - 1.0)


@dataclass(frozen=True)
class Material:
    """Validated material parameters (docs/method.md §4.5, §6.1, §8).

    Parameters
    ----------
    lam, mu : float
        Lame constants [Pa]; ``mu > 0``, ``lam >= 0``.
    phi, psi : float
        Viscous damping constants [Pa s], ``>= 0``.
    density : float
        Rest mass density [kg/m^3], ``> 0``.
    toughness : float
        Fracture threshold on the largest eigenvalue of the separation
        tensor [N]; ``math.inf`` (JSON ``null``) means no fracture.
    elastic_limit, plastic_limit : float
        gamma1 and gamma2 of the ductile model (doubled-strain convention);
        ``0, 0`` is the brittle model.
    fracture_stress : float
        Threshold of the stress criterion (``[fracture] criterion =
        "stress"``, docs/method.md §16): the largest principal Cauchy stress
        at which a node in a homogeneous uniaxial state fails [Pa];
        ``math.inf`` (JSON ``null``) means no fracture. Unused by the force
        criterion.
    fracture_energy : float
        ``G_c`` of the cohesive crack faces (``[fracture] cohesive = true``,
        docs/method.md §18) [J/m^2]: the energy the law dissipates per unit
        crack area; ``math.inf`` (absent) means not given. Unused without
        the cohesive model.
    name : str
        Label for output.
    sources : dict
        Where each number comes from (free text per field).

    Raises
    ------
    ValueError
        For negative, NaN or non-numeric values, naming the field.
    """

    lam: float
    mu: float
    phi: float = 0.0
    psi: float = 0.0
    density: float = 1000.0
    toughness: float = math.inf
    elastic_limit: float = 0.0
    plastic_limit: float = 0.0
    fracture_stress: float = math.inf
    fracture_energy: float = math.inf
    name: str = "custom"
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        for f in _FIELDS:
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise MaterialError(f"material field '{_JSON_NAMES.get(f, f)}' must be a number, got {v!r}")
            v = float(v)
            if math.isnan(v):
                raise MaterialError(f"material field '{_JSON_NAMES.get(f, f)}' is NaN")
            if v < 0:
                raise MaterialError(f"material field '{_JSON_NAMES.get(f, f)}' must be >= 0, got {v}")
            if math.isinf(v) and f not in _INF_OK:
                raise MaterialError(f"material field '{_JSON_NAMES.get(f, f)}' must be finite")
            object.__setattr__(self, f, v)
        if self.mu <= 0:
            raise MaterialError(f"material field 'mu' must be > 0, got {self.mu}")
        if self.density <= 0:
            raise MaterialError(f"material field 'density' must be > 0, got {self.density}")
        with np.errstate(over="ignore"):
            modulus = np.float64(self.lam) + 2.0 * np.float64(self.mu)
            c2 = modulus / np.float64(self.density)
        if not (np.isfinite(c2) and c2 > 0):
            raise MaterialError(f"lambda + 2 mu = {float(modulus):.3g} Pa over density {self.density:.3g} "
                             f"kg/m^3 gives a wave speed outside the float64 range")

    # ---- derived quantities -------------------------------------------------
    @property
    def young(self) -> float:
        """Young's modulus ``E = mu (3 lam + 2 mu) / (lam + mu)`` [Pa]."""
        return self.mu * (3 * self.lam + 2 * self.mu) / (self.lam + self.mu)

    @property
    def poisson(self) -> float:
        """Poisson's ratio ``lam / (2 (lam + mu))``."""
        return self.lam / (2 * (self.lam + self.mu))

    @property
    def wave_speed(self) -> float:
        """Dilatational (P) wave speed ``sqrt((lam + 2 mu) / rho)`` [m/s]."""
        return math.sqrt((self.lam + 2 * self.mu) / self.density)

    @property
    def viscous(self) -> bool:
        """Whether the material has any viscous damping."""
        return self.phi > 0 or self.psi > 0

    @property
    def plastic(self) -> bool:
        """Whether the ductile model changes anything (gamma1 or gamma2 > 0)."""
        return self.elastic_limit > 0 or self.plastic_limit > 0

    # ---- conversions --------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict with the oracle's field names (``lambda``, ...).

        Infinite toughness is written as ``None`` (JSON ``null``); an
        infinite ``fracture_stress`` or ``fracture_energy`` is left out (absent means infinite).
        """
        out: dict[str, Any] = {}
        for f in _FIELDS:
            v = getattr(self, f)
            if f in _ABSENT_WHEN_INF and math.isinf(v):
                continue  # absent = infinite: the force criterion's JSON stays as it was
            out[_JSON_NAMES.get(f, f)] = None if math.isinf(v) else v
        out["name"] = self.name
        if self.sources:
            out["sources"] = dict(self.sources)
        return out

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str = "material") -> "Material":
        """Build from a dict with the oracle's field names.

        Missing fields take the defaults of :class:`Material` except
        ``lambda`` and ``mu``, which are required. ``toughness: null`` and
        ``fracture_stress: null`` mean infinite. Unknown keys are an error.
        """
        if not isinstance(d, Mapping):
            raise MaterialError(f"{where} must be an object")
        rev = {v: k for k, v in _JSON_NAMES.items()}
        kw: dict[str, Any] = {}
        for k, v in d.items():
            if k in ("name", "sources"):
                kw[k] = v
                continue
            f = rev.get(k, k)
            if f not in _FIELDS:
                raise MaterialError(f"{where}: unknown key '{k}' (allowed: {', '.join(_JSON_NAMES.get(x, x) for x in _FIELDS)})")
            if f in _INF_OK and v is None:
                v = math.inf
            kw[f] = v
        for req in ("lam", "mu"):
            if req not in kw:
                raise MaterialError(f"{where}: missing key '{_JSON_NAMES.get(req, req)}'")
        try:
            return cls(**kw)
        except ValueError as e:
            raise MaterialError(f"{where}: {e}") from None

    def with_(self, **changes: Any) -> "Material":
        """Copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of all fields (Python names)."""
        return asdict(self)


def _from_young(name: str, E: float, nu: float, rho: float, sources: dict[str, str], **kw: float) -> Material:
    lam, mu = lame_from_young(E, nu)
    return Material(lam=lam, mu=mu, density=rho, name=name, sources=sources, **kw)


_GLASS_E, _GLASS_NU = 70e9, 0.22
# Aluminium 6061-T6, Aluminum Association typical values as tabulated by
# MatWeb / ASM (e.g. https://www.mfgproto.com/aluminum-6061-t6-data-sheet/):
# E = 68.9 GPa, nu = 0.33, tensile yield 276 MPa, density 2.70 g/cc,
# elongation at break 12 % (1.6 mm sheet; 17 % for 12.7 mm bar).
_AL_E, _AL_NU, _AL_YIELD, _AL_ELONG = 68.9e9, 0.33, 276e6, 0.12
_DEMO_YIELD = 5.0e4
_DEMO_E, _DEMO_NU = 5.0e6, 0.3

#: Named presets. Every number records where it comes from in ``sources``.
PRESETS: dict[str, Material] = {
    "glass": _from_young(
        "glass", _GLASS_E, _GLASS_NU, 2500.0,
        {
            "young": "soda-lime glass, E about 70 GPa (typical handbook value)",
            "poisson": "nu about 0.22 (typical handbook value)",
            "density": "about 2500 kg/m^3 (typical handbook value)",
            "toughness": "10140 N: the value the thesis quotes from O'Brien & Hodgins 1999 p. 9, "
                         "which they used with much softer constants; the separation tensor is mesh "
                         "dependent, so this is a starting point, not a physical constant",
            "damping": "phi = psi = 0 (elastic; add damping per scene)",
        },
        toughness=10140.0,
    ),
    "gel_glass": Material(
        lam=1.04e4, mu=1.04e4, phi=0.0, psi=6760.0, density=2588.0, toughness=10140.0,
        name="gel_glass",
        sources={
            "lam, mu, phi, psi, density": "labelled 'glass' by one public implementation without a "
                                          "source; E = 2.6e4 Pa makes a gel, kept for comparison",
            "toughness": "10140, thesis quoting O'Brien & Hodgins 1999 p. 9",
        },
    ),
    "demo_brittle": _from_young(
        "demo_brittle", _DEMO_E, _DEMO_NU, 1000.0,
        {
            "young": "5 MPa chosen for demonstration: stiff enough that a 0.1 m body sags < 0.1% "
                     "under gravity, soft enough for millisecond steps on 1-cm elements",
            "poisson": "0.3, a generic solid",
            "density": "1000 kg/m^3, chosen",
            "psi": "20 Pa s chosen: damps the highest mesh modes without changing the fracture pattern",
            "toughness": "chosen for the built-in scenes (N); scenes override it",
        },
        psi=20.0, toughness=50.0,
    ),
    "aluminium": _from_young(
        "aluminium", _AL_E, _AL_NU, 2700.0,
        {
            "young": "68.9 GPa, aluminium 6061-T6 (Aluminum Association typical value, MatWeb/ASM data sheet)",
            "poisson": "0.33 (same data sheet; 'estimated from trends in similar Al alloys')",
            "density": "2700 kg/m^3 (same data sheet)",
            "elastic_limit": "from the tensile yield stress 276 MPa (6061-T6, same data sheet) via "
                             "gamma1 = 2 sqrt(2/3) (1+nu) sigma_y / E (doubled strain, docs/method.md §8.5)",
            "plastic_limit": "from the elongation at break 12 % (1.6 mm sheet, same data sheet) via "
                             "plastic_limit_from_elongation: the cap then allows 12 % permanent uniaxial "
                             "elongation. A reading, not a calibration: the model is perfectly plastic "
                             "up to the cap, real 6061-T6 hardens and necks",
            "toughness": "infinite: no calibration of the mesh-dependent separation tensor is available",
            "damping": "phi = psi = 0 (add per scene)",
        },
        elastic_limit=elastic_limit_from_yield(_AL_YIELD, _AL_E, _AL_NU),
        plastic_limit=plastic_limit_from_elongation(_AL_ELONG),
    ),
    "demo_ductile": _from_young(
        "demo_ductile", _DEMO_E, _DEMO_NU, 1000.0,
        {
            "young": "5 MPa, as demo_brittle (chosen for demonstration)",
            "poisson": "0.3, generic",
            "density": "1000 kg/m^3, chosen",
            "psi": "20 Pa s chosen, as demo_brittle",
            "elastic_limit": "from a yield stress of 50 kPa (chosen: 1 % of E, so yield starts at about "
                             "1 % stretch) via gamma1 = 2 sqrt(2/3)(1+nu) sigma_y/E",
            "plastic_limit": "0.5 chosen: lets a bar stretch visibly before the cap binds (up to "
                             "18.7 % permanent uniaxial elongation, see plastic_limit_from_elongation)",
            "toughness": "chosen for the built-in tearing scene (N)",
        },
        psi=20.0, toughness=80.0,
        elastic_limit=elastic_limit_from_yield(_DEMO_YIELD, _DEMO_E, _DEMO_NU), plastic_limit=0.5,
    ),
}


def preset(name: str, **overrides: Any) -> Material:
    """A named preset, optionally with some fields overridden.

    Raises
    ------
    KeyError
        With the list of known presets.
    """
    try:
        m = PRESETS[name]
    except KeyError:
        raise UnknownNameError(f"unknown material preset '{name}' (known: {', '.join(sorted(PRESETS))})") from None
    return m.with_(**overrides) if overrides else m
