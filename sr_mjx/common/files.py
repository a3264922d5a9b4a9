"""Durable file writes and strict JSON reading for every project file.

Writes:
- ``atomic_write_text`` / ``atomic_write_json``: a temporary file in the same directory, flushed
  and fsynced, renamed over the target, then the directory fsynced. A crash at any moment leaves
  either the old file or the new one, never a mix.
- ``append_text``: one append of whole lines, flushed and fsynced (the JSONL files of long runs).

Fault injection (for the crash tests): with ``SR_MJX_KILL_AT_WRITE=k`` in the environment the
process kills itself (SIGKILL, no clean-up) in the middle of its k-th durable write: an atomic
write dies after the temporary file is written and before the rename, an append after half of its
bytes reached the disk (a torn last line). Every durable write of the package goes through here,
so a test can stop a run at each write point in turn.

Reading: ``read_json`` decodes UTF-8 strictly, rejects NaN / Infinity literals, deep nesting and
oversized files, and raises ``FileFormatError`` naming the file and the problem.
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
from pathlib import Path

from .errors import FileFormatError

KILL_ENV = "SR_MJX_KILL_AT_WRITE"
MAX_JSON_BYTES = 512 * 2**20  # larger files are refused rather than read into memory
MAX_DEPTH = 64  # nesting deeper than any project file

_writes = 0


def _kill_point() -> bool:
    """Count one durable write; True when this is the write the environment asked to die in."""
    global _writes
    _writes += 1
    target = os.environ.get(KILL_ENV)
    return bool(target) and _writes == int(target)


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # some file systems do not open directories
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Replace ``path`` by ``data`` atomically (temporary file + fsync + rename + directory fsync)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:  # a full disk or an interrupt: leave no temporary behind
        tmp.unlink(missing_ok=True)
        raise
    if _kill_point():
        _die()
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_png(path: str | os.PathLike, image, **options) -> Path:
    """A PIL image as PNG (``options`` for PIL's PNG writer, e.g. ``optimize=True``), written
    atomically (``atomic_write_bytes``)."""
    import io

    buf = io.BytesIO()
    image.save(buf, format="PNG", **options)
    return atomic_write_bytes(path, buf.getvalue())


def atomic_write_json(path: str | os.PathLike, obj, indent: int | None = 1) -> Path:
    """``obj`` as JSON (NaN and infinities refused: they are not JSON), written atomically."""
    try:
        text = json.dumps(obj, indent=indent, allow_nan=False)
    except ValueError as exc:
        raise FileFormatError(f"{str(path)!r}: refusing to write a non-finite number ({exc})") from exc
    return atomic_write_text(path, text)


def append_text(path: str | os.PathLike, text: str) -> None:
    """Append ``text`` (whole lines) to ``path``, flushed and fsynced before returning (and the
    directory fsynced when the append created the file)."""
    data = text.encode("utf-8")
    created = not os.path.exists(path)
    with open(path, "ab") as f:
        if _kill_point():
            f.write(data[: max(1, len(data) // 2)])
            f.flush()
            os.fsync(f.fileno())
            _die()
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    if created:  # the new file's directory entry must survive a power loss too
        _fsync_dir(Path(path).parent)


def _reject_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows")


def _depth(obj, limit: int) -> int:
    """Nesting depth of a parsed JSON value (iterative: deep input cannot overflow the stack)."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        value, d = stack.pop()
        if d > limit:
            return d
        deepest = max(deepest, d)
        if isinstance(value, dict):
            stack.extend((v, d + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, d + 1) for v in value)
    return deepest


def parse_json(text: str, where: str, error: type[FileFormatError] = FileFormatError):
    """Parse one JSON document strictly (see ``read_json``); ``where`` names it in errors."""
    try:
        value = json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise error(f"{where}: JSON nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError is a ValueError
        raise error(f"{where}: not valid JSON ({exc})") from None
    if _depth(value, MAX_DEPTH) > MAX_DEPTH:
        raise error(f"{where}: JSON nested deeper than {MAX_DEPTH} levels")
    return value


def read_text(path: str | os.PathLike, what: str = "file", error: type[FileFormatError] = FileFormatError) -> str:
    """The UTF-8 text of ``path``; a missing, unreadable, oversized or non-UTF-8 file is a
    ``FileFormatError`` naming it (``what`` says what kind of file was expected)."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise error(f"{what} {str(path)!r} does not exist") from None
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc}") from None
    if path.is_dir():
        raise error(f"{what} {str(path)!r} is a directory, not a file")
    if size > MAX_JSON_BYTES:
        raise error(f"{what} {str(path)!r} is {size / 2**20:.0f} MiB; larger than any {what} ({MAX_JSON_BYTES / 2**20:.0f} MiB)")
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc}") from None


def read_json(path: str | os.PathLike, what: str = "file", error: type[FileFormatError] = FileFormatError):
    """Parse the JSON file ``path`` strictly: UTF-8 only, no NaN / Infinity, at most
    ``MAX_DEPTH`` levels, at most ``MAX_JSON_BYTES``; errors name the file."""
    return parse_json(read_text(path, what, error), f"{what} {str(path)!r}", error)


def check_writable_dir(path: str | os.PathLike, what: str = "output directory") -> Path:
    """Create ``path`` if needed and prove a file can be written there, before long work starts."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".sr_mjx_write_test{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise FileFormatError(f"cannot write to {what} {str(path)!r}: {exc.strerror or exc}") from None
    return path


def check_writable_file(path: str | os.PathLike, what: str = "output file") -> Path:
    """Prove ``path`` can be written (its directory exists or can be made, and is writable)."""
    path = Path(path)
    if path.is_dir():
        raise FileFormatError(f"{what} {str(path)!r} is a directory")
    check_writable_dir(path.parent, f"directory of the {what}")
    return path
