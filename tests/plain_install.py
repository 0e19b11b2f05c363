"""What a plain ``pip install ductile-fracture`` can import, for tests that run without the extras.

The test environment holds the extras too (pytest, hypothesis, dask, numba,
...), so a module that needs one of them would pass there and fail for a
user who installed the distribution alone. :func:`blocked_modules` lists
every installed top-level module that no distribution of the core
dependency closure provides (read from the installed metadata, markers
evaluated without extras); :func:`blocker_prelude` is Python source that
makes importing any of them fail with ``ModuleNotFoundError``, as on a
plain install, to run first in a subprocess.
"""

from __future__ import annotations

import importlib.metadata as md
import re

from packaging.requirements import Requirement

DIST = "ductile-fracture"


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def core_closure(dist: str = DIST) -> set[str]:
    """Normalized names of ``dist`` and every distribution its core requirements pull in."""
    seen: set[str] = set()
    todo = [dist]
    while todo:
        name = _norm(todo.pop())
        if name in seen:
            continue
        seen.add(name)
        try:
            reqs = md.requires(name) or []
        except md.PackageNotFoundError:  # a requirement not installed here (another platform's)
            continue
        for r in map(Requirement, reqs):
            if r.marker is None or r.marker.evaluate({"extra": ""}):
                todo.append(r.name)
    return seen


def blocked_modules(dist: str = DIST) -> list[str]:
    """Installed top-level modules that only distributions outside the core closure provide."""
    core = core_closure(dist)
    return sorted(mod for mod, dists in md.packages_distributions().items()
                  if not any(_norm(d) in core for d in dists))


def blocker_prelude(blocked: list[str]) -> str:
    """Python source that refuses to import the top-level modules ``blocked`` (and their submodules)."""
    return (
        "import sys\n"
        "class _PlainInstall:\n"
        f"    blocked = frozenset({sorted(blocked)!r})\n"
        "    @classmethod\n"
        "    def find_spec(cls, name, path=None, target=None):\n"
        "        if name.partition('.')[0] in cls.blocked:\n"
        "            raise ModuleNotFoundError(f'No module named {name!r} (not in a plain install)', name=name)\n"
        "        return None\n"
        "sys.meta_path.insert(0, _PlainInstall)\n"
    )
