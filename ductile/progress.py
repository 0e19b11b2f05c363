"""Progress of a long loop: a tqdm bar on a terminal, a few plain lines anywhere else.

A tqdm bar redraws itself about ten times a second; written to a file, a
pipe or a batch system's log, every redraw is kept (``ductile run bar_pull``
with stderr to a file: 861 redraws, 72 kB, in a 2-minute run).
:func:`progress_bar` gives the bar only when its stream is a terminal, and
otherwise a :class:`PlainProgress`: one line each time another tenth of the
total is done or 30 s have passed since the last line, and one line at the
end: at most eleven lines plus two a minute, whatever the number of steps
(the same run: 11 lines; 845 bytes with the run's plan line).
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

#: A plain line at least every this many seconds while the loop runs.
PLAIN_EVERY_S = 30.0
#: ... and each time another this fraction of the total is done.
PLAIN_EVERY_FRACTION = 0.1


class PlainProgress:
    """The part of tqdm's interface the loops use, written as plain periodic lines.

    Parameters
    ----------
    total : int
        Expected number of updates (may be changed through :attr:`total`).
    desc : str
        Start of every line.
    unit : str
        What one update counts (``"step"``, ``"case"``).
    file : text stream
        Where the lines go.
    """

    def __init__(self, total: int, desc: str, unit: str, file: TextIO) -> None:
        self.total = total
        self.n = 0
        self.desc = desc
        self.unit = unit
        self.file = file
        self.postfix = ""
        self._t0 = self._last_t = time.monotonic()
        self._last_n = 0
        self._closed = False

    def update(self, n: int = 1) -> None:
        """Count ``n`` more done; write a line if a tenth more is done or 30 s have passed."""
        self.n += n
        now = time.monotonic()
        step = max(1.0, PLAIN_EVERY_FRACTION * max(self.total, 1))
        if self.n - self._last_n >= step or now - self._last_t >= PLAIN_EVERY_S:
            self._write(now)

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """Text at the end of the next line; with ``refresh``, a line now if 30 s have passed.

        A loop whose updates are far apart (a sweep's long cases) still says
        every 30 s what it is doing.
        """
        self.postfix = s
        now = time.monotonic()
        if refresh and now - self._last_t >= PLAIN_EVERY_S:
            self._write(now)

    def close(self) -> None:
        """Write the final line (once)."""
        if not self._closed:
            self._closed = True
            self._write(time.monotonic())

    def _write(self, now: float) -> None:
        elapsed = now - self._t0
        pct = f" ({100.0 * self.n / self.total:.0f} %)" if self.total else ""
        rate = f", {self.n / elapsed:.3g} {self.unit}/s" if elapsed > 0 and self.n else ""
        tail = f", {self.postfix}" if self.postfix else ""
        print(f"{self.desc}: {self.n}/{self.total} {self.unit}{pct}{rate}, {elapsed:.0f} s elapsed{tail}",
              file=self.file, flush=True)
        self._last_t, self._last_n = now, self.n


def progress_bar(total: int, desc: str, unit: str, file: TextIO | None = None, disable: bool = False) -> Any:
    """A tqdm bar if ``file`` is a terminal, else a :class:`PlainProgress` (both: ``update``,
    ``set_postfix_str``, ``close``, ``n``, ``total``).

    Parameters
    ----------
    total : int
        Expected number of updates.
    desc, unit : str
        Label of the bar and what one update counts.
    file : text stream, optional
        Default: ``sys.stderr`` (looked up at the call, so a redirection applies).
    disable : bool
        Show nothing (a disabled tqdm bar, which still counts).

    Returns
    -------
    tqdm.tqdm or PlainProgress
    """
    stream = sys.stderr if file is None else file
    isatty = getattr(stream, "isatty", None)
    if disable or (callable(isatty) and isatty()):
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, unit=unit, file=stream, dynamic_ncols=True, disable=disable)
    return PlainProgress(total, desc, unit, stream)
