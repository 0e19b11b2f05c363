"""Every error ``ductile`` raises on purpose is a :class:`ductile.errors.DuctileError`.

The source of ``ductile/`` is parsed and every ``raise`` of a bare built-in
exception class (``raise ValueError(...)``, ``raise KeyError``) is an
offender unless the allow-list below names its file, function and class with
the reason the built-in type is the right one there. The classes that
replaced built-in ones keep them as a second base, so a caller that caught
the old type still catches the new one; the last tests check that on the
library's own refusals.
"""

from __future__ import annotations

import ast
import builtins
from pathlib import Path

import pytest

import ductile.errors as E

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "ductile"

#: Built-in exception classes by name (ValueError, KeyError, OSError, KeyboardInterrupt, ...).
BUILTIN_EXCEPTIONS = frozenset(n for n in dir(builtins)
                               if isinstance(getattr(builtins, n), type)
                               and issubclass(getattr(builtins, n), BaseException))

#: (file, enclosing function, class) -> why the built-in class is the right one there.
ALLOWED = {
    ("ductile/__init__.py", "__getattr__", "AttributeError"):
        "a module's __getattr__ must raise AttributeError (PEP 562), or hasattr() and imports break",
    ("ductile/checkpoint.py", "_plain", "TypeError"):
        "json.dumps' default= hook signals an unserialisable object with TypeError (the json protocol)",
    ("ductile/sweep/spec.py", "_toml_value", "TypeError"):
        "the same protocol as json's default=: scene_toml catches the TypeError and returns None",
    ("ductile/output/ownership.py", "replace_atomically", "OSError"):
        "re-raises the operating system's disk-full error with the final file's name in place of the "
        "temporary one; it stays an OSError with its errno",
    ("ductile/output/rundir.py", "request_stop", "KeyboardInterrupt"):
        "a second Ctrl-C stops at once: Python's own interrupt, which the run's finally blocks expect",
    ("ductile/sweep/driver.py", "on_term", "KeyboardInterrupt"):
        "SIGTERM takes the path of Ctrl-C through the sweep (turned into SweepInterrupted by the driver)",
    ("ductile/sweep/case.py", "_execute", "KeyboardInterrupt"):
        "a case whose run was interrupted passes the interrupt on to the driver, as Ctrl-C would",
}


def bare_raises(source: str) -> list[tuple[int, str, str]]:
    """``(line, enclosing function, class)`` of each ``raise`` of a built-in exception class in ``source``.

    ``raise X``, ``raise X(...)`` and ``raise X(...) from e`` count; a bare ``raise`` (re-raise of the
    exception being handled) and ``raise e`` (a name bound to an instance) do not.
    """
    found: list[tuple[int, str, str]] = []

    def visit(node: ast.AST, func: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, child.name)
                continue
            if isinstance(child, ast.Raise) and child.exc is not None:
                target = child.exc.func if isinstance(child.exc, ast.Call) else child.exc
                if isinstance(target, ast.Name) and target.id in BUILTIN_EXCEPTIONS:
                    found.append((child.lineno, func, target.id))
            visit(child, func)

    visit(ast.parse(source), "<module>")
    return found


def _package_raises() -> dict[tuple[str, str, str], list[int]]:
    out: dict[tuple[str, str, str], list[int]] = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for line, func, cls in bare_raises(path.read_text()):
            out.setdefault((rel, func, cls), []).append(line)
    return out


def test_finder_finds_every_form_of_a_bare_raise():
    # a known source: four bare raises of built-in classes, and three raises that are not
    src = (
        "def f(e):\n"
        "    raise ValueError('a')\n"             # 2: a call
        "    raise KeyError\n"                    # 3: the class itself
        "    raise TypeError('b') from None\n"    # 4: with a cause
        "    raise\n"                             # re-raise: not counted
        "    raise e\n"                           # a bound instance: not counted
        "    raise MyError('c')\n"                # not a built-in: not counted
        "class C:\n"
        "    def g(self):\n"
        "        raise FileNotFoundError('d')\n"  # 10: inside a method
    )
    assert bare_raises(src) == [(2, "f", "ValueError"), (3, "f", "KeyError"), (4, "f", "TypeError"),
                                (10, "g", "FileNotFoundError")]


def test_no_bare_builtin_raise_outside_the_allow_list():
    # before this rule there were 113 bare raises in ductile/ (106 of ValueError, KeyError, TypeError and
    # FileNotFoundError); every one but the allow-list's 7 now raises a class of ductile.errors
    found = _package_raises()
    offenders = [f"{f}:{lines[0]} {cls} in {func}()" for (f, func, cls), lines in found.items()
                 if (f, func, cls) not in ALLOWED]
    assert offenders == [], "raise a ductile.errors class instead:\n" + "\n".join(offenders)


def test_allow_list_has_no_stale_entry():
    # an entry whose raise is gone would let a new one of the same kind in unnoticed
    found = _package_raises()
    stale = [k for k in ALLOWED if k not in found]
    assert stale == [], stale
    assert all(len(why) > 40 for why in ALLOWED.values())  # each entry says why, in a sentence


@pytest.mark.parametrize("name, builtin", [
    ("InputError", ValueError), ("MaterialError", ValueError), ("LoadError", ValueError),
    ("SchemaError", ValueError), ("ElementError", ValueError), ("UnknownNameError", KeyError),
    ("MissingFileError", FileNotFoundError), ("DirectoryExistsError", FileExistsError),
])
def test_replacing_classes_keep_the_builtin_base(name, builtin):
    cls = getattr(E, name)
    assert issubclass(cls, E.DuctileError) and issubclass(cls, builtin)


def test_library_refusals_are_caught_as_before():
    # three refusals that were bare built-ins, raised by the library itself: the caller's old except
    # clause still catches each, and each is a DuctileError
    from ductile.material import preset
    from ductile.scene import load_scene

    with pytest.raises(KeyError) as ki:
        preset("no-such-preset")
    assert isinstance(ki.value, E.UnknownNameError)
    # its text is the message, not KeyError's repr of it (the command line prints str())
    assert str(ki.value).startswith("unknown material preset 'no-such-preset'")
    with pytest.raises(FileNotFoundError) as fi:
        load_scene(str(ROOT / "no-such-scene.toml"))
    assert isinstance(fi.value, E.MissingFileError) and "no-such-scene.toml" in str(fi.value)
    with pytest.raises(ValueError) as vi:
        from ductile.material import Material
        Material(lam=1.0, mu=-1.0)
    assert isinstance(vi.value, E.MaterialError) and "'mu'" in str(vi.value)
