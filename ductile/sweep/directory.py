"""The sweep directory: its marker, what the sweep owns in it, and when it may be written.

A folder is a sweep directory only when it holds the marker file
``.ductile-sweep`` that ``ductile sweep`` writes itself::

    {"format": 1, "kind": "sweep", "version": "0.1.0", "sweep_id": "9a1c...", "name": "bar_h",
     "manifest": ["sweep.toml", "cases/", "cases/0000/", ..., "results.jsonl", "results.csv"]}

Every file and case folder the sweep writes is entered in the manifest
*before* it is written. The rules (:func:`check_sweep_target`):

* a new sweep goes only into a folder that does not exist, an empty folder,
  or a sweep directory whose marker lists no case yet (a sweep that failed
  before its first case: nothing to lose); never into ``.``, the current
  folder or one above it, the home folder, a filesystem root or through a
  symbolic link (the run directory's rules, :mod:`ductile.output.ownership`);
* ``--resume`` continues only a folder with a valid sweep marker, and
  refuses one whose ``cases/`` holds anything the manifest does not list;
* a sweep replaces only files it wrote (``sweep.toml``, the tables), each
  atomically under a temporary name that carries the sweep id and the
  process id, and deletes nothing in a case folder but what that case's run
  wrote (the run directory's manifest);
* one process at a time: the sweep holds :class:`ductile.output.lock.DirectoryLock`
  on the folder from before its cases are planned to its end (the kernel
  releases it when the process dies); a second ``ductile sweep`` on the
  folder is refused with the holder's pid. The lock file is not an output.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Callable

from .. import __version__
from ..errors import CommandError, DirectoryExistsError, InputError
from ..output.lock import LOCK_NAME, DirectoryLock
from ..output.ownership import _protected, replace_atomically

__all__ = ["SWEEP_MARKER", "SweepDirectory", "check_sweep_target"]

#: Name of the marker file of a sweep directory.
SWEEP_MARKER = ".ductile-sweep"
_FORMAT = 1
_CASES = "cases"


def _read(path: Path) -> dict:
    """The marker of ``path`` (CommandError when it has none or it is unreadable)."""
    m = path / SWEEP_MARKER
    if m.is_symlink() or not m.is_file():
        raise CommandError(f"{path} is not a sweep directory (no {SWEEP_MARKER} marker): `ductile sweep` did not "
                           f"create it")
    try:
        d = json.loads(m.read_text(encoding="utf-8"))
        if not (isinstance(d, dict) and d.get("kind") == "sweep" and isinstance(d.get("sweep_id"), str)
                and isinstance(d.get("manifest"), list) and all(isinstance(x, str) for x in d["manifest"])):
            raise InputError("not a sweep marker object")
    except (ValueError, UnicodeDecodeError) as e:
        raise CommandError(f"{m}: unreadable sweep marker ({e}): refusing to write into {path}") from None
    bad = [r for r in d["manifest"] if r.startswith("/") or ".." in r.split("/") or "\\" in r]
    if bad:
        raise CommandError(f"{m}: the manifest names {bad[0]!r}, outside the sweep directory: refusing to use it")
    return d


def _leftover(name: str) -> bool:
    """A file a sweep leaves in its folder outside the manifest: the lock, a temporary of a killed sweep."""
    return name == LOCK_NAME or name.startswith(".tmpsweep")


def _empty(path: Path) -> bool:
    """Nothing in ``path`` but a sweep's leftovers (a sweep killed before its marker was in place)."""
    return all(_leftover(e.name) for e in path.iterdir())


def _case_entries(marker: dict) -> list[str]:
    return [r for r in marker["manifest"] if r.startswith(f"{_CASES}/") and r != f"{_CASES}/"]


def check_sweep_target(path: str | os.PathLike, resume: bool) -> str:
    """Decide, without changing anything, what writing a sweep into ``path`` takes.

    Returns
    -------
    str
        ``"create"`` (does not exist), ``"use"`` (an empty folder, or one
        holding only a killed sweep's lock file and temporaries; also with ``resume``),
        ``"restart"`` (a sweep directory without any case yet) or
        ``"resume"`` (a sweep directory, with ``resume``).

    Raises
    ------
    DirectoryExistsError
        A sweep directory with cases, without ``resume``; or ``path`` is a file.
    CommandError
        Any folder ``ductile sweep`` did not create (see the module docstring).
    """
    path = Path(path)
    why = _protected(path)
    if why:
        raise CommandError(f"{why}: not a sweep directory, refusing to write a sweep into it; choose one with -o")
    if path.is_symlink():
        raise CommandError(f"{path} is a symbolic link: refusing to write a sweep through it")
    if path.exists() and not path.is_dir():
        raise DirectoryExistsError(f"sweep directory {path} exists and is a file")
    if resume:
        if not path.exists():
            raise CommandError(f"{path} does not exist: nothing to resume (run the sweep without --resume)")
        if _empty(path):
            return "use"  # nothing to lose: --resume of a sweep killed before its marker starts it
        marker = _read(path)
        foreign = _foreign_cases(path, marker)
        if foreign:
            raise CommandError(f"{path}/{_CASES} holds {foreign[0]}, which this sweep did not write "
                               f"({len(foreign)} such entries): refusing to resume into it")
        return "resume"
    if not path.exists():
        return "create"
    if _empty(path):
        return "use"
    if not (path / SWEEP_MARKER).exists():
        raise CommandError(f"{path} is not empty and was not created by `ductile sweep` (no {SWEEP_MARKER} "
                           f"marker): refusing to write a sweep into it; choose another with -o")
    marker = _read(path)
    if _case_entries(marker) or (path / _CASES).is_dir() and any((path / _CASES).iterdir()):
        raise DirectoryExistsError(f"sweep directory {path} already holds a sweep; pass --resume to complete it or "
                              f"choose another with -o")
    return "restart"


def _foreign_cases(path: Path, marker: dict) -> list[str]:
    """Entries of ``path/cases`` the manifest does not list (sorted names), never following links."""
    d = path / _CASES
    if d.is_symlink():
        return [f"{_CASES} (a symbolic link)"]
    if not d.exists():
        return []
    owned = set(marker["manifest"])
    out = []
    for e in sorted(os.scandir(d), key=lambda e: e.name):
        rel = f"{_CASES}/{e.name}" + ("/" if e.is_dir(follow_symlinks=False) else "")
        if e.is_symlink():
            out.append(f"{e.name} (a symbolic link)")
        elif rel not in owned:
            out.append(rel.removeprefix(f"{_CASES}/"))
    return out


class SweepDirectory:
    """A sweep directory and its marker, kept on disk as the sweep writes.

    Use :meth:`prepare` (new or resumed sweep); see the module docstring
    for the rules.

    Attributes
    ----------
    path : Path
    sweep_id : str
    manifest : list of str
    created : bool
        This sweep created the folder (a sweep that fails before any case removes it).
    """

    def __init__(self, path: Path, marker: dict, created: bool = False, lock: DirectoryLock | None = None) -> None:
        self.path = path
        self.lock = lock
        self.sweep_id: str = marker["sweep_id"]
        self.manifest: list[str] = list(marker["manifest"])
        self.info = {k: v for k, v in marker.items() if k not in ("format", "kind", "sweep_id", "manifest")}
        self.info["version"] = __version__
        self.created = created
        self._save()

    @classmethod
    def prepare(cls, path: str | os.PathLike, name: str, resume: bool = False,
                lock: DirectoryLock | None = None) -> "SweepDirectory":
        """Create (or reopen, with ``resume``) the sweep directory and lock it.

        Refuses what :func:`check_sweep_target` refuses, checked again once
        the lock is held (another sweep may have come first).

        Parameters
        ----------
        path : path
        name : str
            The sweep's name (recorded in the marker).
        resume : bool
        lock : DirectoryLock, optional
            The lock on ``path`` if the caller took it already (it then stays the caller's to release).

        Raises
        ------
        DirectoryLockedError
            Another process writes the folder (its pid named).
        """
        path = Path(path).absolute()
        todo = check_sweep_target(path, resume)
        created = todo == "create"
        if created:
            path.mkdir(parents=True, exist_ok=True)
        own_lock = lock is None
        lock = lock or DirectoryLock(path, "sweep")
        try:
            lock.acquire()
            todo = check_sweep_target(path, resume)  # again, under the lock: another sweep may have come first
            if todo in ("resume", "restart"):
                self = cls(path, _read(path), lock=lock if own_lock else None)
                self.tidy()
                return self
            for e in os.scandir(path):  # temporaries of a sweep killed before its marker was in place
                if e.name.startswith(".tmpsweep") and e.is_file(follow_symlinks=False):
                    os.unlink(e.path)
            return cls(path, {"sweep_id": uuid.uuid4().hex, "name": name, "manifest": []}, created=created,
                       lock=lock if own_lock else None)
        except BaseException:
            if own_lock:
                lock.release()
            if created and path.is_dir() and not any(path.iterdir()):
                path.rmdir()
            raise

    def release(self) -> None:
        """Give up the lock (when this object took it)."""
        if self.lock is not None:
            self.lock.release()

    @property
    def tag(self) -> str:
        """The part of this sweep's temporary names that recognises them as its own."""
        return f"sweep{self.sweep_id[:8]}"

    def _save(self) -> None:
        d = {"format": _FORMAT, "kind": "sweep", **self.info, "sweep_id": self.sweep_id, "manifest": self.manifest}
        text = json.dumps(d, indent=1) + "\n"
        replace_atomically(self.path / SWEEP_MARKER, lambda p: p.write_text(text, encoding="utf-8"), self.tag)

    def own(self, rel: str, *more: str) -> Path:
        """Enter ``rel`` and ``more`` (files; a folder ends with ``/``) and the folders above them in the manifest.

        Returns the path of ``rel``; the marker is saved once.
        """
        have = set(self.manifest)
        n = len(self.manifest)
        for r in (rel, *more):
            parts = r.rstrip("/").split("/")
            for e in [("/".join(parts[:i]) + "/") for i in range(1, len(parts))] + [r]:
                if e not in have:
                    have.add(e)
                    self.manifest.append(e)
        if len(self.manifest) != n:
            self._save()
        return self.path / rel.rstrip("/")

    def put(self, rel: str, write: Callable[[Path], object]) -> Path:
        """Own ``rel`` and write it atomically through ``write(temporary path)``."""
        return replace_atomically(self.own(rel), write, self.tag)

    def case_dir(self, case_id: str) -> Path:
        """The run directory of a case, owned (not created: the case's run creates it)."""
        return self.own(f"{_CASES}/{case_id}/")

    def has_cases(self) -> bool:
        """Whether any case folder was entered yet (a case may have started)."""
        return bool(_case_entries({"manifest": self.manifest}))

    def tidy(self) -> None:
        """Remove this sweep's temporary files left by a killed process (top level only)."""
        for e in os.scandir(self.path):
            if e.name.startswith(f".tmp{self.tag}-") and e.is_file(follow_symlinks=False):
                os.unlink(e.path)

    def discard(self) -> None:
        """Undo a sweep that failed before any case: remove what it wrote, and the folder it created.

        Nothing is removed once a case folder was entered in the manifest.
        """
        if self.has_cases():
            return
        self.tidy()
        for rel in sorted(self.manifest, key=len, reverse=True):
            p = self.path / rel.rstrip("/")
            if p.is_symlink():
                continue
            if rel.endswith("/"):
                if p.is_dir() and not any(p.iterdir()):
                    p.rmdir()
            elif p.is_file():
                p.unlink()
        (self.path / SWEEP_MARKER).unlink(missing_ok=True)
        self.release()
        if self.created and not any(self.path.iterdir()):
            self.path.rmdir()

