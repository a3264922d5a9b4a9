"""The field checker's numbers: an integer beyond float range is a named file error, not an
OverflowError traceback."""
from __future__ import annotations

import pytest

from sr_mjx.common.errors import FileFormatError
from sr_mjx.common.validate import Field

HUGE = 10**400  # JSON allows an integer literal of any length


@pytest.mark.parametrize("value, check", [(HUGE, lambda f: f.float()), ([1.0, HUGE], lambda f: f.vector(2)),
                                          ([[0.0, -HUGE]], lambda f: f.matrix(2))], ids=["float", "vector", "matrix"])
def test_an_integer_beyond_float_range_is_a_file_error_naming_the_file(value, check):
    with pytest.raises(FileFormatError, match=r"cam\.json.*finite number"):
        check(Field(value, "cam.json"))


def test_a_large_but_finite_integer_still_reads():
    assert Field([[10**300, 1]], "m.json").matrix(2)[0, 0] == pytest.approx(1e300)


def test_an_integer_near_the_float_maximum_reads_as_its_value_not_as_an_empty_matrix():
    """2**1023 is finite as a float but too large for the fast path's integer test: the matrix is
    read entry by entry (it came back empty, which a 4 x 4 reader then indexed out of bounds)."""
    m = Field([[2**1023, 1]], "m.json").matrix(2)
    assert m.shape == (1, 2) and m[0, 0] == float(2**1023)
