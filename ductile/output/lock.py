"""One writer per directory: an operating-system lock on ``DIR/.ductile-lock``.

A process that writes a run directory (``ductile run``, ``--resume``,
``--overwrite``) or a sweep folder holds :class:`DirectoryLock` on it for
its whole life. The lock is ``fcntl.flock(LOCK_EX | LOCK_NB)`` on the file
``.ductile-lock`` inside the directory, so the kernel releases it when the
process ends, however it ends (SIGKILL included): a stale lock file never
blocks a later writer. The holder writes its pid into the file, and a
second writer is refused with that pid.

The lock file is not an output: it is never entered in a manifest and the
manifest checks ignore it (:data:`LOCK_NAME`). A clean release removes it;
a killed holder leaves it behind, unlocked, and the next writer reuses it.

Acquiring checks, after ``flock``, that the file locked is still the one
under the name (the inode of the open file equals the inode of the path),
so removing the file on release cannot let two writers hold two different
files under one name.
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from ..errors import DirectoryLockedError

__all__ = ["LOCK_NAME", "DirectoryLock"]

#: Name of the lock file inside a locked directory (never an output).
LOCK_NAME = ".ductile-lock"


def _holder(path: Path) -> int | None:
    """The pid written in the lock file ``path``, or None when it cannot be read (yet)."""
    try:
        text = path.read_text(encoding="ascii").strip()
        return int(text) if text else None
    except (OSError, ValueError, UnicodeDecodeError):
        return None


class DirectoryLock:
    """OS lock (fcntl.flock LOCK_EX|LOCK_NB on DIR/.ductile-lock, holder pid written inside), released by the kernel when the process dies.

    Parameters
    ----------
    directory : path
        The directory to lock (it must exist when :meth:`acquire` is called).
    what : str
        What writes it (``"run"``, ``"sweep"``), for the refusal's message.

    Examples
    --------
    >>> import tempfile
    >>> from ductile.output.lock import DirectoryLock
    >>> with DirectoryLock(tempfile.mkdtemp()) as lock:
    ...     lock.held  # write the directory here
    True
    >>> lock.held
    False
    """

    def __init__(self, directory: os.PathLike | str, what: str = "run") -> None:
        self.directory = Path(directory)
        self.what = what
        self.path = self.directory / LOCK_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> "DirectoryLock":
        """Take the lock, or refuse at once (never waits).

        Returns
        -------
        DirectoryLock
            ``self``.

        Raises
        ------
        DirectoryLockedError
            Another process (or another lock object of this one) holds it;
            the message names the directory and the holder's pid.
        OSError
            The directory does not exist or is not writable.
        """
        if self._fd is not None:
            return self
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | getattr(os, "O_NOFOLLOW", 0), 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                os.close(fd)
                if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise
                pid = _holder(self.path)
                raise DirectoryLockedError(
                    f"{self.directory} is being written by another ductile {self.what} "
                    f"({'pid ' + str(pid) if pid is not None else 'pid not yet recorded'}, lock file {self.path}): "
                    f"wait until it ends or stop it, then try again", self.directory, pid) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path, follow_symlinks=False).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # the holder removed the file while we waited for it: lock the new one
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        self._fd = fd
        return self

    def release(self) -> None:
        """Give the lock up and remove the lock file (nothing happens when it is not held)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            try:
                if os.fstat(fd).st_ino == os.stat(self.path, follow_symlinks=False).st_ino:
                    os.unlink(self.path)  # while still locked: a waiter then sees a new inode and retries
            except FileNotFoundError:
                pass
        finally:
            os.close(fd)  # closing the last descriptor releases the flock

    def __del__(self) -> None:  # a lock object dropped without release (the kernel frees it at exit anyway)
        try:
            self.release()
        except Exception:
            pass

    def __enter__(self) -> "DirectoryLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    def __repr__(self) -> str:
        return f"DirectoryLock({str(self.directory)!r}, what={self.what!r}, held={self.held})"
