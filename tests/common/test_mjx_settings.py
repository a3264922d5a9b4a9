"""MJX solver settings: applied to a copy, never to the native model."""
from __future__ import annotations

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.mjx_settings import GRASP_TRIALS
from sr_mjx.grasps.trial_world import build_trial_world


def test_settings_go_to_a_copy_and_the_native_model_keeps_its_own():
    tw = build_trial_world(FETCH_GRIPPER, load_object("009_gelatin_box", "proxy"), 0)
    before = (tw.model.opt.iterations, tw.model.opt.ls_iterations)
    m = GRASP_TRIALS.apply(tw.model)
    assert (m.opt.iterations, m.opt.ls_iterations) == (GRASP_TRIALS.iterations, GRASP_TRIALS.ls_iterations) == (10, 10)
    assert (tw.model.opt.iterations, tw.model.opt.ls_iterations) == before and m.ngeom == tw.model.ngeom
