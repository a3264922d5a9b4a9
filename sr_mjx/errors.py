"""One exception family for sr_mjx: every error names the bad value and what was expected."""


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
