"""Progress output: a tqdm bar on a terminal, a few plain lines in a log (``ductile.progress``)."""

from __future__ import annotations

import io
import re
import subprocess
import sys
import time
from pathlib import Path

from ductile import progress
from ductile.progress import PlainProgress, progress_bar

SCENE = Path(__file__).resolve().parent.parent / "ductile" / "scenes" / "bar_pull.toml"


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_tqdm_and_a_log_plain_lines():
    from tqdm import tqdm

    bar = progress_bar(10, "x", "step", file=FakeTerminal())
    assert isinstance(bar, tqdm)
    bar.close()
    assert isinstance(progress_bar(10, "x", "step", file=io.StringIO()), PlainProgress)
    assert isinstance(progress_bar(10, "x", "step", file=io.StringIO(), disable=True), tqdm)  # counts, shows nothing


def test_plain_lines_at_every_tenth_and_at_the_end():
    # 10,000 updates well inside 30 s: a line at each tenth (10) and the closing one (1)
    out = io.StringIO()
    bar = PlainProgress(10_000, "run", "step", out)
    t0 = time.monotonic()
    for _ in range(10_000):
        bar.update()
    bar.set_postfix_str("t=0.2s", refresh=False)
    bar.close()
    bar.close()  # a second close writes nothing
    assert time.monotonic() - t0 < progress.PLAIN_EVERY_S
    lines = out.getvalue().splitlines()
    assert len(lines) == 11, lines
    assert lines[0].startswith("run: 1000/10000 step (10 %)")
    assert lines[-1].startswith("run: 10000/10000 step (100 %)") and lines[-1].endswith(", t=0.2s")


def test_plain_lines_every_30_s_when_updates_are_slow(monkeypatch):
    clock = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    out = io.StringIO()
    bar = PlainProgress(1000, "sweep", "case", out)
    for _ in range(5):  # 5 updates of 1/1000, 29 s apart: no tenth reached; a line once 30 s have passed
        clock[0] += 29.0
        bar.update()
    assert len(out.getvalue().splitlines()) == 2  # at 58 s and at 116 s
    clock[0] += 31.0
    bar.set_postfix_str("running 2")  # a refreshing postfix also writes once 30 s have passed
    bar.set_postfix_str("running 2")
    lines = out.getvalue().splitlines()
    # 5 x 29 + 31 = 176 s, 5 cases in them
    assert len(lines) == 3 and lines[-1] == f"sweep: 5/1000 case (0 %), {5 / 176:.3g} case/s, 176 s elapsed, running 2"


def test_a_run_logged_to_a_file_writes_a_few_lines(tmp_path):
    # the CLI with stderr a pipe (as in a batch log): the bar_pull scene cut to 0.02 s, ~270 steps.
    # A tqdm bar would redraw with carriage returns ~10 times a second; plain progress writes at
    # most one line per tenth, one per 30 s and the closing one, besides the run's own messages.
    scene = tmp_path / "short.toml"
    scene.write_text(SCENE.read_text().replace("duration = 0.2", "duration = 0.02").replace("frames = 20",
                                                                                            "frames = 2"))
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "ductile", "run", str(scene), "-o", str(tmp_path / "run")],
                       capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr[-2000:]
    assert "\r" not in r.stderr
    progress_lines = [ln for ln in r.stderr.splitlines() if re.match(r"bar_pull: \d+/\d+ step", ln)]
    assert 2 <= len(progress_lines) <= 1 / progress.PLAIN_EVERY_FRACTION + 2 + wall / progress.PLAIN_EVERY_S
    assert len(r.stderr) < 3000, r.stderr
