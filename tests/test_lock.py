"""DirectoryLock: one writer per directory, refused with the holder's pid, freed by the kernel on death."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ductile.errors import CommandError, DirectoryLockedError
from ductile.output.lock import LOCK_NAME, DirectoryLock

#: A child that takes the lock, says so on stdout, then sleeps until killed.
HOLDER = """
import sys, time
from ductile.output.lock import DirectoryLock
lock = DirectoryLock(sys.argv[1], what="sweep").acquire()
print("held", flush=True)
time.sleep(600)
"""


def _holder(d: Path) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(d)], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None and p.stdout.readline().strip() == "held"
    return p


def test_a_second_process_is_refused_with_the_holders_pid_and_the_kernel_frees_a_killed_holder(tmp_path):
    p = _holder(tmp_path)
    try:
        with pytest.raises(DirectoryLockedError) as e:
            DirectoryLock(tmp_path).acquire()
        assert isinstance(e.value, CommandError)
        assert e.value.pid == p.pid and f"pid {p.pid}" in str(e.value) and str(tmp_path) in str(e.value)
        assert "sweep" not in str(e.value)  # the refused writer's own kind is said ("run")
        assert len(str(e.value).splitlines()) == 1
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert (tmp_path / LOCK_NAME).exists()  # SIGKILL: no clean release, the file stays ...
    with DirectoryLock(tmp_path) as lock:  # ... but the kernel released the lock
        assert lock.held and (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())
    assert not (tmp_path / LOCK_NAME).exists()  # a clean release removes the file


def test_two_locks_in_one_process_exclude_each_other_and_release_is_idempotent(tmp_path):
    a = DirectoryLock(tmp_path).acquire()
    with pytest.raises(DirectoryLockedError, match=f"pid {os.getpid()}"):
        DirectoryLock(tmp_path).acquire()
    a.release()
    a.release()
    b = DirectoryLock(tmp_path).acquire()
    b.release()


def test_exactly_one_of_many_concurrent_processes_gets_the_lock(tmp_path):
    """Eight processes race for the lock while each holds it briefly: at no time do two hold it.

    Each winner appends "in pid" and "out pid" around a 50 ms hold; with mutual exclusion the
    log alternates in/out of one pid at a time.
    """
    code = """
import sys, time, os
from ductile.errors import DirectoryLockedError
from ductile.output.lock import DirectoryLock
d, log = sys.argv[1], sys.argv[2]
end = time.monotonic() + 3
while time.monotonic() < end:
    try:
        with DirectoryLock(d):
            with open(log, "a") as f: f.write(f"in {os.getpid()}\\n")
            time.sleep(0.05)
            with open(log, "a") as f: f.write(f"out {os.getpid()}\\n")
    except DirectoryLockedError:
        time.sleep(0.001)
"""
    log = tmp_path / "log.txt"
    d = tmp_path / "d"
    d.mkdir()
    ps = [subprocess.Popen([sys.executable, "-c", code, str(d), str(log)]) for _ in range(8)]
    for p in ps:
        assert p.wait(timeout=120) == 0
    lines = log.read_text().split("\n")[:-1]
    assert len(lines) >= 4
    for i in range(0, len(lines), 2):
        a, b = lines[i].split(), lines[i + 1].split()
        assert a[0] == "in" and b == ["out", a[1]], lines[i:i + 2]


def test_a_missing_directory_is_an_os_error_not_a_lock(tmp_path):
    with pytest.raises(FileNotFoundError):
        DirectoryLock(tmp_path / "nope").acquire()
