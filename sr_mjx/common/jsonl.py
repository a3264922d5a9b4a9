"""JSONL files for long runs: rows appended and fsynced one batch at a time (``files.append_text``),
read back strictly.

Reading rules:
- a torn last line (a crash in the middle of an append: text after the final newline) is dropped
  with a warning, and ``repair=True`` cuts it off the file before more rows are appended;
- a bad line that ends in a newline, the last one included, is an error naming the file and the
  line: an append writes whole lines, so a cut never ends at a newline inside a bad line; the
  file was damaged or written by something else, and a finished row must not be cut off;
- each row is checked by the caller's ``parse_row(Field)`` (its error names file and line too).
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Callable

from .errors import FileFormatError
from .files import append_text, atomic_write_text, parse_json, read_text
from .validate import Field


def append_jsonl(path: Path, rows: list[dict]) -> None:
    """Append ``rows`` as JSON lines in one fsynced write (NaN and infinities refused)."""
    if not rows:
        return
    try:
        text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
    except ValueError as exc:
        raise FileFormatError(f"{str(path)!r}: refusing to write a non-finite number ({exc})") from exc
    append_text(path, text)


def read_jsonl(path: Path, parse_row: Callable[[Field], object] | None = None, repair: bool = False) -> list:
    """The rows of a JSONL file (``[]`` when it does not exist), each passed through ``parse_row``
    when given. See the module docstring for torn and bad lines."""
    path = Path(path)
    if not path.is_file():
        return []
    text = read_text(path, "JSONL file")
    lines = text.split("\n")
    complete, tail = lines[:-1], lines[-1]  # text ends with "\n" when the last append finished
    rows = []
    for i, line in enumerate(complete):
        where = f"{str(path)!r} line {i + 1}"
        value = parse_json(line, where)
        rows.append(parse_row(Field(value, where)) if parse_row else value)
    if tail:
        _torn(path, len(complete) + 1, text[: len(text) - len(tail)], repair)
    return rows


def _torn(path: Path, line: int, keep: str, repair: bool) -> None:
    warnings.warn(f"{path}: dropping torn last line {line} (a run stopped in the middle of writing it)", stacklevel=3)
    if repair:
        atomic_write_text(path, keep)


def rewrite_jsonl(path: Path, rows: list[dict]) -> None:
    """Replace the whole file by ``rows`` atomically (a crash leaves the old file or the new one)."""
    atomic_write_text(path, "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows))



def sum_fields(rows: list[dict], skip: tuple[str, ...] = ("chunk",)) -> dict:
    """Field-wise sums of the numeric rows of a progress file (the fields in ``skip`` left out)."""
    total: dict[str, float] = {}
    for r in rows:
        for k, v in r.items():
            if k not in skip:
                total[k] = total.get(k, 0) + v
    return total
