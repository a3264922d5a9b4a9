import pytest

from sr_mjx.common.lift_rule import HELD_SLIP, LIFT_SHARE, held_through_lift


def test_object_risen_half_the_lift_with_little_slip_is_held():
    assert held_through_lift(LIFT_SHARE * 0.25, 0.25, 0.01, 1)


def test_object_risen_less_than_half_the_lift_is_not_held():
    assert not held_through_lift(LIFT_SHARE * 0.25 - 0.001, 0.25, 0.0, 2)


def test_object_slid_further_than_the_slip_bound_is_not_held():
    assert not held_through_lift(0.25, 0.25, HELD_SLIP + 0.001, 2)


def test_object_touching_no_finger_is_not_held():
    assert not held_through_lift(0.25, 0.25, 0.0, 0)


@pytest.mark.parametrize("rise, slip", [(None, 0.0), (0.25, None)])
def test_unmeasured_rise_or_slip_is_not_held(rise, slip):
    assert not held_through_lift(rise, 0.25, slip, 2)
