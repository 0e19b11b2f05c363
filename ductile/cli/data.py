"""``ductile data``: where the data shipped with the installation is.

The golden vectors, the verification suite's sweep files and the committed
meshes install inside the package ``ductile_verification`` (in a checkout
with ``pip install -e``, the repository's own folders). ``ductile data
golden`` prints one folder, so that a shell can use it::

    ductile oracle element "$(ductile data golden)/element_uniaxial.json"

``ductile data`` alone lists every kind with its folder, and says which kinds
this installation does not hold.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from ..errors import CommandError

#: Each kind of shipped data: the package that holds it and what it is.
DATA: dict[str, tuple[str, str]] = {
    "golden": ("ductile_verification.golden",
               "golden vectors for other implementations: oracle inputs, expected outputs, tolerances"),
    "sweeps": ("ductile_verification.sweeps", "the verification suite's sweep files (ductile sweep FILE)"),
    "validation": ("ductile_verification.validation", "the validation benchmarks as scene files (ductile run FILE)"),
    "meshes": ("ductile_verification.meshes", "the committed gmsh meshes the tests and studies use"),
}


def data_path(kind: str) -> Path | None:
    """The folder of one kind of shipped data, or ``None`` if this installation has none.

    Parameters
    ----------
    kind : str
        A key of :data:`DATA` (``golden``, ``sweeps``, ``validation``, ``meshes``).

    Returns
    -------
    pathlib.Path or None
        The folder inside the installed ``ductile_verification`` (the checkout's
        folder for an editable install); ``None`` when the package is absent.

    Raises
    ------
    CommandError
        ``kind`` is not a key of :data:`DATA`.
    """
    if kind not in DATA:
        raise CommandError(f"unknown data kind '{kind}'; give one of {', '.join(DATA)}")
    try:
        if kind == "meshes":  # a namespace package: the suite's own lookup knows both layouts
            from ductile_verification.common import MESHES

            return MESHES
        spec = importlib.util.find_spec(DATA[kind][0])
    except (ModuleNotFoundError, FileNotFoundError):  # no ductile_verification, or no meshes in it
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``data`` subcommand."""
    p = sub.add_parser("data", help="print where the shipped data (golden files, sweeps, meshes) is",
                       description=__doc__.splitlines()[0])
    p.add_argument("kind", nargs="?", choices=list(DATA),
                   help="print only this kind's folder (default: list every kind with its folder)")
    p.set_defaults(func=_run)


def _missing(kind: str) -> str:
    from .. import __version__

    return f"not in this installation (ductile {__version__} ships no {DATA[kind][0]})"


def _run(args: argparse.Namespace) -> int:
    if args.kind is not None:
        path = data_path(args.kind)
        if path is None:
            raise CommandError(f"{args.kind}: {_missing(args.kind)}")
        print(path)
        return 0
    for kind, (_, what) in DATA.items():
        path = data_path(kind)
        print(f"{kind:<11} {path}  ({what})" if path is not None else f"{kind:<11} {_missing(kind)}")
    return 0
