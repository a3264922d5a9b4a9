"""Atomic writes: the file appears whole or not at all, with no temporary left behind."""
from __future__ import annotations

import numpy as np
import pytest

from sr_mjx.common.errors import FileFormatError
from sr_mjx.common.files import atomic_write_json, atomic_write_png, read_json


def test_a_png_written_atomically_reads_back_and_leaves_no_temporary(tmp_path):
    from PIL import Image

    pixels = np.arange(48, dtype=np.uint8).reshape(4, 4, 3)
    path = atomic_write_png(tmp_path / "sheets" / "a.png", Image.fromarray(pixels))
    assert np.array_equal(np.asarray(Image.open(path)), pixels)
    assert [p.name for p in path.parent.iterdir()] == ["a.png"]


def test_json_with_a_nan_is_refused_and_nothing_is_written(tmp_path):
    with pytest.raises(FileFormatError, match="non-finite"):
        atomic_write_json(tmp_path / "x.json", {"a": float("nan")})
    assert not any(tmp_path.iterdir())
    assert read_json(atomic_write_json(tmp_path / "y.json", {"a": 1.5})) == {"a": 1.5}


def test_an_atomic_write_that_fails_leaves_no_temporary_file(tmp_path, monkeypatch):
    """A write that raises half-way (a full disk) leaves the old file and no .tmp behind."""
    import os

    from sr_mjx.common.files import atomic_write_bytes

    path = tmp_path / "a.json"
    path.write_bytes(b"old")

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space"):
        atomic_write_bytes(path, b"new")
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
