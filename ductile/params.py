"""Run parameters: one frozen dataclass per scene table, the one source of truth.

Each field of :class:`PhysicsParams` (``[physics]``), :class:`TimeParams`
(``[time]``), :class:`OutputParams` (``[output]``), :class:`FractureParams`
(``[fracture]``) and :class:`ContactParams` (the contact-law keys of an
``[[obstacle]]``) carries its default, allowed range, unit and meaning in
``dataclasses.field(metadata={"param": Spec(...)})``. From that metadata come

* the checks of the scene validator (:mod:`ductile.scene`): a scene value is
  converted from its TOML spelling by :meth:`Spec.parse` and refused there,
  with file, line and key, when out of range;
* the checks of the Python API: constructing a dataclass validates every
  field with the same :meth:`Spec.check` (:class:`ParamError`), and
  :class:`ductile.simulation.Simulation`, :class:`ductile.fracture.model.FractureModel`,
  the contact obstacles and :class:`ductile.output.rundir.RunDirectory`
  take their defaults from these classes;
* the parameter tables of ``docs/scenes.md``: :func:`markdown_table` writes
  them and :func:`update_markdown` replaces the marked blocks
  (``python -m ductile.params --write`` from the repository root, which also
  updates ``docs/fracture.md``; a test fails when a document is stale).

This module imports nothing else of ``ductile`` but :mod:`ductile.errors`,
so every module may import it.
"""

from __future__ import annotations

import math
import numbers
import re
import sys
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any, Callable, Mapping, Sequence

from .errors import InputError, ParamError, UnknownNameError

__all__ = ["Spec", "ParamError", "PhysicsParams", "TimeParams", "OutputParams", "FractureParams",
           "ContactParams", "TABLES", "DOCUMENTS", "FIELDS", "INTEGRATORS", "STANDARD_GRAVITY", "markdown_table",
           "update_markdown", "MIN_ONSET_STRAIN", "fracture_onset_strain"]

#: Output fields (VTU): node fields, then element fields.
FIELDS = ("displacement", "velocity", "separation_eigenvalue",
          "stress", "cauchy_stress", "strain", "plastic_strain", "volume")

#: Names of the time integrators (:mod:`ductile.integrate`).
INTEGRATORS = ("euler", "verlet")

#: ``gravity = true`` in a scene [m/s^2].
STANDARD_GRAVITY = (0.0, 0.0, -9.81)


def _fmt(x: float) -> str:
    """A number as a scene would spell it: ``0.1``, ``10``, ``1e7``."""
    x = float(x)
    if x != 0 and not 1e-3 <= abs(x) < 1e5:
        return f"{x:.6g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")
    return repr(int(x)) if x.is_integer() else repr(x)


@dataclass(frozen=True)
class Spec:
    """What a parameter may be: the metadata of one field.

    Parameters
    ----------
    doc : str
        Meaning (one sentence, Markdown).
    unit : str
        SI unit, ``""`` when dimensionless.
    kind : {"real", "int", "bool", "choice", "vec3", "gravity", "fields"}
    lo, hi : float, optional
        Bounds of a number; ``lo_open`` / ``hi_open`` exclude them.
    choices : tuple of str
        The allowed values of a ``"choice"`` (or the allowed items of ``"fields"``).
    none : str, optional
        Meaning of ``None`` (the Python default): ``"auto"`` is also the
        scene spelling (``dt = "auto"``); any other text is shown in the
        docs and the parameter is left out of a scene to get it.
    """

    doc: str
    unit: str = ""
    kind: str = "real"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    none: str | None = None

    # ---- the range, as words -------------------------------------------------------
    def range_text(self) -> str:
        """The allowed values, e.g. ``[0, 0.5)``, ``> 0``, ``true, false``."""
        if self.kind == "bool":
            return "true, false"
        if self.kind == "choice":
            return ", ".join(f'"{c}"' for c in self.choices)
        if self.kind == "vec3":
            return "3 numbers"
        if self.kind == "gravity":
            return "true, false, 3 numbers"
        if self.kind == "fields":
            return "list of field names"
        auto = '"auto" or ' if self.none == "auto" else ""
        if self.lo is not None and self.hi is not None:
            return (f"{auto}{'(' if self.lo_open else '['}{_fmt(self.lo)}, {_fmt(self.hi)}"
                    f"{')' if self.hi_open else ']'}")
        if self.lo is not None:
            return f"{auto}{'>' if self.lo_open else '>='} {_fmt(self.lo)}"
        if self.hi is not None:
            return f"{auto}{'<' if self.hi_open else '<='} {_fmt(self.hi)}"
        return f"{auto}any finite number"

    # ---- checks --------------------------------------------------------------------
    def check(self, v: Any) -> Any:
        """Validate a Python value; return it normalised (float, int, tuple).

        Raises
        ------
        ValueError
            With the reason only (the caller adds the key).
        """
        if v is None and self.none is not None:
            return None
        k = self.kind
        if k == "bool":
            if not isinstance(v, bool):
                raise InputError(f"must be true or false, got {v!r}")
            return v
        if k == "choice":
            if v not in self.choices:
                raise InputError(f"must be one of {', '.join(map(repr, self.choices))}, got {v!r}")
            return v
        if k in ("vec3", "gravity"):
            items = None if isinstance(v, (str, bytes, Mapping)) else _items(v)
            if items is None or len(items) != 3:
                raise InputError(f"must be three numbers, got {v!r}")
            return tuple(float(self._number(x, integer=False, bounded=False)) for x in items)
        if k == "fields":
            if isinstance(v, str) or not isinstance(v, Sequence) or not all(isinstance(x, str) for x in v):
                raise InputError(f"must be a list of field names, got {v!r}")
            for x in v:
                if x not in self.choices:
                    raise InputError(f"unknown field {x!r} (known: {', '.join(self.choices)})")
            return tuple(v)
        return self._number(v, integer=(k == "int"), bounded=True)

    def _number(self, v: Any, integer: bool, bounded: bool) -> float | int:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InputError(f"must be {'an integer' if integer else 'a number'}, got {v!r}")
        if integer and not isinstance(v, numbers.Integral):
            raise InputError(f"must be an integer, got {v!r}")
        x = float(v)
        if not math.isfinite(x):
            raise InputError(f"must be finite, got {v!r}")
        if bounded and not self._in_range(x):
            raise InputError(f"must be {self._range_phrase()}, got {v!r}")
        return int(v) if integer else x  # type: ignore[call-overload]  # an Integral here

    def _in_range(self, v: float) -> bool:
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        return not (self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi))

    def _range_phrase(self) -> str:
        r = self.range_text().removeprefix('"auto" or ')
        return f"in {r}" if self.lo is not None and self.hi is not None else r

    def parse(self, v: Any) -> Any:
        """Convert a scene (TOML) value to the Python value and check it.

        ``"auto"`` means None where ``none == "auto"``; ``gravity = true``
        is :data:`STANDARD_GRAVITY`, ``false`` None.
        """
        if self.none == "auto" and v == "auto":
            return None
        if self.none == "auto" and isinstance(v, str):
            raise InputError(f"must be \"auto\" or {self._range_phrase()}, got {v!r}")
        if self.kind == "gravity" and isinstance(v, bool):
            return STANDARD_GRAVITY if v else None
        if v is None:  # TOML has no null: only the Python API passes None
            raise InputError("must not be empty")
        return self.check(v)

    def default_text(self, default: Any) -> str:
        """How the default reads in a scene (for the docs)."""
        if default is None:
            return f'"{self.none}"' if self.none == "auto" else (self.none or "none")
        if isinstance(default, bool):
            return "true" if default else "false"
        if isinstance(default, str):
            return f'"{default}"'
        if self.kind == "fields":
            return "all"
        if isinstance(default, tuple):
            return "[" + ", ".join(_fmt(x) for x in default) + "]"
        return _fmt(default)


def _items(v: Any) -> list | None:
    """The items of a sequence or array (None when ``v`` is not iterable)."""
    try:
        return list(v)
    except TypeError:
        return None


def param(default: Any, doc: str, **spec: Any) -> Any:
    """A dataclass field with its :class:`Spec` in the metadata."""
    return field(default=default, metadata={"param": Spec(doc, **spec)})


def spec_of(cls: type, key: str) -> Spec:
    """The :class:`Spec` of field ``key`` of a parameter dataclass."""
    for f in fields(cls):
        if f.name == key:
            return f.metadata["param"]
    raise UnknownNameError(key)


class _Params:
    """Shared behaviour of the parameter dataclasses (validation, mappings)."""

    #: Scene table the class describes and the word used in error messages.
    TABLE = ""
    OWNER = ""

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            try:
                v = f.metadata["param"].check(getattr(self, f.name))
            except ValueError as e:
                raise ParamError(self.OWNER, f.name, str(e)) from None
            object.__setattr__(self, f.name, v)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None = None):
        """Build from a mapping, refusing unknown keys (:class:`ParamError`)."""
        values = dict(values or {})
        known = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        for k in values:
            if k not in known:
                raise ParamError(cls.OWNER, k, f"is unknown (allowed: {', '.join(known)})")
        return cls(**values)

    @classmethod
    def parse_value(cls, key: str, v: Any) -> Any:
        """Convert and check one scene value (``ValueError`` gives the reason)."""
        return spec_of(cls, key).parse(v)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (tuples stay tuples)."""
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class PhysicsParams(_Params):
    """Physics switches and global loads (scene table ``[physics]``)."""

    TABLE = "physics"
    OWNER = "physics"

    viscosity: bool | None = param(None, "compute the strain rate and the viscous stress; `true` needs a "
                                   "material with `phi` or `psi` > 0", kind="bool",
                                   none="material has phi or psi")
    plasticity: bool | None = param(None, "plastic update each step; `true` needs a material with "
                                    "`elastic_limit` or `plastic_limit` > 0", kind="bool",
                                    none="material has gamma1/gamma2")
    fracture: bool = param(False, "same switch as `[fracture] enabled` (must agree if both given); `true` "
                           "needs a finite `toughness` (or `fracture_stress` with `criterion = \"stress\"`)",
                           kind="bool")
    contact: bool = param(True, "obstacles act (false: they are ignored, not computed)", kind="bool")
    gravity: Sequence[float] | None = param(None, "`true` = `[0, 0, -9.81]`, or a vector",
                                                       unit="m/s^2", kind="gravity", none="false")
    damping: float = param(0.0, "mass-proportional damping alpha (dynamic relaxation)", unit="1/s", lo=0.0)
    backend: str | None = param(None, 'force evaluation: `"numpy"` (the reference path) or `"numba"` '
                                "(compiled, needs the `[fast]` extra; the same results to rounding)",
                                kind="choice", choices=("numpy", "numba"),
                                none="the process default (numpy; `ductile verify --backend` sets it)")

    def switches_that_do_nothing(self, material: Any, criterion: str = "force") -> list[tuple[str, str]]:
        """``(key, reason)`` for each switch turned on that ``material`` makes a no-op, or makes endless.

        ``criterion`` is the fracture criterion (``[fracture] criterion``): it decides whether the
        material's ``toughness`` or its ``fracture_stress`` must be finite, and positive (a
        threshold of 0 cracks every node under any tension at every step: the run never ends).
        """
        out = []
        if self.viscosity and not material.viscous:
            out.append(("viscosity", "is true but the material has no viscosity (phi = psi = 0): "
                                     "the switch would do nothing"))
        if self.plasticity and not material.plastic:
            out.append(("plasticity", "is true but the material has no plastic limits (elastic_limit = "
                                      "plastic_limit = 0): the switch would do nothing"))
        threshold = "fracture_stress" if criterion == "stress" else "toughness"
        if self.fracture and math.isinf(getattr(material, threshold)):
            what = "fracture_stress (criterion \"stress\")" if criterion == "stress" else "toughness"
            out.append(("fracture", f"is true but the material's {what} is infinite: "
                                    "the switch would do nothing"))
        elif self.fracture and not getattr(material, threshold) > 0:
            out.append(("fracture", f"is true but the material's {threshold} is {getattr(material, threshold):g} "
                                    f"(fracture with {threshold} 0: every node under any tension cracks at every "
                                    f"step, the run would never end): give a positive {threshold}"))
        return out


#: Fracture whose threshold is reached at an elastic strain below this is refused (unless forced):
#: the strain a moving body carries from rounding alone (float64 positions differ from a rigid
#: motion by 1e-13 to 1e-10 relative after many steps) and from its own elastic waves then cracks
#: node after node, each split makes smaller elements and a smaller stable step, and the run does
#: not end (a toughness of 1e-9 N made 193 000 events in 17 steps).
MIN_ONSET_STRAIN = 1e-9


def fracture_onset_strain(material: Any, criterion: str, node_area: float) -> float:
    """The elastic strain at which fracture starts: threshold stress over Young's modulus.

    The threshold stress is ``fracture_stress`` (criterion ``"stress"``) or ``toughness``
    over ``node_area`` [m^2], the area a node's separation tensor collects its force from
    (criterion ``"force"``, docs/method.md §6.1). Compare with :data:`MIN_ONSET_STRAIN`.
    """
    stress = material.fracture_stress if criterion == "stress" else material.toughness / node_area
    return float(stress / material.young)


@dataclass(frozen=True)
class TimeParams(_Params):
    """Time stepping and the run's length (scene table ``[time]``)."""

    TABLE = "time"
    OWNER = "time"

    duration: float = param(0.1, "simulated time", unit="s", lo=0.0, lo_open=True)
    dt: float | None = param(None, '`"auto"` = stable bound (re-evaluated at mesh changes and frames), or a '
                             "number (warns when above the bound)", unit="s", lo=0.0, lo_open=True, none="auto")
    safety: float = param(0.5, "safety factor C on the element-by-element stable step (docs/method.md §10) "
                          "and on the contact bound",
                          lo=0.0, hi=1.0, lo_open=True)
    integrator: str = param("euler", '`"euler"` (semi-implicit) or `"verlet"` (velocity Verlet)',
                            kind="choice", choices=INTEGRATORS)
    frames: int = param(10, "output frames after the initial one, equally spaced; sub-steps fit exactly "
                        "between them", kind="int", lo=1)


@dataclass(frozen=True)
class OutputParams(_Params):
    """What a run directory gets (scene table ``[output]``)."""

    TABLE = "output"
    OWNER = "output"

    fields: tuple[str, ...] = param(FIELDS, "VTU fields: " + " ".join(f"`{f}`" for f in FIELDS),
                                    kind="fields", choices=FIELDS)
    vtu: bool = param(True, "write `frames/frame_NNNN.vtu` and `run.pvd`", kind="bool")
    pictures: bool = param(True, "write `energy.png`, `first_frame.png`, `last_frame.png`", kind="bool")
    checkpoint_every: float = param(60.0, "wall-clock time between checkpoints (`checkpoint.npz`): an "
                                    "interrupted or killed run loses at most this much work", unit="s",
                                    lo=0.0, lo_open=True)


@dataclass(frozen=True)
class FractureParams(_Params):
    """The fracture model's parameters (scene table ``[fracture]``; toughness is a material field)."""

    TABLE = "fracture"
    OWNER = "fracture"

    enabled: bool = param(False, "fracture on (same switch as `[physics] fracture`)", kind="bool")
    # "force" is the papers' test on the toughness [N]; "stress" divides by the node's projected
    # star area so that the onset of a homogeneous uniaxial state does not depend on the mesh
    criterion: str = param("force", '`"force"`: a node fails when lambda_max(zeta) > `toughness` (the papers; '
                           'onset depends on the element size); `"stress"`: when lambda_max(zeta) > '
                           '`fracture_stress` A_proj(n) / 3 (docs/method.md §16; mesh-objective onset)',
                           kind="choice", choices=("force", "stress"))
    # a cut within `snap` of an edge's length from a node moves to that node, so
    # children of a bisection keep at least that fraction of their parent's volume;
    # 0.5 would snap every cut (project choice)
    snap: float = param(0.1, "edge-parameter snapping: a cut within `snap` of a node moves to that node for all "
                        "its edges; children of a bisection keep >= `snap` of the parent volume", lo=0.0, hi=0.5,
                        hi_open=True)
    # regular tet = 1; gmsh meshes of this project have minimum quality about 0.17,
    # and a cut at s = 0.1 of such an element gives about 0.02 (project choice)
    min_quality: float = param(0.01, "elements a bisection creates must have rest quality (volume / longest "
                               "edge^3, normalised: 1 = regular tet) at least this; otherwise the near end of that "
                               "cut edge is snapped (per edge, never per element)", lo=0.0, hi=1.0)
    # the quality bound limits shape, not size: without a size bound repeated cracking shrinks elements
    # and the stable step without limit; 0.1 chosen from the violent-set measurement (docs/fracture.md)
    min_size: float = param(0.1, "size bound: elements a bisection creates must have a smallest rest height of at "
                            "least `min_size` times the local initial element size (the smallest height of the "
                            "initial element they descend from, element field `initial_size`, inherited on "
                            "splits); otherwise the near end of the responsible cut edge is snapped (per edge, "
                            "conformity kept); 0 = off", lo=0.0, hi=1.0)
    max_events_per_step: int | None = param(None, "budget: at most this many events per step; the log gets a "
                                            "`cap` entry with the number of waiting nodes", kind="int", lo=1,
                                            none="no limit (leave out)")
    max_elements: int | None = param(None, "budget: an event that would exceed this element count is refused "
                                     "(`status: refused`, `cap: max_elements`)", kind="int", lo=1,
                                     none="no limit (leave out)")
    check_topology: bool = param(False, "compare the incremental topology with a fresh rebuild after every "
                                 "event (slow; on in tests)", kind="bool")
    # a material-like length: the criterion averages the stress over the material within it, so
    # the onset in a stress gradient does not follow the scatter of single linear elements
    averaging_radius: float = param(0.0, 'criterion `"stress"` only: the stress a node\'s criterion sees is the '
                                    'volume-weighted average of the elements\' tensile Cauchy stress over the '
                                    'elements within this rest distance that are connected to the node through '
                                    'uncracked material (docs/method.md §16.4); 0 = the local criterion, unchanged',
                                    unit="m", lo=0.0)

    # a fracture energy: the crack faces carry a traction-separation law instead of separating freely
    cohesive: bool = param(False, 'criterion `"stress"` only: every new pair of crack faces carries the cohesive law '
                           '(peak traction `fracture_stress`, dissipated energy the material\'s `fracture_energy`, '
                           'penalty contact in compression; docs/method.md §18); off = the papers\' free faces',
                           kind="bool")
    # Ortiz & Pandolfi 1999 write the effective opening with a shear weight beta; 1 weighs both modes alike
    cohesive_shear_factor: float = param(1.0, "`beta` of the effective opening sqrt(beta^2 |d_s|^2 + <d_n>^2): shear "
                                         "strength `beta fracture_stress`, the same energy in every mode "
                                         "(docs/method.md §18.2)", lo=0.0, lo_open=True)
    # the rising branch and the contact share one stiffness alpha E / l: the cohesive compliance is that of
    # about 1/alpha element layers and vanishes under refinement; the springs lower the stable step
    # (docs/fracture.md has the measured trade: 2 keeps most of the step)
    cohesive_penalty: float = param(2.0, "`alpha`: stiffness of the rising branch and of the contact in "
                                    "compression, `alpha E / l` (`l` the local initial element size); the law "
                                    "reaches `fracture_stress` at the opening `fracture_stress l / (alpha E)` "
                                    "(docs/method.md §18.2, §18.6)", lo=0.0, lo_open=True)

    # a cohesive crack unloads the material beside it (the traction across it never exceeds the fracture
    # stress); linear elements next to the cohesive zone over-read and start parallel cracks one layer off
    shielding_radius: float = param(0.0, "cohesive faces only: a crack grows only through its front and no new "
                                    "crack starts within this rest distance of a crack face: a failing node on a "
                                    "crack face off the front, or off the crack within this distance, does not "
                                    "fail unless past twice its threshold (docs/method.md §18.7); 0 = off",
                                    unit="m", lo=0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.shielding_radius > 0 and not self.cohesive:
            raise ParamError(self.OWNER, "shielding_radius", "needs cohesive = true (the crack faces it measures "
                             "from are the cohesive ones)")
        if self.averaging_radius > 0 and self.criterion != "stress":
            raise ParamError(self.OWNER, "averaging_radius", f"needs criterion = 'stress' (got {self.criterion!r})")
        if self.cohesive and self.criterion != "stress":
            raise ParamError(self.OWNER, "cohesive", f"needs criterion = 'stress' (got {self.criterion!r}): the law "
                             f"starts at the fracture stress the criterion fails at")


@dataclass(frozen=True)
class ContactParams(_Params):
    """Penalty contact law of one obstacle (keys of an ``[[obstacle]]`` table)."""

    TABLE = "obstacle"
    OWNER = "contact"

    stiffness: float = param(1e7, "penalty stiffness k per reference area", unit="Pa/m", lo=0.0, lo_open=True)
    damping: float = param(0.0, "dashpot c per reference area", unit="Pa s/m", lo=0.0)
    friction: float = param(0.0, "Coulomb friction coefficient", lo=0.0)


#: The parameter classes, by scene table.
TABLES: dict[str, type] = {c.TABLE: c for c in (PhysicsParams, TimeParams, OutputParams, FractureParams,
                                                 ContactParams)}


# ---- documentation ------------------------------------------------------------------
def markdown_table(cls: type) -> str:
    """The Markdown table of a parameter class: key, default, allowed, unit, meaning."""
    rows = ["| key | default | allowed | unit | meaning |", "|---|---|---|---|---|"]
    for f in fields(cls):
        s: Spec = f.metadata["param"]
        default = f.default if f.default is not MISSING else None
        rows.append(f"| `{f.name}` | {s.default_text(default)} | {s.range_text()} | {s.unit or '-'} | {s.doc} |")
    return "\n".join(rows) + "\n"


#: The documents holding generated parameter tables (relative to the repository root).
DOCUMENTS = ("docs/scenes.md", "docs/fracture.md")


def _markers(table: str) -> tuple[str, str]:
    return (f"<!-- generated by `python -m ductile.params --write` from ductile.params: "
            f"[{table}] -->", f"<!-- end generated [{table}] -->")


def _constant(s: str) -> Callable[[re.Match], str]:
    """A ``re.sub`` replacement that inserts ``s`` literally (no backslash processing)."""
    return lambda _m: s


def update_markdown(text: str) -> str:
    """``text`` with every marked parameter block replaced by the current table.

    A block is the text between the two marker comments of a table
    (:func:`markdown_table`); tables whose markers are absent are skipped.
    """
    for table, cls in TABLES.items():
        begin, end = _markers(table)
        block = f"{begin}\n{markdown_table(cls)}{end}"
        text = re.sub(re.escape(begin) + r"\n.*?" + re.escape(end), _constant(block), text, flags=re.S)
    return text


def _main(argv: Sequence[str]) -> int:
    """``python -m ductile.params [--markdown | --write [FILE ...]]``.

    Print the tables, or update the marked blocks of the given files (default:
    :data:`DOCUMENTS`, run from the repository root).
    """
    if argv and argv[0] == "--write":
        for name in argv[1:] or DOCUMENTS:
            with open(name, encoding="utf-8") as fh:
                old = fh.read()
            new = update_markdown(old)
            if new != old:
                with open(name, "w", encoding="utf-8") as fh:
                    fh.write(new)
            print(f"{name}: {'updated' if new != old else 'up to date'}")
        return 0
    if argv and argv != ["--markdown"]:
        print("usage: python -m ductile.params [--markdown | --write [FILE ...]]", file=sys.stderr)
        return 2
    for table, cls in TABLES.items():
        print(f"[{table}]\n{markdown_table(cls)}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
