"""Scene files: TOML descriptions of a simulation (format: ``docs/scenes.md``).

:func:`load_scene` reads and validates a scene (a built-in name or a path)
into a :class:`Scene`; :func:`build_simulation` turns it into a
:class:`ductile.simulation.Simulation`. Unknown keys and bad values raise
:class:`SceneError` whose message names the file, the line (found by
scanning the TOML text; ``tomllib`` gives none) and the dotted key. The
checks and defaults of ``[physics]``, ``[time]``, ``[output]``, ``[fracture]``
and the contact keys of ``[[obstacle]]`` are generated from the parameter
dataclasses of :mod:`ductile.params`, which the Python API uses too, so a
value this parser accepts is never refused later.

Built-in scenes live in ``ductile/scenes/*.toml`` (:func:`builtin_scenes`).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Callable

from .errors import ConditionConflictError, MissingFileError, ParamError, SceneError
from .material import PRESETS, Material, lame_from_young
from .params import FIELDS, ContactParams, FractureParams, OutputParams, PhysicsParams, TimeParams

__all__ = ["SceneError", "Scene", "load_scene", "parse_scene", "scene_from_dict", "builtin_scenes", "build_simulation",
           "DEFAULT_SCENE", "FIELDS"]

#: The scene ``ductile run`` runs without arguments: the bar torn apart by
#: its grips (fracture on; ``bar_pull`` is the same bar without fracture).
DEFAULT_SCENE = "bar_break"

# FIELDS (the output fields, defined in ductile.params) stays importable from here.


@dataclass
class Scene:
    """A validated scene.

    Attributes
    ----------
    name : str
    path : Path or None
        The file it came from.
    data : dict
        Validated, normalised content (defaults filled in).
    raw : dict
        The TOML as parsed.
    """

    name: str
    path: Path | None
    data: dict
    raw: dict = field(repr=False)
    text: str = field(default="", repr=False)


# ---- locating keys in the TOML text ----------------------------------------------
_HDR_ARR = re.compile(r"^\[\[\s*([A-Za-z0-9_.\-]+)\s*\]\]")
_HDR = re.compile(r"^\[\s*([A-Za-z0-9_.\-]+)\s*\]")
_KEY = re.compile(r'^"?([A-Za-z0-9_\-]+)"?\s*=')


def _find_line(text: str, path: tuple) -> int | None:
    """Line number (1-based) of a key path like ``("bc", 1, "type")`` in TOML text."""
    current: tuple = ()
    counts: dict[str, int] = {}
    best = None
    for i, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        m = _HDR_ARR.match(s)
        if m:
            name = m.group(1)
            counts[name] = counts.get(name, -1) + 1
            current = (name, counts[name])
            if path[: len(current)] == current and len(path) == len(current):
                return i
            continue
        m = _HDR.match(s)
        if m:
            current = tuple(m.group(1).split("."))
            if path[: len(current)] == current:
                if len(path) == len(current):
                    return i
                best = best or i
            continue
        m = _KEY.match(s)
        if m and path[: len(current)] == current and len(path) > len(current) and path[len(current)] == m.group(1):
            return i
    return best


def _dotted(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + str(p)
    return out


class _Ctx:
    def __init__(self, source: str, text: str):
        self.source = source
        self.text = text

    def fail(self, path: tuple, msg: str) -> SceneError:
        line = _find_line(self.text, path) if self.text else None
        where = f"{self.source}:{line}" if line else self.source
        return SceneError(f"{where}: '{_dotted(path)}': {msg}")


# ---- value checks -------------------------------------------------------------------
def _num(ctx, path, v, lo=None, hi=None, lo_open=False, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ctx.fail(path, f"must be a number, got {v!r}")
    if integer and not isinstance(v, int):
        raise ctx.fail(path, f"must be an integer, got {v!r}")
    if not math.isfinite(v):
        raise ctx.fail(path, f"must be finite, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ctx.fail(path, f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise ctx.fail(path, f"must be <= {hi}, got {v!r}")
    return v


def _pos(ctx, path, v):
    return float(_num(ctx, path, v, 0, lo_open=True))


def _nonneg(ctx, path, v):
    return float(_num(ctx, path, v, 0))


def _str(ctx, path, v):
    if not isinstance(v, str):
        raise ctx.fail(path, f"must be a string, got {v!r}")
    return v


def _vec3(ctx, path, v):
    if not (isinstance(v, list) and len(v) == 3):
        raise ctx.fail(path, f"must be a list of three numbers, got {v!r}")
    return [float(_num(ctx, path, x)) for x in v]


def _choice(*options):
    def check(ctx, path, v):
        if v not in options:
            raise ctx.fail(path, f"must be one of {', '.join(map(repr, options))}, got {v!r}")
        return v
    return check


def _components(ctx, path, v):
    if isinstance(v, str):
        v = list(v)
    if not (isinstance(v, list) and v and all(c in ("x", "y", "z") for c in v)):
        raise ctx.fail(path, f"must list components among \"x\", \"y\", \"z\", got {v!r}")
    return v


def _table(ctx, path, v, schema: dict[str, Callable], required=()):
    if not isinstance(v, dict):
        raise ctx.fail(path, f"must be a table, got {v!r}")
    out = {}
    for k, val in v.items():
        if k not in schema:
            raise ctx.fail(path + (k,), f"unknown key (allowed here: {', '.join(schema)})")
        out[k] = schema[k](ctx, path + (k,), val)
    for k in required:
        if k not in v:
            raise ctx.fail(path, f"missing key '{k}'")
    return out


def _sub(schema, required=()):
    return lambda ctx, path, v: _table(ctx, path, v, schema, required)


def _generated(cls: type) -> dict[str, Callable]:
    """Per-key checks of a parameter dataclass (:mod:`ductile.params`): its metadata decides."""
    def make(key: str) -> Callable:
        def check(ctx, path, v):
            try:
                return cls.parse_value(key, v)
            except ValueError as e:
                raise ctx.fail(path, str(e)) from None
        return check
    return {f.name: make(f.name) for f in fields(cls)}


def _toughness(ctx, path, v):
    # TOML's own `inf` literal, or the string "inf": no fracture (Material's math.inf)
    if v == "inf" or (isinstance(v, float) and v == math.inf):
        return math.inf
    if isinstance(v, str):
        raise ctx.fail(path, f'must be a number >= 0 or "inf" (never fractures), got {v!r}')
    return _nonneg(ctx, path, v)


# ---- section schemas ------------------------------------------------------------------
_SCENE = {"name": _str, "description": _str}
_MESH = {
    "file": _str,
    "box": _sub({"size": _vec3, "h": _pos, "origin": _vec3}, ("size", "h")),
    "cylinder": _sub({"radius": _pos, "length": _pos, "h": _pos, "axis": _choice("x", "y", "z")},
                     ("radius", "length", "h")),
    "sphere": _sub({"radius": _pos, "h": _pos, "center": _vec3}, ("radius", "h")),
    "geo": _sub({"file": _str, "h": _pos}, ("file",)),
}
_MATERIAL = {"preset": _str, "name": _str, "lambda": _nonneg, "mu": _pos, "young": _pos, "poisson": _num,
             "phi": _nonneg, "psi": _nonneg, "density": _pos, "toughness": _toughness,
             "fracture_stress": _toughness, "fracture_energy": _toughness,
             "elastic_limit": _nonneg, "plastic_limit": _nonneg}

_PHYSICS = _generated(PhysicsParams)
_TIME = _generated(TimeParams)
_OUTPUT = _generated(OutputParams)


def _nodes(ctx, path, v):
    sel = _table(ctx, path, v, {"group": _str,
                                "box": _sub({"lo": _vec3, "hi": _vec3, "tol": _nonneg}, ("lo", "hi")),
                                "plane": _sub({"point": _vec3, "normal": _vec3, "tol": _nonneg},
                                              ("point", "normal"))})
    if len(sel) != 1:
        raise ctx.fail(path, "give exactly one of group, box, plane")
    return sel


_SINE = _sub({"axis": _choice("x", "y", "z"), "wavenumber": _num, "origin": _num}, ("wavenumber",))
_BC_KEYS = {
    "fixed": {"components", "until"},
    "velocity": {"value", "ramp_time", "components", "until"},
    "displacement": {"value", "ramp_time", "frequency", "components", "until"},
    "rotation": {"axis", "point", "angular_velocity", "angle", "ramp_time", "until"},
    "initial_velocity": {"value", "sine"},
    "traction": {"value", "ramp_time"},
}
_BC = {"name": _str, "type": _choice(*_BC_KEYS), "nodes": _nodes, "components": _components, "value": _vec3,
       "ramp_time": _nonneg, "frequency": _nonneg, "sine": _SINE, "until": _nonneg,
       "axis": _vec3, "point": _vec3, "angular_velocity": _num, "angle": _num}


def _bc(ctx, path, v):
    out = _table(ctx, path, v, _BC, ("type", "nodes"))
    allowed = _BC_KEYS[out["type"]] | {"name", "type", "nodes"}
    for k in out:
        if k not in allowed:
            raise ctx.fail(path + (k,), f"not allowed for type {out['type']!r} "
                                        f"(allowed: {', '.join(sorted(allowed))})")
    if out["type"] in ("velocity", "displacement", "traction") and "value" not in out:
        raise ctx.fail(path, f"type {out['type']!r} needs 'value'")
    if out["type"] == "rotation":
        if "axis" not in out:
            raise ctx.fail(path, "type 'rotation' needs 'axis'")
        if ("angular_velocity" in out) == ("angle" in out):
            raise ctx.fail(path, "type 'rotation' needs exactly one of 'angular_velocity' [rad/s] and 'angle' [rad]")
    return out


def _path(ctx, path, v):
    ok = isinstance(v, list) and len(v) >= 2 and all(isinstance(r, list) and len(r) == 4 for r in v)
    if not ok:
        raise ctx.fail(path, "must be a list of at least two [t, x, y, z] rows")
    rows = [[float(_num(ctx, path, x)) for x in r] for r in v]
    if any(b[0] <= a[0] for a, b in zip(rows, rows[1:])):
        raise ctx.fail(path, "times must increase")
    return rows


_OBST_KEYS = {"plane": {"point", "normal"}, "sphere": {"radius", "center", "velocity", "path"}}
_OBST = {"name": _str, "type": _choice(*_OBST_KEYS), "point": _vec3, "normal": _vec3, "radius": _pos,
         "center": _vec3, "velocity": _vec3, "path": _path, **_generated(ContactParams)}
_LAW = tuple(f.name for f in fields(ContactParams))


def _obstacle(ctx, path, v):
    out = _table(ctx, path, v, _OBST, ("type",))
    allowed = _OBST_KEYS[out["type"]] | {"name", "type", *_LAW}
    for k in out:
        if k not in allowed:
            raise ctx.fail(path + (k,), f"not allowed for type {out['type']!r} "
                                        f"(allowed: {', '.join(sorted(allowed))})")
    if out["type"] == "sphere" and "radius" not in out:
        raise ctx.fail(path, "a sphere needs 'radius'")
    if out["type"] == "sphere" and "path" in out and ("center" in out or "velocity" in out):
        raise ctx.fail(path, "give 'path' or 'center'/'velocity', not both")
    return out


_FRACTURE = _generated(FractureParams)


def _list_of(check):
    def f(ctx, path, v):
        if not isinstance(v, list):
            raise ctx.fail(path, "must be an array of tables ([[...]])")
        return [check(ctx, path + (i,), x) for i, x in enumerate(v)]
    return f


_TOP = {"scene": _sub(_SCENE), "mesh": _sub(_MESH), "material": _sub(_MATERIAL), "physics": _sub(_PHYSICS),
        "time": _sub(_TIME), "output": _sub(_OUTPUT), "bc": _list_of(_bc), "obstacle": _list_of(_obstacle),
        "fracture": _sub(_FRACTURE)}

#: Characters a run name may not contain (it names the folder ``runs/<name>``).
_NAME_FORBIDDEN = re.compile(r"[/\\\x00-\x1f]")


def parse_scene(text: str, source: str = "<scene>", base: Path | None = None) -> Scene:
    """Parse and validate scene TOML text.

    Parameters
    ----------
    text : str
    source : str
        Name used in error messages (the file path).
    base : Path, optional
        Folder that relative mesh paths are resolved against.

    Raises
    ------
    SceneError
    """
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark is not part of the TOML
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{source}: not valid TOML: {e}") from None
    return scene_from_dict(raw, source, base, text)


def scene_from_dict(raw: dict, source: str = "<scene>", base: Path | None = None, text: str = "") -> Scene:
    """Validate an already parsed scene (a dict shaped like the TOML) into a :class:`Scene`.

    Parameters
    ----------
    raw : dict
        The scene as ``tomllib`` would parse it (e.g. a scene with overrides applied).
    source : str
        Name used in error messages.
    base : Path, optional
        Folder that relative mesh paths are resolved against.
    text : str
        The TOML text, if any: error messages then carry line numbers.

    Raises
    ------
    SceneError
    """
    ctx = _Ctx(source, text)
    data = _table(ctx, (), raw, _TOP, ("mesh", "material"))
    mesh = data["mesh"]
    if len(mesh) != 1:
        raise ctx.fail(("mesh",), "give exactly one of file, box, cylinder, sphere, geo")
    mat = data["material"]
    if "preset" in mat and mat["preset"] not in PRESETS:
        raise ctx.fail(("material", "preset"), f"unknown preset (known: {', '.join(sorted(PRESETS))})")
    if ("young" in mat or "poisson" in mat) and ("lambda" in mat or "mu" in mat):
        raise ctx.fail(("material",), "give young/poisson or lambda/mu, not both")
    if ("young" in mat) != ("poisson" in mat):
        raise ctx.fail(("material",), "young and poisson go together")
    if "preset" not in mat and not ({"lambda", "mu"} <= set(mat) or "young" in mat):
        raise ctx.fail(("material",), "needs a preset, lambda and mu, or young and poisson")
    try:
        data["material_object"] = _material(mat)
    except ValueError as e:
        raise ctx.fail(("material",), str(e)) from None
    data.update(_parameters(ctx, data, raw))
    data.setdefault("bc", [])
    data.setdefault("obstacle", [])
    data.setdefault("scene", {})
    name = _run_name(ctx, data["scene"].get("name"), source)
    data["scene"]["name"] = name
    data["base"] = str(base) if base is not None else None
    return Scene(name, Path(source) if source != "<scene>" else None, data, raw, text)


def _parameters(ctx: _Ctx, data: dict, raw: dict) -> dict[str, dict]:
    """The ``[physics]``, ``[time]``, ``[output]``, ``[fracture]`` tables with defaults filled in.

    Defaults come from the parameter dataclasses (:mod:`ductile.params`);
    the values were checked key by key already. Cross-key rules: the two
    fracture switches agree, and no switch is on that the material makes a
    no-op.
    """
    ph, fr = dict(data.get("physics", {})), dict(data.get("fracture", {}))
    if "fracture" in ph and "enabled" in fr and fr["enabled"] != ph["fracture"]:
        raise ctx.fail(("physics", "fracture"), "disagrees with fracture.enabled")
    enabled = ph.get("fracture", fr.get("enabled", False))
    ph["fracture"] = fr["enabled"] = enabled
    out = {}
    for sec, cls, given in (("physics", PhysicsParams, ph), ("time", TimeParams, data.get("time", {})),
                            ("output", OutputParams, data.get("output", {})), ("fracture", FractureParams, fr)):
        try:
            out[sec] = cls(**given).as_dict()
        except ParamError as e:  # not expected: every key was checked on its own
            raise ctx.fail((sec, e.key), e.reason) from None
    for key, reason in PhysicsParams(**out["physics"]).switches_that_do_nothing(data["material_object"],
                                                                                out["fracture"]["criterion"]):
        where = ("physics", key) if key in raw.get("physics", {}) else ("fracture", "enabled")
        raise ctx.fail(where, reason)
    return out


def plain_name_problem(name: str, folder: str = "runs") -> str | None:
    """Why ``name`` cannot name the folder ``<folder>/<name>`` (a path, ``.``, ``..``, empty), or None.

    The rule of run names (``[scene] name``) and sweep names (``[sweep] name``):
    a plain file name, so that the folder it names stays inside ``folder``.
    """
    bad = (not name.strip() or name in (".", "..") or _NAME_FORBIDDEN.search(name)
           or (os.altsep and os.altsep in name))
    if not bad:
        return None
    what = "sweep directory" if folder == "sweeps" else "run directory"
    return (f"must be a plain file name (no '/' or '\\', not '.' or '..', not empty; it names the {what} "
            f"{folder}/<name>), got {name!r}")


def _run_name(ctx: _Ctx, given: str | None, source: str) -> str:
    """The run's name: ``[scene] name`` or the file's stem, checked to be a plain file name."""
    name = given if given is not None else (Path(source).stem if source != "<scene>" else "scene")
    why = plain_name_problem(name)
    if why:
        if given is not None:
            raise ctx.fail(("scene", "name"), why)
        raise SceneError(f"{ctx.source}: the run name taken from the file name {why}; give [scene] name")
    return name


def _material(mat: dict) -> Material:
    kw = {k: v for k, v in mat.items() if k not in ("preset", "young", "poisson", "name")}
    if "lambda" in kw:
        kw["lam"] = kw.pop("lambda")
    if "young" in mat:
        kw["lam"], kw["mu"] = lame_from_young(mat["young"], mat["poisson"])
    if "preset" in mat:
        m = PRESETS[mat["preset"]]
        m = m.with_(**kw) if kw else m
        if kw:
            m = m.with_(name=mat.get("name", f"{m.name}*"))
    else:
        m = Material(**kw, name=mat.get("name", "custom"))
    if "name" in mat:
        m = m.with_(name=mat["name"])
    return m


def _scene_dir():
    return resources.files("ductile") / "scenes"


def builtin_scenes() -> dict[str, str]:
    """Built-in scene names and their one-line descriptions."""
    out = {}
    for f in sorted(_scene_dir().iterdir(), key=lambda p: p.name):
        if f.name.endswith(".toml"):
            try:
                raw = tomllib.loads(f.read_text())
                out[f.name[:-5]] = raw.get("scene", {}).get("description", "").strip().splitlines()[0:1]
                out[f.name[:-5]] = out[f.name[:-5]][0] if out[f.name[:-5]] else ""
            except tomllib.TOMLDecodeError:
                out[f.name[:-5]] = "(invalid TOML)"
    return out


def _read_text(p: Path) -> str:
    """A scene file's text: UTF-8 (a byte-order mark allowed), else a SceneError naming file and line."""
    data = p.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise SceneError(f"{p}:{line}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start}); "
                         f"save the scene as UTF-8") from None


def load_scene(scene: str | os.PathLike) -> Scene:
    """Load a scene: a built-in name (see :func:`builtin_scenes`) or a ``.toml`` path.

    Raises
    ------
    SceneError, MissingFileError
    """
    s = str(scene)
    p = Path(s)
    if p.suffix == ".toml" or os.sep in s or p.is_file():
        if not p.is_file():
            raise MissingFileError(f"no such scene file: {p}")
        return parse_scene(_read_text(p), str(p), p.parent)
    f = _scene_dir() / f"{s}.toml"
    if not f.is_file():
        raise SceneError(f"unknown scene '{s}' (built-in: {', '.join(builtin_scenes())}; or give a .toml path)")
    # relative mesh paths of a built-in scene resolve in the package's scene folder
    # (notched_bar_fracture.toml uses notched_bar.geo beside it)
    sc = parse_scene(f.read_text(encoding="utf-8"), f"{s}.toml (built-in)", f.parent)
    sc.path = Path(str(f))
    return sc


def _load_mesh(mesh: dict, base: str | None):
    from . import meshing
    from .io import read_mesh

    def resolve(f: str) -> Path:
        p = Path(f)
        if not p.is_absolute() and base is not None:
            p = Path(base) / p
        return p

    if "file" in mesh:
        return read_mesh(resolve(mesh["file"]))
    if "box" in mesh:
        b = mesh["box"]
        return meshing.box(b["size"], b["h"], b.get("origin", (0.0, 0.0, 0.0)))
    if "cylinder" in mesh:
        c = mesh["cylinder"]
        return meshing.cylinder(c["radius"], c["length"], c["h"], axis="xyz".index(c.get("axis", "x")))
    if "sphere" in mesh:
        s = mesh["sphere"]
        return meshing.sphere(s["radius"], s["h"], s.get("center", (0.0, 0.0, 0.0)))
    g = mesh["geo"]
    return meshing.from_geo(resolve(g["file"]), g.get("h"))


def _selection(nodes: dict):
    from .loads import Box, Group, PlaneSide

    if "group" in nodes:
        return Group(nodes["group"])
    if "box" in nodes:
        b = nodes["box"]
        return Box(b["lo"], b["hi"], b.get("tol", 1e-9))
    p = nodes["plane"]
    return PlaneSide(p["point"], p["normal"], p.get("tol", 1e-9))


def build_simulation(scene: Scene | str | os.PathLike, mesh=None, **overrides: Any):
    """Build the :class:`~ductile.simulation.Simulation` a scene describes.

    Parameters
    ----------
    scene : Scene, str or path
        A parsed scene, a built-in scene name or a ``.toml`` path
        (read with :func:`load_scene`).
    mesh : TetMesh, optional
        Use this mesh instead of the scene's (e.g. a refinement study).
    **overrides
        Constructor arguments of :class:`Simulation` that replace the scene's.
    """
    from . import loads
    from .contact import HalfSpace, Sphere
    from .simulation import Simulation

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    d = scene.data
    mesh = _load_mesh(d["mesh"], d["base"]) if mesh is None else mesh
    conds: list[loads.Condition] = []
    for i, b in enumerate(d["bc"]):
        sel = _selection(b["nodes"])
        name = b.get("name", "")
        kind = b["type"]
        try:
            if kind == "fixed":
                conds.append(loads.Fixed(sel, name, components=b.get("components"), until=b.get("until", math.inf)))
            elif kind == "velocity":
                conds.append(loads.PrescribedVelocity(sel, name, value=b["value"], ramp_time=b.get("ramp_time", 0.0),
                                                      components=b.get("components"),
                                                      until=b.get("until", math.inf)))
            elif kind == "displacement":
                conds.append(loads.PrescribedDisplacement(sel, name, value=b["value"],
                                                          ramp_time=b.get("ramp_time", 0.0),
                                                          frequency=b.get("frequency", 0.0),
                                                          components=b.get("components"),
                                                          until=b.get("until", math.inf)))
            elif kind == "rotation":
                conds.append(loads.PrescribedRotation(sel, name, axis=b["axis"], point=b.get("point", [0.0, 0.0, 0.0]),
                                                      angular_velocity=b.get("angular_velocity"),
                                                      angle=b.get("angle"), ramp_time=b.get("ramp_time", 0.0),
                                                      until=b.get("until", math.inf)))
            elif kind == "initial_velocity":
                conds.append(loads.InitialVelocity(sel, name, value=b.get("value", [0.0, 0.0, 0.0]),
                                                   sine=b.get("sine")))
            else:
                conds.append(loads.Traction(sel, name, value=b["value"], ramp_time=b.get("ramp_time", 0.0)))
        except ValueError as e:
            raise _Ctx(str(scene.path or scene.name), scene.text).fail(("bc", i), str(e)) from None
    obstacles: list[HalfSpace | Sphere] = []
    for i, o in enumerate(d["obstacle"]):
        law = {k: o[k] for k in _LAW if k in o}
        if o["type"] == "plane":
            obstacles.append(HalfSpace(o.get("point", [0.0, 0.0, 0.0]), o.get("normal", [0.0, 0.0, 1.0]),
                                       name=o.get("name", f"plane{i}"), **law))
        else:
            obstacles.append(Sphere(o["radius"], o.get("center", [0.0, 0.0, 0.0]), o.get("velocity", [0.0, 0.0, 0.0]),
                                    o.get("path"), name=o.get("name", f"sphere{i}"), **law))
    ph, tm = d["physics"], d["time"]
    fr = d["fracture"]
    kw = dict(conditions=conds, obstacles=obstacles, gravity=ph["gravity"], damping=ph["damping"],
              viscosity=ph.get("viscosity"), plasticity=ph.get("plasticity"), contact=ph["contact"],
              backend=ph.get("backend"),
              fracture=fr if fr.get("enabled") else None, integrator=tm["integrator"], dt=tm["dt"],
              safety=tm["safety"], duration=tm["duration"], frames=tm["frames"], name=scene.name,
              scene={"name": scene.name, "source": str(scene.path) if scene.path else None, "content": scene.raw})
    kw.update(overrides)
    where = str(scene.path or scene.name)
    try:
        sim = Simulation(mesh, d["material_object"], **kw)
    except KeyError as e:  # unknown node-set group
        raise SceneError(f"{where}: {e.args[0] if e.args else e}") from None
    except ConditionConflictError as e:
        raise _Ctx(where, scene.text).fail(("bc", e.second), str(e)) from None
    except ParamError as e:  # only an override can be bad: the scene's own values were checked
        raise SceneError(f"{where}: override '{e.key}': {e.reason}") from None
    sim.output = d["output"]  # type: ignore[attr-defined]
    return sim
