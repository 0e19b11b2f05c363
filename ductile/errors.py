"""The one exception hierarchy of ``ductile``.

Every error the library raises on purpose derives from :class:`DuctileError`,
so a caller can catch the library's errors without catching its bugs. Errors
about input also derive from :class:`ValueError` (the input has the wrong
value), errors about numbers that stopped being finite from
:class:`FloatingPointError`. Each message names where: the file, line and
key of a scene; the JSON path of an oracle input; the element, node and step
of a simulation.

=================================  =================================================
class                              raised when
=================================  =================================================
:class:`InputError`                any bad input (base of the next seven)
:class:`MeshError`                 a mesh is refused (ids of the offending entities)
:class:`SceneError`                a scene file is refused (file, line, key)
:class:`SweepError`                a sweep file is refused (file, line, key; a SceneError)
:class:`OracleInputError`          an oracle input is refused (JSON path)
:class:`ParamError`                a run parameter is refused (table and key)
:class:`ConditionConflictError`    two kinematic conditions prescribe one node component
:class:`CommandError`              a command-line request cannot be carried out
:class:`DirectoryLockedError`      another process writes the directory (a CommandError;
                                   names the directory and the holder's pid)
:class:`NonFiniteError`            a NaN or infinity appeared (element, step)
:class:`SimulationError`           a run cannot go on (NaN, inverted element)
:class:`TopologyError`             incremental topology disagrees with a rebuild
:class:`RunInterrupted`            SIGINT or SIGTERM asked a run to stop (it stops
                                   cleanly at a step boundary, with a checkpoint)
=================================  =================================================

:class:`StepTooLargeWarning` (a user step above the stable bound) and
:class:`MixedMeshWarning` (a mesh file's non-tetrahedral cells dropped) are
the warning classes.
"""

from __future__ import annotations

__all__ = [
    "DuctileError",
    "InputError",
    "MeshError",
    "SceneError",
    "SweepError",
    "OracleInputError",
    "ParamError",
    "ConditionConflictError",
    "CommandError",
    "DirectoryLockedError",
    "NonFiniteError",
    "SimulationError",
    "TopologyError",
    "RunInterrupted",
    "StepTooLargeWarning",
    "MixedMeshWarning",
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


class StepTooLargeWarning(UserWarning):
    """A user-given time step exceeds the stable bound."""


class MixedMeshWarning(UserWarning):
    """A mesh file held volume cells other than tetrahedra; they were dropped (the message counts them)."""
