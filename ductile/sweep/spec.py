"""Sweep files: parsing and strict validation (format: ``docs/sweeps.md``).

A sweep file is TOML::

    [sweep]
    name = "bar_h"                 # default: the file name
    scene = "vibrating_bar"        # built-in scene name or .toml path (relative to this file)

    [set]                          # overrides applied to every case
    "output.vtu" = false

    [grid]                         # product of every list
    "mesh.box.h" = [0.05, 0.035]
    "time.integrator" = ["euler", "verlet"]

    [zip]                          # lists of one length, taken together
    "fracture.snap" = [0.05, 0.1]
    "fracture.min_quality" = [0.003, 0.01]

    [results]
    collect = ["steps", "energies.final.kinetic"]   # summary.json keys by dotted path
    derived = ["fragments", "crack_area"]           # see DERIVED

Override keys are dotted paths into the scene (``bc[1].value`` indexes an
array of tables). Every case's scene is validated with the scene rules
before anything runs; errors name the sweep file, the line and the key the
same way scene errors do (``sweep.toml:7: 'grid."mesh.box.h"': ...``).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import math
import re
import sys
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from ..errors import InputError, MissingFileError, SceneError, SweepError, UnknownNameError
from ..scene import Scene, load_scene, plain_name_problem, scene_from_dict

__all__ = ["SweepError", "SweepSpec", "Case", "DERIVED", "DEFAULT_MAX_CASES", "parse_sweep", "load_sweep",
           "parse_key", "apply_overrides", "scene_hash", "scene_toml", "count_cases"]

#: Default bound on the number of cases of a sweep (``--max-cases``): above it a sweep file is refused
#: before its cases are expanded (validation takes about a millisecond per case, and every case is a run).
DEFAULT_MAX_CASES = 100_000

#: Derived quantities ``[results] derived`` may name, with their meaning.
DERIVED = {
    "fragments": "fragment count at the end (summary fracture.fragments; empty when fracture is off)",
    "crack_area": "crack area, rest configuration, one side [m^2] (fracture.crack.area; empty without fracture)",
    "first_fracture_time": "simulated time of the first split [s] (empty when nothing split)",
    "energy_balance": "change of the energy balance from the first to the last record [J] (0 = conserved)",
    "wall_time": "wall time of the simulation loop [s] (summary wall_time; the table's case_wall_time "
                 "adds meshing and writing)",
}

#: Table columns the sweep itself writes (overrides and results must not reuse them).
FIXED_COLUMNS = ("case", "case_wall_time", "status", "exit_status", "error", "host", "worker", "resumed",
                 "scene_hash", "run_dir")


@dataclass(frozen=True, slots=True)
class Case:
    """One case of a sweep: its index, its overrides and its fully resolved scene.

    Attributes
    ----------
    index : int
    overrides : dict
        Dotted key -> value, in the sweep file's order (``[set]`` excluded).
    common : dict
        The base scene as parsed TOML with ``[set]`` applied (shared by every
        case of a sweep; :attr:`raw` adds this case's overrides).
    source : str
        Where the base scene came from (for messages and ``summary.json``).
    base : str or None
        Folder relative mesh paths resolve against.
    scene_hash : str
        :func:`scene_hash` of the resolved scene.
    """

    index: int
    overrides: dict
    common: dict = field(repr=False, compare=False)
    source: str
    base: str | None
    scene_hash: str

    @property
    def raw(self) -> dict:
        """The scene as parsed TOML with every override applied (a fresh copy)."""
        return apply_overrides(self.common, self.overrides)

    @property
    def case_id(self) -> str:
        """Folder name of the case's run directory under ``SWEEP_DIR/cases/``."""
        return f"{self.index:04d}"

    def scene(self) -> Scene:
        """The validated scene of this case."""
        return scene_from_dict(self.raw, self.source, Path(self.base) if self.base else None)


@dataclass
class SweepSpec:
    """A validated sweep file.

    Attributes
    ----------
    name : str
    path : Path or None
    text : str
        The sweep file's TOML text.
    scene_source : str
        The base scene as named in the file.
    set : dict
        Overrides of every case.
    grid : dict
        Dotted key -> list of values (product).
    zip : dict
        Dotted key -> list of values (taken together).
    collect : list of str
        summary.json dotted paths.
    derived : list of str
        Names from :data:`DERIVED`.
    cases : list of Case
    """

    name: str
    path: Path | None
    text: str
    scene_source: str
    set: dict
    grid: dict
    zip: dict
    collect: list
    derived: list
    cases: list

    @property
    def parameters(self) -> list[str]:
        """Columns of the varied overrides (grid, then zip)."""
        return list(self.grid) + list(self.zip)

    @property
    def results(self) -> list[str]:
        """Columns of the collected results (collect, then derived)."""
        return list(self.collect) + list(self.derived)


# ---- dotted keys ------------------------------------------------------------------------------
_PART = re.compile(r"^([A-Za-z0-9_\-]+)((?:\[\d+\])*)$")


def parse_key(key: str) -> tuple:
    """``"bc[1].value"`` -> ``("bc", 1, "value")``.

    Raises
    ------
    InputError
        For an empty part or a malformed index.
    """
    out: list = []
    for part in key.split("."):
        m = _PART.match(part)
        if not m:
            raise InputError(f"malformed dotted key {key!r} (parts are names, optionally indexed: bc[1].value)")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(out)


def apply_overrides(raw: dict, overrides: dict[str, Any]) -> dict:
    """A deep copy of ``raw`` with each dotted key set to its value.

    Missing tables on the way are created (``fracture.snap`` on a scene
    without ``[fracture]``); array indices must exist.

    Raises
    ------
    UnknownNameError
        Naming the key whose path cannot be followed.
    """
    out = copy.deepcopy(raw)
    for key, value in overrides.items():
        path = parse_key(key)
        node: Any = out
        for i, p in enumerate(path[:-1]):
            nxt = path[i + 1]
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    raise UnknownNameError(f"{key!r}: the scene has no element {p} here "
                                   f"({len(node) if isinstance(node, list) else 0} present)")
                node = node[p]
                continue
            if not isinstance(node, dict):
                raise UnknownNameError(f"{key!r}: {p!r} is not inside a table")
            if p not in node:
                if isinstance(nxt, int):
                    raise UnknownNameError(f"{key!r}: the scene has no array {p!r}")
                node[p] = {}
            node = node[p]
        last = path[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise UnknownNameError(f"{key!r}: the scene has no element {last} here")
        elif not isinstance(node, dict):
            raise UnknownNameError(f"{key!r}: {path[-2]!r} is not a table")
        node[last] = copy.deepcopy(value)
    return out


def scene_hash(scene: Scene) -> str:
    """SHA-256 of the fully resolved scene (defaults filled in, overrides applied).

    The material enters by its resolved constants; a mesh or ``.geo`` file
    by its content (so the hash does not depend on where the sweep
    directory is mounted).
    """
    d = {k: v for k, v in scene.data.items() if k not in ("material_object", "base")}
    d["material_object"] = asdict(scene.data["material_object"])
    for kind in ("file", "geo"):
        m = scene.data["mesh"].get(kind)
        if m is not None:
            f = Path(m if kind == "file" else m["file"])
            if not f.is_absolute() and scene.data["base"]:
                f = Path(scene.data["base"]) / f
            d["mesh_content_sha256"] = _file_sha256(str(f.resolve()), *_stamp(f)) if f.is_file() else None
    text = json.dumps(d, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _stamp(f: Path) -> tuple[int, int]:
    st = f.stat()
    return st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=64)
def _file_sha256(path: str, mtime_ns: int, size: int) -> str:
    """SHA-256 of a file's content (cached by path, modification time and size: a sweep's cases share one mesh)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else "inf" if v > 0 else "-inf")
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML spelling for {type(v).__name__}")


def scene_toml(raw: dict) -> str | None:
    """TOML text of a parsed scene (one line per top-level table, inline tables), or None.

    The text is checked to parse back to ``raw`` exactly; a value it cannot
    spell (a NaN, a date) gives None. A case's run directory records this
    text, so that ``--resume`` can rebuild the case's scene from it.
    """
    try:
        text = "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in raw.items())
        return text if tomllib.loads(text) == raw else None
    except (TypeError, tomllib.TOMLDecodeError):
        return None


# ---- locating keys in the sweep text ----------------------------------------------------------
def _find_line(text: str, table: str, key: str | None = None) -> int | None:
    """Line (1-based) of ``key`` in ``[table]`` (quoted or bare dotted key), or of the header."""
    current = None
    header = None
    for i, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        m = re.match(r"^\[\s*([A-Za-z0-9_.\-]+)\s*\]", s)
        if m:
            current = m.group(1)
            if current == table:
                header = i
                if key is None:
                    return i
            continue
        if current == table and key is not None:
            m = re.match(r'^(?:"([^"]+)"|([A-Za-z0-9_.\-\[\] ]+?))\s*=', s)
            if m and (m.group(1) or m.group(2).replace(" ", "")) == key:
                return i
    return header


class _Ctx:
    def __init__(self, source: str, text: str):
        self.source, self.text = source, text

    def fail(self, table: str, key: str | None, msg: str) -> SweepError:
        line = _find_line(self.text, table, key) if self.text else None
        where = f"{self.source}:{line}" if line else self.source
        what = table if key is None else (f'{table}."{key}"' if "." in key or "[" in key else f"{table}.{key}")
        return SweepError(f"{where}: '{what}': {msg}")


def _flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables to dotted keys (``mesh.box.h = [..]`` unquoted parses as nested tables).

    A quoted dotted key (``"bc[0].nodes" = { group = "xmin" }``) is a whole
    path already: its value replaces the scene's as it is.
    """
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and "." not in k and "[" not in k:
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


#: Top-level tables and the keys they allow (None: any dotted override key).
_TOP: dict[str, tuple[str, ...] | None] = {
    "sweep": ("name", "scene", "description"), "set": None, "grid": None, "zip": None,
    "results": ("collect", "derived")}


def _check_keys(ctx: _Ctx, table: str, d: dict) -> dict:
    flat = _flatten(d)
    for k in flat:
        try:
            parse_key(k)
        except ValueError as e:
            raise ctx.fail(table, k, str(e)) from None
    return flat


def _lists(ctx: _Ctx, table: str, d: dict) -> dict:
    flat = _check_keys(ctx, table, d)
    for k, v in flat.items():
        if not isinstance(v, list) or not v:
            raise ctx.fail(table, k, f"must be a non-empty list of values, got {v!r}")
    return flat


def _strings(ctx: _Ctx, key: str, v: Any) -> list:
    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        raise ctx.fail("results", key, f"must be a list of strings, got {v!r}")
    if len(set(v)) != len(v):
        raise ctx.fail("results", key, "lists a name twice")
    return v


def _layout(ctx: _Ctx, raw: dict) -> dict:
    """Check the top-level tables and the keys of ``[sweep]`` and ``[results]``; returns ``[sweep]``."""
    for k, v in raw.items():
        if k not in _TOP:
            raise ctx.fail(k, None, f"unknown table (allowed: {', '.join(f'[{t}]' for t in _TOP)})")
        if not isinstance(v, dict):
            raise ctx.fail(k, None, f"must be a table, got {v!r}")
        allowed = _TOP[k]
        if allowed is not None:
            for kk in v:
                if kk not in allowed:
                    raise ctx.fail(k, kk, f"unknown key (allowed here: {', '.join(allowed)})")
    sw = raw.get("sweep", {})
    if "scene" not in sw:
        raise ctx.fail("sweep", None, "missing key 'scene' (a built-in scene name or a .toml path)")
    for k in ("name", "scene", "description"):
        if k in sw and not isinstance(sw[k], str):
            raise ctx.fail("sweep", k, f"must be a string, got {sw[k]!r}")
    return sw


def _overrides(ctx: _Ctx, raw: dict) -> dict:
    """``[set]``, ``[grid]``, ``[zip]`` flattened to dotted keys; a key in one table only, zip lists of one length."""
    out = {"set": _check_keys(ctx, "set", raw.get("set", {})),
           "grid": _lists(ctx, "grid", raw.get("grid", {})), "zip": _lists(ctx, "zip", raw.get("zip", {}))}
    seen: dict[str, str] = {}
    for t in ("set", "grid", "zip"):
        for k in out[t]:
            if k in seen:
                raise ctx.fail(t, k, f"also given in [{seen[k]}]")
            seen[k] = t
    lens = {len(v) for v in out["zip"].values()}
    if len(lens) > 1:
        k = next(k for k, v in out["zip"].items() if len(v) != len(next(iter(out["zip"].values()))))
        raise ctx.fail("zip", k, f"lists in [zip] must have one length, got {sorted(lens)}")
    return out


def _results(ctx: _Ctx, raw: dict, params: list[str]) -> dict:
    """``[results]``: collect paths and derived names, and columns that do not clash."""
    res = raw.get("results", {})
    out = {"collect": _strings(ctx, "collect", res.get("collect", [])),
           "derived": _strings(ctx, "derived", res.get("derived", []))}
    for k in out["collect"]:
        try:
            parse_key(k)
        except ValueError as e:
            raise ctx.fail("results", "collect", str(e)) from None
    for k in out["derived"]:
        if k not in DERIVED:
            raise ctx.fail("results", "derived", f"unknown derived quantity {k!r} (known: {', '.join(DERIVED)})")
    if not out["collect"] and not out["derived"]:
        raise ctx.fail("results", None, "name at least one result (collect or derived)")
    cols = params + out["collect"] + out["derived"]
    for c in cols:
        if c in FIXED_COLUMNS or cols.count(c) > 1:
            raise ctx.fail("results", None, f"column {c!r} appears twice in the table (parameters, results and "
                                            f"{', '.join(FIXED_COLUMNS)} must differ)")
    return out


def _sections(ctx: _Ctx, raw: dict) -> dict:
    """Check the whole layout and return the sections, flattened."""
    out = {"sweep": _layout(ctx, raw), **_overrides(ctx, raw)}
    out.update(_results(ctx, raw, list(out["grid"]) + list(out["zip"])))
    return out


def count_cases(grid: dict, zipped: dict) -> int:
    """Number of cases: the product of the grid list lengths times the zip length (without expanding them)."""
    n = math.prod(len(v) for v in grid.values())
    return n * (len(next(iter(zipped.values()))) if zipped else 1)


def _expand(grid: dict, zipped: dict) -> Iterator[dict]:
    """Case overrides, one at a time: the product of the grid lists times the zipped rows."""
    gk = list(grid)
    n = len(next(iter(zipped.values()))) if zipped else 0
    for combo in itertools.product(*grid.values()):
        g = dict(zip(gk, combo))
        if not zipped:
            yield g
        for i in range(n):
            yield {**g, **{k: v[i] for k, v in zipped.items()}}


def _table_of(key: str, sec: dict) -> str:
    return next((t for t in ("grid", "zip", "set") if key in sec[t]), "set")


def parse_sweep(text: str, source: str = "<sweep>", base: Path | None = None, *,
                max_cases: int = DEFAULT_MAX_CASES, progress: bool = False,
                log: Callable[[str], None] | None = None) -> SweepSpec:
    """Parse and validate sweep TOML text; every case's scene is validated too.

    The number of cases is known (and given to ``log``) before any case is
    expanded; the cases are then expanded and validated one at a time (a
    tqdm bar on stderr with ``progress``, shown after half a second).

    Parameters
    ----------
    text : str
    source : str
        Name used in error messages (the file path).
    base : Path, optional
        Folder a relative scene path is resolved against.
    max_cases : int
        Refuse a sweep of more cases (``0``: no limit).
    progress : bool
        Progress bar over the validation.
    log : callable, optional
        Receives the one-line count of cases before validation starts.

    Raises
    ------
    SweepError
    """
    ctx = _Ctx(source, text)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: not valid TOML: {e}") from None
    sec = _sections(ctx, raw)
    sw = sec["sweep"]
    name = _sweep_name(ctx, sw, source)
    n = count_cases(sec["grid"], sec["zip"])
    shape = " x ".join([str(len(v)) for v in sec["grid"].values()] + ([str(len(next(iter(sec["zip"].values()))))
                                                                        + " zipped"] if sec["zip"] else []))
    if log is not None:
        log(f"sweep {name}: {n} cases ({shape or 'no grid or zip'})")
    if max_cases < 0:
        raise SweepError(f"--max-cases must be >= 0 (0: no limit), got {max_cases}")
    if max_cases and n > max_cases:
        raise ctx.fail("grid" if sec["grid"] else "zip", None,
                       f"the sweep has {n:,} cases ({shape}), over --max-cases {max_cases:,}: split it, or pass "
                       f"--max-cases 0 (max_cases=0) to validate and run it anyway")
    scene, label = _base_scene(ctx, sw["scene"], base)
    common = _apply_set(ctx, scene.raw, sec["set"])
    scene_base = Path(scene.data["base"]) if scene.data["base"] else None
    cases = []
    from tqdm import tqdm

    with tqdm(total=n, unit="case", desc="validating", disable=not progress, delay=0.5, file=sys.stderr,
              dynamic_ncols=True) as bar:
        for i, ov in enumerate(_expand(sec["grid"], sec["zip"])):
            sc = _case_scene(ctx, sec, common, ov, i, label, scene_base)
            cases.append(Case(i, ov, common, label, sc.data["base"], scene_hash(sc)))
            bar.update(1)
    return SweepSpec(name, Path(source) if source != "<sweep>" else None, text, sw["scene"], sec["set"],
                     sec["grid"], sec["zip"], sec["collect"], sec["derived"], cases)


def _sweep_name(ctx: _Ctx, sw: dict, source: str) -> str:
    """``[sweep] name`` or the file's stem, a plain file name (the rule of run names)."""
    given = sw.get("name")
    name = given or (Path(source).stem if source != "<sweep>" else "sweep")
    why = plain_name_problem(name, "sweeps")
    if why:
        if given:
            raise ctx.fail("sweep", "name", why)
        raise SweepError(f"{ctx.source}: the sweep name taken from the file name {why}; give [sweep] name")
    return name


def _base_scene(ctx: _Ctx, src: str, base: Path | None) -> tuple[Scene, str]:
    """The base scene and its label in messages (as scene errors name it)."""
    p = Path(src)
    is_path = p.suffix == ".toml" or "/" in src
    if base is not None and is_path and not p.is_absolute():
        p = base / p
        src = str(p)
    try:
        scene = load_scene(src)
    except (SceneError, FileNotFoundError) as e:
        raise ctx.fail("sweep", "scene", str(e)) from None
    return scene, (src if is_path else f"{src}.toml (built-in)")


def _apply_set(ctx: _Ctx, raw: dict, overrides: dict) -> dict:
    """The base scene with ``[set]`` applied, key by key (an error names the key that failed)."""
    out = raw
    for k, v in overrides.items():
        try:
            out = apply_overrides(out, {k: v})
        except KeyError as e:
            raise ctx.fail("set", k, e.args[0]) from None
    return out if overrides else copy.deepcopy(raw)


def _case_scene(ctx: _Ctx, sec: dict, common: dict, ov: dict, i: int, label: str, base: Path | None) -> Scene:
    """The validated scene of case ``i`` (errors name the table, line and key of the override at fault)."""
    try:
        r = apply_overrides(common, ov)
    except KeyError:
        r = common
        for k, v in ov.items():  # again key by key, to name the one that fails
            try:
                r = apply_overrides(r, {k: v})
            except KeyError as e:
                raise ctx.fail(_table_of(k, sec), k, e.args[0]) from None
    try:
        return scene_from_dict(r, label, base)
    except SceneError as e:
        bad = _culprit(str(e), {**sec["set"], **ov})
        tab = _table_of(bad, sec) if bad else "sweep"
        shown = f" = {ov[bad]!r}" if bad in ov else ""
        raise ctx.fail(tab, bad if bad else "scene", f"case {i}{shown}: {e}") from None


def _culprit(message: str, overrides: dict) -> str | None:
    """The override a scene error is about (its dotted key names the same path), if any."""
    m = re.search(r"'([^']+)': ", message)
    if not m:
        return None
    where = m.group(1)
    best = None
    for k in overrides:
        kk = re.sub(r"\.(\d+)", r"[\1]", k)  # same spelling as the scene's messages
        if where == kk or where.startswith(kk + ".") or where.startswith(kk + "[") or kk.startswith(where):
            if best is None or len(kk) > len(best):
                best = k
    return best


def load_sweep(path: str | Path, **kw: Any) -> SweepSpec:
    """Load and validate a sweep file (keywords: those of :func:`parse_sweep`).

    Raises
    ------
    SweepError, MissingFileError
    """
    p = Path(path)
    if not p.is_file():
        raise MissingFileError(f"no such sweep file: {p}")
    return parse_sweep(p.read_text(), str(p), p.parent, **kw)
