"""JSONL reading: a torn tail is dropped, a damaged finished line is an error and stays."""
from __future__ import annotations

import pytest

from sr_mjx.common.errors import FileFormatError
from sr_mjx.common.jsonl import read_jsonl


def test_a_torn_tail_is_dropped_and_cut_off_on_repair(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_text('{"a": 1}\n{"a": 2}\n{"a": ')
    with pytest.warns(UserWarning, match="torn last line 3"):
        assert read_jsonl(path, repair=True) == [{"a": 1}, {"a": 2}]
    assert path.read_text() == '{"a": 1}\n{"a": 2}\n'


def test_a_damaged_last_line_that_ends_in_a_newline_is_an_error_and_stays(tmp_path):
    """An append writes whole lines, so no crash leaves a bad line with its newline: it is damage,
    named, and the file is not cut (it used to be dropped as 'torn', losing a finished row)."""
    path = tmp_path / "rows.jsonl"
    path.write_text('{"a": 1}\nx\n')
    with pytest.raises(FileFormatError, match="line 2"):
        read_jsonl(path, repair=True)
    assert path.read_text() == '{"a": 1}\nx\n'
