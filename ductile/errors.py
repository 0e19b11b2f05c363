"""The one exception hierarchy of ``ductile``.

Every error the library raises on purpose derives from :class:`DuctileError`,
so a caller can catch the library's errors without catching its bugs. Errors
about input also derive from :class:`ValueError` (the input has the wrong
value), errors about numbers that stopped being finite from
:class:`FloatingPointError`; a class that replaced a built-in one keeps it
as a second base (:class:`UnknownNameError` is a :class:`KeyError`,
:class:`MissingFileError` a :class:`FileNotFoundError`), so code that caught
the built-in type still catches it. ``tests/test_errors_rule.py`` refuses a
``raise`` of a bare built-in exception class anywhere else in ``ductile``. Each message names where: the file, line and
key of a scene; the JSON path of an oracle input; the element, node and step
of a simulation.

=================================  =================================================
class                              raised when
=================================  =================================================
:class:`InputError`                any bad input (base of the next nine); also a library
                                   call's argument refused (its name and value)
:class:`MeshError`                 a mesh is refused (ids of the offending entities)
:class:`SceneError`                a scene file is refused (file, line, key)
:class:`SweepError`                a sweep file is refused (file, line, key; a SceneError)
:class:`OracleInputError`          an oracle input is refused (JSON path)
:class:`SchemaError`               a JSON schema uses what the validator lacks (schema path)
:class:`ParamError`                a run parameter is refused (table and key)
:class:`MaterialError`             a material is refused (field, JSON key)
:class:`LoadError`                 a load, condition, node selection or obstacle is refused
:class:`ConditionConflictError`    two kinematic conditions prescribe one node component
:class:`ElementError`              an element or a node's star has degenerate, inverted or
                                   non-finite geometry (names it)
:class:`UnknownNameError`          a name is not where it is looked up (a KeyError: preset,
                                   node set, dotted key, summary key)
:class:`MissingFileError`          a named file does not exist (a FileNotFoundError; path)
:class:`CommandError`              a command-line request cannot be carried out
:class:`DirectoryLockedError`      another process writes the directory (a CommandError;
                                   names the directory and the holder's pid)
:class:`DirectoryExistsError`      an output directory holds what the request would
                                   overwrite (a CommandError and a FileExistsError)
:class:`NonFiniteError`            a NaN or infinity appeared (element, step)
:class:`SimulationError`           a run cannot go on (NaN, inverted element)
:class:`TopologyError`             incremental topology disagrees with a rebuild
:class:`RunInterrupted`            SIGINT or SIGTERM asked a run to stop (it stops
                                   cleanly at a step boundary, with a checkpoint)
:class:`SweepInterrupted`          SIGINT or SIGTERM stopped a sweep (its table holds
                                   the cases that finished; ``--resume`` continues)
=================================  =================================================

:class:`StepTooLargeWarning` (a user step above the stable bound),
:class:`MixedMeshWarning` (a mesh file's non-tetrahedral cells dropped) and
:class:`CoarseMeshWarning` (a box meshed with fewer than two elements across)
are the warning classes.
"""

from __future__ import annotations

import os

__all__ = [
    "DuctileError",
    "InputError",
    "MeshError",
    "SceneError",
    "SweepError",
    "OracleInputError",
    "SchemaError",
    "ParamError",
    "MaterialError",
    "LoadError",
    "ConditionConflictError",
    "ElementError",
    "UnknownNameError",
    "MissingFileError",
    "CommandError",
    "DirectoryLockedError",
    "DirectoryExistsError",
    "NonFiniteError",
    "SimulationError",
    "TopologyError",
    "RunInterrupted",
    "SweepInterrupted",
    "StepTooLargeWarning",
    "MixedMeshWarning",
    "CoarseMeshWarning",
]


class DuctileError(Exception):
    """Base of every error that ``ductile`` raises on purpose."""


class InputError(DuctileError, ValueError):
    """Bad input; the message says what is wrong and where."""


class MeshError(InputError):
    """Invalid mesh input (the message names the offending ids)."""


class SceneError(InputError):
    """A scene file is invalid; the message names file, line and key."""


class SweepError(SceneError):
    """A sweep file is invalid; the message names file, line and key."""


class OracleInputError(InputError):
    """Bad oracle input; the message says what is wrong and where (JSON path)."""


class SchemaError(InputError):
    """A JSON schema uses a keyword or type the built-in validator does not implement (its path in the schema)."""


class ParamError(InputError):
    """A parameter value is refused.

    Attributes
    ----------
    key : str
        The parameter's name (its scene key).
    reason : str
        What is wrong, e.g. ``"must be > 0, got -1"``.
    """

    def __init__(self, owner: str, key: str, reason: str) -> None:
        super().__init__(f"{owner} parameter '{key}' {reason}")
        self.key = key
        self.reason = reason


class MaterialError(InputError):
    """A material is refused: a field's value or a key of its JSON form (the message names the field)."""


class LoadError(InputError):
    """A load, boundary condition, node selection or contact obstacle is refused (the message names the field)."""


class ConditionConflictError(InputError):
    """Two kinematic conditions prescribe the same component of the same node.

    Attributes
    ----------
    first, second : int
        Indices of the two conditions in the simulation's condition list.
    """

    def __init__(self, message: str, first: int, second: int) -> None:
        super().__init__(message)
        self.first = first
        self.second = second


class ElementError(DuctileError, ValueError):
    """An element, or the star of a node, has degenerate, inverted or non-finite geometry.

    The message names the element (or node) and the numbers that condemn it. Raised where the geometry
    is needed (the stable step, a node split), at the start of a run or in one.
    """


class UnknownNameError(DuctileError, KeyError):
    """A name is not in the table it is looked up in: a material preset, a node set, a dotted scene key.

    A :class:`KeyError`, so code that looks names up mapping-style keeps catching it; unlike a plain
    ``KeyError`` its text is the message itself, without quotes.
    """

    def __str__(self) -> str:
        return Exception.__str__(self)


class MissingFileError(DuctileError, FileNotFoundError):
    """A file the caller named (scene, mesh, geometry, sweep, results table) does not exist; the message names it."""


class CommandError(DuctileError):
    """An expected failure of a command: printed as one line, exit code 2."""


class DirectoryLockedError(CommandError):
    """A run directory or sweep folder is locked by another writing process.

    Attributes
    ----------
    path : str or None
        The locked directory.
    pid : int or None
        The holder's process id (None when it could not be read).
    """

    def __init__(self, message: str, path: object = None, pid: int | None = None) -> None:
        super().__init__(message)
        self.path = None if path is None else str(path)
        self.pid = pid


class DirectoryExistsError(CommandError, FileExistsError):
    """An output directory holds what the request would overwrite: a file, a run or a sweep.

    The message names the directory and the option that settles it (``-o``, ``--overwrite``, ``--resume``).
    """


class NonFiniteError(DuctileError, FloatingPointError):
    """A NaN or infinity appeared; the message says where (element, step).

    Attributes
    ----------
    element : int or None
        First offending element (or node, as the message says).
    step : int or None
        Step of the failing evaluation.
    """

    def __init__(self, message: str, element: int | None = None, step: int | None = None):
        super().__init__(message)
        self.element = element
        self.step = step


class SimulationError(NonFiniteError):
    """The run cannot go on: NaN, infinity or an inverted element.

    Attributes
    ----------
    step : int
    t : float
        Simulated time of the failing evaluation [s].
    element : int or None
        First offending element.
    """

    def __init__(self, message: str, element: int | None, step: int, t: float):
        super().__init__(message, element=element, step=step)
        self.t = t


class TopologyError(DuctileError):
    """The incremental topology disagrees with a rebuild, or the mesh is non-conforming."""


class RunInterrupted(DuctileError):
    """A signal asked a run to stop; it ended cleanly at a step boundary.

    Attributes
    ----------
    signum : int
        The signal (SIGINT or SIGTERM).
    """

    def __init__(self, signum: int) -> None:
        import signal

        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


class SweepInterrupted(DuctileError):
    """SIGINT (Ctrl-C) or SIGTERM stopped a sweep; the table holds the cases that finished.

    Attributes
    ----------
    path : path or None
        The sweep directory (None when it was not created yet).
    done, total : int
        Cases in the table, and cases of the sweep.
    signum : int
        The signal (SIGINT unless SIGTERM was seen).
    """

    signum: int = 2

    def __init__(self, path: os.PathLike | str | None, done: int, total: int) -> None:
        where = (f"{done} of {total} cases are in {path}/results.jsonl; `ductile sweep ... -o {path} --resume` "
                 f"continues (interrupted cases from their checkpoints)") if path is not None else \
            "before any case ran; nothing was written"
        super().__init__(f"interrupted: {where}")
        self.path, self.done, self.total = path, done, total


class StepTooLargeWarning(UserWarning):
    """A user-given time step exceeds the stable bound."""


class MixedMeshWarning(UserWarning):
    """A mesh file held volume cells other than tetrahedra; they were dropped (the message counts them)."""


class CoarseMeshWarning(UserWarning):
    """A box's element size exceeds its smallest dimension or leaves fewer than two elements across it.

    Often a length typed in the wrong unit (``h = 20`` meaning millimetres for a
    0.2 m box); the message gives h, the dimension and the count across it.
    """
