"""The ``ductile`` command line.

Each subcommand lives beside the code it drives and registers itself here
through a ``register(subparsers)`` function; this module only dispatches
and turns expected errors into one-line messages (exit code 2), never a
traceback. ``ductile --debug COMMAND ...`` lets them propagate instead, with
their traceback, for bug reports.

Expected errors are the library's own (:class:`ductile.errors.DuctileError`),
bad values (:class:`ValueError`, which includes decode errors), missing keys
and operating-system errors (a missing, unreadable or misplaced file). Any
other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from typing import Any, Sequence

from ..errors import CommandError, DuctileError
from .. import __version__

#: Modules that contribute subcommands (each has ``register(subparsers)``).
COMMAND_MODULES = [
    "ductile.cli.bench",
    "ductile.cli.data",
    "ductile.cli.mesh",
    "ductile.cli.oracle",
    "ductile.cli.run",
    "ductile.cli.sweep",
    "ductile.cli.verify",
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    p = argparse.ArgumentParser(prog="ductile", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"ductile {__version__}")
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of an error instead of the one-line message")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ductile`` console script (Ctrl-C anywhere: one line, exit status 130)."""
    interrupted, previous = _watch_interrupt()
    try:
        return _main(argv)
    except KeyboardInterrupt:  # while importing the commands, or a command without its own handling
        print("ductile: interrupted", file=sys.stderr)
        return 130
    except ImportError:
        # A Ctrl-C inside an extension module's import can come out as an ImportError: numpy's C
        # import of datetime turns it into "PyCapsule_Import could not import module" and drops it.
        if not interrupted:
            raise
        print("ductile: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _watch_interrupt() -> tuple[list[bool], Any]:
    """Note every SIGINT (Python's own handler still raises KeyboardInterrupt): a list that is non-empty
    once one came, and the handler to put back (None when Python's handler was not the one in place,
    or off the main thread)."""
    seen: list[bool] = []
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return seen, None

    def note(signum: int, frame: Any) -> None:
        seen.append(True)
        signal.default_int_handler(signum, frame)

    return seen, signal.signal(signal.SIGINT, note)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except EXPECTED_ERRORS as e:
        if args.debug:
            raise
        print(f"ductile {args.command}: error: {error_line(e)}", file=sys.stderr)
        return 2


#: Exceptions that are reported as one line with exit status 2 (others are bugs).
EXPECTED_ERRORS = (DuctileError, CommandError, ValueError, KeyError, OSError)


def error_line(e: BaseException) -> str:
    """The one-line message of an expected error.

    The first non-empty line of its text (a ``KeyError`` without its quotes),
    or the exception's class name when the text is empty.
    """
    msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
    lines = [ln.strip() for ln in msg.splitlines() if ln.strip()]
    return lines[0] if lines else type(e).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
