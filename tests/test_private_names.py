"""No module of ductile reaches into another object's private names (docs/method.md names the parts).

Parses every ``ductile/**/*.py`` with :mod:`ast` and lists each attribute access
``obj._name`` whose ``obj`` is not ``self`` or ``cls`` (dunders such as
``__class__`` are public protocol and allowed; a module's own private
module-level names are plain names, not attribute accesses, and are not
seen). The expectation is exact: zero accesses beyond the exceptions below,
each with its reason; an exception that no longer occurs fails too, so the
list cannot go stale.
"""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import ductile

ROOT = Path(ductile.__file__).parent

#: (file relative to ductile/, the accessed expression): (how many times, why it is allowed)
EXCEPTIONS: dict[tuple[str, str], tuple[int, str]] = {
    **{(f"cli/{name}.py", "argparse._SubParsersAction"): (1, "the standard library exposes no public name for "
                                                             "the type of add_subparsers(), needed in the hint")
       for name in ("bench", "data", "mesh", "oracle", "run", "sweep", "verify")},
    ("meshing.py", "os._exit"): (1, "the standard library's public way to end a process without its exit "
                                    "handlers, whose underscore is historical"),
}


def private_reaches(root: Path = ROOT) -> Counter:
    """Count ``obj._name`` accesses (not dunders, ``obj`` not ``self``/``cls``) per (file, expression)."""
    found: Counter = Counter()
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute) or not node.attr.startswith("_"):
                continue
            if node.attr.startswith("__") and node.attr.endswith("__"):
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            found[(path.relative_to(root).as_posix(), ast.unparse(node))] += 1
    return found


def test_checker_sees_a_reach(tmp_path):
    # the checker itself: a file with one reach of each kind it must see and the kinds it must not
    (tmp_path / "m.py").write_text("class A:\n    def f(self, o):\n        return self._a, o._b, o.__class__, "
                                   "cls_._c, self.x._d\n")
    assert private_reaches(tmp_path) == Counter({("m.py", "o._b"): 1, ("m.py", "cls_._c"): 1,
                                                 ("m.py", "self.x._d"): 1})


def test_no_private_reach():
    found = private_reaches()
    allowed = {k: n for k, (n, _) in EXCEPTIONS.items()}
    unexpected = {f"{f}: {e}": n for (f, e), n in found.items() if allowed.get((f, e)) != n}
    stale = [f"{f}: {e}" for (f, e) in allowed if (f, e) not in found]
    assert not unexpected, f"private names reached from outside their object: {unexpected}"
    assert not stale, f"exceptions that no longer occur (remove them): {stale}"
