"""``ductile bench``: elements per second of the time step (see :mod:`ductile.bench`)."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from ..errors import CommandError

#: Largest element count ``--sizes`` accepts: meshes above it are what ``ductile run`` refuses
#: without ``--force`` (:data:`ductile.meshing.MAX_ELEMENTS`), gigabytes for the bench's arrays.
MAX_SIZE = 2_000_000


def _check_sizes(sizes: list[float]) -> list[int]:
    """``--sizes``: each a whole number of elements in [1, MAX_SIZE] (``inf``, ``1e30``, ``0`` refused)."""
    for x in sizes:
        if not (math.isfinite(x) and 1 <= x <= MAX_SIZE and x == int(x)):
            raise CommandError(f"--sizes: each size must be a whole number of elements in [1, {MAX_SIZE:,}] "
                               f"(larger meshes take gigabytes), got {x:g}")
    return [int(x) for x in sizes]


def _check_json(path: Path) -> Path:
    """Refuse, before any timing, a ``--json`` path that cannot take the JSON and its figure (``.png`` beside)."""
    if path.suffix.lower() == ".png":
        raise CommandError(f"--json {path}: the figure is written beside the JSON as {path.with_suffix('.png').name} "
                           f"and would replace it; give a .json name")
    if path.is_dir() or not path.name or str(path).endswith(os.sep):
        raise CommandError(f"--json {path}: {path} is a folder; give a file name such as {path / 'bench.json'}")
    if path.with_suffix(".png").is_dir():
        raise CommandError(f"--json {path}: the figure's name {path.with_suffix('.png')} is a folder")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise CommandError(f"--json {path}: cannot write into {parent} (not a writable folder)")
    return path


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` subcommand."""
    from ..bench import DEFAULT_SIZES, LARGE_SIZE

    p = sub.add_parser("bench", help="elements per second of the time step, numpy/numba/scikit-fem side by side",
                       description="Time the elastic, fracture-detection and ductile steps and the scikit-fem "
                                   "assembly of the same force vector on structured bar meshes, interleaved in "
                                   "one run; peak memory, time per fracture event, machine info.")
    p.add_argument("--sizes", type=lambda s: [float(v) for v in s.split(",")],
                   default=list(DEFAULT_SIZES), metavar="N,N,...",
                   help="approximate element counts (default: %(default)s)")
    p.add_argument("--large", action="store_true", help=f"add the ~{LARGE_SIZE} element mesh")
    p.add_argument("--backend", choices=("numpy", "numba", "all"), default="all",
                   help="force-evaluation backend(s) to time (default: all installed)")
    p.add_argument("--repeats", type=int, default=5, help="interleaved repeats (median reported)")
    p.add_argument("--threads", type=int, help="numba threads (default: all cores)")
    p.add_argument("--no-events", action="store_true", help="skip the fracture-event timing")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON (and a figure beside it, .png)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..bench import LARGE_SIZE, format_table, plot, run_bench
    from ..backends import check_backend

    if args.backend == "all":
        backends = ["numpy"]
        try:
            check_backend("numba")
            backends.append("numba")
        except ValueError:
            print("ductile bench: numba not installed; timing the numpy path only", file=sys.stderr)
    else:
        backends = [check_backend(args.backend)]
    if args.repeats < 1:
        raise CommandError("--repeats must be positive")
    args.sizes = _check_sizes(args.sizes)
    if args.json:
        _check_json(Path(args.json))
    sizes = list(args.sizes) + ([LARGE_SIZE] if args.large else [])
    if args.threads is not None and "numba" in backends:
        import numba

        most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        if not 1 <= args.threads <= most:
            raise CommandError(f"--threads must lie in [1, {most}]")
        numba.set_num_threads(args.threads)
    res = run_bench(sizes, backends, args.repeats, event_sizes=() if args.no_events else (1000, 100000),
                    progress=lambda msg: print(f"... {msg}", file=sys.stderr, flush=True))
    print(format_table(res))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(res, indent=1) + "\n")
        fig = plot(res, path.with_suffix(".png"))
        print(f"wrote {path} and {fig}")
    return 0
