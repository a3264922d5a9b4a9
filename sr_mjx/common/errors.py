"""One exception family for sr_mjx: every error names the bad value and what was expected."""
from __future__ import annotations


class SrMjxError(Exception):
    """Base class of all sr_mjx errors."""


class UnknownObjectError(SrMjxError, KeyError):
    """An object id that is not one of the 16 SceneReplica YCB objects."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


class UnknownRobotError(SrMjxError, KeyError):
    """A robot name that has no RobotSpec."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class YcbRootError(SrMjxError, FileNotFoundError):
    """A YCB directory that is missing or lacks an object's mesh."""


class MeshError(SrMjxError, ValueError):
    """A mesh file that cannot be read or is degenerate (no volume, NaN vertices, ...)."""


class WorldError(SrMjxError, ValueError):
    """A world that cannot be composed (bad pose, bad table, MJX-incompatible geometry)."""


class SimulationError(SrMjxError, RuntimeError):
    """A simulation that produced a non-finite state."""


class PlanningError(SrMjxError, ValueError):
    """A planning request that cannot be run as given (unknown planner or object, bad shapes)."""


class FileFormatError(SrMjxError, ValueError):
    """A project file that is missing, truncated, malformed or physically impossible; the message
    names the file, the field and the problem."""


class SceneFileError(FileFormatError):
    """A scene file that is missing, truncated, malformed or describes an impossible scene."""


class RenderError(SrMjxError, ValueError):
    """A camera, image size or render request that cannot be rendered (names the bad value)."""


class RenderBackendError(SrMjxError, RuntimeError):
    """No offscreen OpenGL backend (EGL or OSMesa) could be started on this machine."""
