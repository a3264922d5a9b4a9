"""Strict field checks for project files: every reader walks its parsed JSON through a ``Field``,
which knows where it is (file and path, e.g. ``scenes.json: scenes[3].objects[1].pose``) and
raises the reader's ``FileFormatError`` subclass naming the file, the field and the problem.

Rules shared by every reader: a dictionary has exactly its known keys (a missing or an unknown key
is an error), numbers are finite (booleans are not numbers), integers are integral, ranges are
closed intervals in the field's unit.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import FileFormatError


class Field:
    """A value read from a file at ``path`` (a dotted/indexed field name) of file ``where``."""

    def __init__(self, value, where: str, path: str = "", error: type[FileFormatError] = FileFormatError):
        self.value, self.where, self.path, self.error = value, where, path, error

    # -- navigation ------------------------------------------------------------------------
    def fail(self, problem: str):
        name = f" {self.path}:" if self.path else ""
        raise self.error(f"{self.where}:{name} {problem}")

    def _child(self, value, name: str) -> "Field":
        path = f"{self.path}{name}" if name.startswith("[") or not self.path else f"{self.path}.{name}"
        return Field(value, self.where, path, self.error)

    def expect_format(self, name: str, label: str) -> None:
        """Fail early, with a plain message, when the value is not a ``{"format": name}`` object."""
        fmt = self.value.get("format") if isinstance(self.value, dict) else None
        if fmt != name:
            self.fail(f"not an sr_mjx {label} file (format {fmt!r}, expected {name!r})")

    def dict(self, required=(), optional=()) -> dict[str, "Field"]:
        """The value as a dict with exactly the ``required`` keys and some of the ``optional`` ones."""
        if not isinstance(self.value, dict):
            keys = sorted(set(required) | set(optional))
            self.fail(f"expected an object{f' with keys {keys}' if keys else ''}, got {_kind(self.value)}")
        missing = [k for k in required if k not in self.value]
        if missing:
            self.fail(f"missing key(s) {missing}")
        unknown = [k for k in self.value if k not in required and k not in optional]
        if unknown:
            self.fail(f"unknown key(s) {sorted(map(str, unknown))[:5]}; expected {sorted(set(required) | set(optional))}")
        return {k: self._child(v, k) for k, v in self.value.items()}

    def mapping(self, required=()) -> dict[str, "Field"]:
        """The value as a dict with the ``required`` keys and any others (ids, versions, notes:
        keys the reader checks itself)."""
        return self.dict(required=required, optional=tuple(self.value) if isinstance(self.value, dict) else ())

    def list(self, min_len: int = 0, max_len: int | None = None, length: int | None = None) -> list["Field"]:
        if not isinstance(self.value, list):
            self.fail(f"expected a list, got {_kind(self.value)}")
        n = len(self.value)
        if length is not None and n != length:
            self.fail(f"expected {length} entries, got {n}")
        if n < min_len or (max_len is not None and n > max_len):
            self.fail(f"expected {min_len}..{max_len if max_len is not None else 'any'} entries, got {n}")
        return [self._child(v, f"[{i}]") for i, v in enumerate(self.value)]

    # -- scalars ---------------------------------------------------------------------------
    def str(self, choices=None, max_len: int = 4096) -> str:
        if not isinstance(self.value, str):
            self.fail(f"expected a string, got {_kind(self.value)}")
        if len(self.value) > max_len:
            self.fail(f"string of {len(self.value)} characters is longer than {max_len}")
        if choices is not None and self.value not in choices:
            self.fail(f"{self.value!r} is not one of {sorted(choices)}")
        return self.value

    def bool(self) -> bool:
        if not isinstance(self.value, bool):
            self.fail(f"expected true or false, got {_kind(self.value)}")
        return self.value

    def int(self, lo: int | None = None, hi: int | None = None) -> int:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and not (math.isfinite(v) and v.is_integer())):
            self.fail(f"expected an integer, got {_kind(v)}")
        v = int(v)
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            self.fail(f"{v} is outside [{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]")
        return v

    def float(self, lo: float | None = None, hi: float | None = None, unit: str = "") -> float:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"expected a number, got {_kind(v)}")
        try:
            v = float(v)
        except OverflowError:  # an integer literal beyond float range (JSON allows any length)
            self.fail(f"expected a finite number, got an integer of {len(str(abs(v)))} digits")
        if not math.isfinite(v):
            self.fail(f"expected a finite number, got {v}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            u = f" {unit}" if unit else ""
            self.fail(f"{v:g}{u} is outside [{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]{u}")
        return v

    def optional(self, fn: str, *args, **kwargs):
        """``None`` when the value is null, else the check ``fn`` (e.g. ``"float"``)."""
        return None if self.value is None else getattr(self, fn)(*args, **kwargs)

    # -- arrays ----------------------------------------------------------------------------
    def vector(self, length: int, lo: float | None = None, hi: float | None = None) -> np.ndarray:
        """A list of ``length`` finite numbers as a float array."""
        return np.array([f.float(lo, hi) for f in self.list(length=length)], dtype=np.float64)

    def matrix(self, cols: int, min_rows: int = 0, max_rows: int | None = None) -> np.ndarray:
        """A list of rows of ``cols`` finite numbers as a (rows, cols) float array."""
        rows = self.list(min_len=min_rows, max_len=max_rows)
        ok = all(isinstance(r, list) and len(r) == cols and all(type(x) is float or (type(x) is int and abs(x) < 2**1023) for x in r)
                 for r in self.value)
        arr = np.array(self.value, dtype=np.float64) if ok and rows else np.zeros((0, cols))
        if not ok or not np.all(np.isfinite(arr)):  # the slow path names the bad entry, or reads what the fast one could not
            arr = np.stack([r.vector(cols) for r in rows]) if rows else np.zeros((0, cols))
        return arr

    def pose(self) -> np.ndarray:
        """A pose ``[x, y, z, qx, qy, qz, qw]`` (metres; a quaternion of unit length within 1e-3)."""
        p = self.vector(7, -1e3, 1e3)
        n = float(np.linalg.norm(p[3:]))
        if abs(n - 1.0) > 1e-3:
            self.fail(f"quaternion [qx qy qz qw] must have unit length, got |q| = {n:.6g}")
        return p


def _kind(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, (int, float)):
        return f"the number {v!r}"
    if isinstance(v, str):
        return f"the string {v[:40]!r}"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "an object"
    return type(v).__name__
