"""The run directory's life cycle (docs/scenes.md, "Life cycle of a run directory").

A process stopped at any final write (SIGKILL: nothing more happens; SIGTERM: a stop request
while the outputs are written; a full disk: an OSError) leaves a directory that ``--resume``
completes to the uninterrupted run's files, byte for byte. The checkpoint goes only after
``summary.json`` says the run is complete.

Each scenario runs the real command line in a child process; the child only wraps
``Ownership.put`` / ``Ownership.disown`` to raise the fault when the named file is about to be
written (or the checkpoint about to be removed).
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ductile.output.ownership import MARKER
from helpers import run_scene_text

SCENE = run_scene_text("life", "box = { size = [1.0, 0.2, 0.2], h = 0.1 }")

#: The child: the command line, with a fault at the first final write of ``target``.
CHILD = r"""
import os, signal, sys
from ductile.output import ownership as o
from ductile.cli import main

target, how, argv = sys.argv[1], sys.argv[2], sys.argv[3:]
orig_put, orig_disown = o.Ownership.put, o.Ownership.disown
state = {"done": False}

def fault():
    state["done"] = True
    if how == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    elif how == "term":
        os.kill(os.getpid(), signal.SIGTERM)
    elif how == "enospc":
        raise OSError(28, "No space left on device", target)

def put(self, rel, write):
    if rel == target and not state["done"]:
        fault()
    return orig_put(self, rel, write)

def disown(self, rel):
    if target == "disown:" + rel and not state["done"]:
        fault()
    return orig_disown(self, rel)

o.Ownership.put, o.Ownership.disown = put, disown
sys.exit(main(["run"] + argv))
"""

RUN = [sys.executable, "-m", "ductile", "run"]
FINAL = ["run.pvd", "state.npz", "energy.csv", "summary.json", "disown:checkpoint.npz"]


def _files(d: Path) -> dict[str, bytes]:
    """The outputs that must be identical (summary.json holds wall times; the marker a run id)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and p.name not in ("summary.json", MARKER, "state.npz")}


def _same_state(a: Path, b: Path) -> None:
    A, B = np.load(a / "state.npz"), np.load(b / "state.npz")
    assert sorted(A.files) == sorted(B.files)
    for k in A.files:
        assert A[k].dtype == B[k].dtype and np.array_equal(A[k], B[k]), k


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    (d / "s.toml").write_text(SCENE)
    r = subprocess.run(RUN + [str(d / "s.toml"), "-o", str(d / "run"), "--quiet"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return d / "s.toml", d / "run"


def _faulted(reference, tmp_path, target, how):
    sc, _ = reference
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", CHILD, target, how, str(sc), "-o", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    return out, r


def _resume_and_compare(reference, out):
    r = subprocess.run(RUN + ["--resume", str(out), "--quiet"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    _complete_and_identical(reference, out)


def _complete_and_identical(reference, out):
    ref = reference[1]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok"
    assert not (out / "checkpoint.npz").exists() and not list(out.rglob(".tmp*"))
    assert sorted(s["files"]) == sorted(json.loads((ref / "summary.json").read_text())["files"])
    assert _files(out) == _files(ref)
    _same_state(out, ref)


@pytest.mark.parametrize("target", FINAL)
def test_a_kill_at_each_final_write_leaves_a_directory_that_resume_completes_identically(reference, tmp_path,
                                                                                        target):
    out, r = _faulted(reference, tmp_path, target, "kill")
    assert r.returncode == -9, (r.returncode, r.stderr)
    assert (out / "checkpoint.npz").is_file()  # the checkpoint outlives every final write but the last
    _resume_and_compare(reference, out)


@pytest.mark.parametrize("target", ["state.npz", "summary.json"])
def test_sigterm_while_the_final_outputs_are_written_lets_them_finish(reference, tmp_path, target):
    """The run's handler is still installed: the stop request is taken, the outputs completed."""
    out, r = _faulted(reference, tmp_path, target, "term")
    assert r.returncode == 0, (r.returncode, r.stderr)
    _complete_and_identical(reference, out)


# energy.csv and summary.json are slow: the same path as state.npz (Ownership.put, then the
# command's one line), and tests/test_full_disk.py runs a real ENOSPC on a tmpfs in CI
@pytest.mark.parametrize("target", ["state.npz", pytest.param("energy.csv", marks=pytest.mark.slow),
                                    pytest.param("summary.json", marks=pytest.mark.slow)])
def test_a_full_disk_at_a_final_write_names_the_file_and_resume_completes(reference, tmp_path, target):
    out, r = _faulted(reference, tmp_path, target, "enospc")
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert target in r.stderr and "No space left" in r.stderr and f"--resume {out}" in r.stderr, r.stderr
    _resume_and_compare(reference, out)


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.6, 1.0, 2.0])
def test_ctrl_c_at_any_moment_of_the_start_is_one_line_and_leaves_nothing_or_a_resumable_run(reference, tmp_path,
                                                                                            delay):
    """SIGINT while Python starts, while the command line is imported, while the scene is read and
    meshed, the run planned, or the run started: never a traceback, and either no run directory
    or an interrupted one with its checkpoint (never a directory created for a run that took no step)."""
    import signal
    import time

    sc, _ = reference
    out = tmp_path / "run"
    # SIGINT as a terminal gives it (a test runner started in the background may pass it on ignored)
    p = subprocess.Popen(RUN + [str(sc), "-o", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=600)
    if "init_import_site" in err or ("Traceback" in err and "ductile/" not in err):
        # before any ductile code runs: the interpreter's own start-up (site, runpy) has no handler to give
        pytest.skip("SIGINT landed in Python's start-up (site or runpy), before any ductile code ran")
    assert "Traceback" not in err, err
    if p.returncode == 0:  # the run was already done
        return
    assert p.returncode in (130, -2), (p.returncode, err)  # -2: before Python installed its handler
    if out.exists():  # interrupted with its checkpoint, or complete (the signal came after the last write)
        s = json.loads((out / "summary.json").read_text())
        if s["status"] == "ok":
            assert not (out / "checkpoint.npz").exists()
        else:
            assert s["status"] == "interrupted" and s["steps"] > 0 and (out / "checkpoint.npz").is_file()


def test_ctrl_c_that_an_extension_import_turns_into_an_import_error_is_still_one_line(monkeypatch, capsys):
    # A SIGINT inside numpy's C import of datetime came out as "ImportError: PyCapsule_Import could not import
    # module" with the KeyboardInterrupt dropped (seen once in CI, in the test above at 0.15 s). The contract is
    # the same as for any Ctrl-C (one line, status 130); an ImportError with no SIGINT before it is a broken
    # install and keeps its traceback.
    import os
    import signal

    from ductile import cli

    def swallowed_interrupt():
        try:
            os.kill(os.getpid(), signal.SIGINT)  # Python's handler runs as os.kill returns
        except KeyboardInterrupt:  # what the extension's C code does with it
            raise ImportError('PyCapsule_Import could not import module "datetime"') from None
        raise AssertionError("no KeyboardInterrupt reached Python")

    def broken_install():
        raise ImportError("libfoo.so: cannot open shared object file")

    old = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a console script's process
    try:
        monkeypatch.setattr(cli, "build_parser", swallowed_interrupt)
        assert cli.main(["run"]) == 130
        assert capsys.readouterr().err.strip() == "ductile: interrupted"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
        monkeypatch.setattr(cli, "build_parser", broken_install)
        with pytest.raises(ImportError, match="libfoo"):
            cli.main(["run"])
    finally:
        signal.signal(signal.SIGINT, old)
