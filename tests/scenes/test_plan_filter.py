"""The OMPL filter: selected scenes re-plan independently and have clear exact footprints."""
from sr_mjx.scenes.files import load_scenes

from .helpers import scene_hulls


def test_planned_selection_has_plans_and_clear_footprints(planned_selection):
    """With the OMPL filter on, every selected scene has a plan for every object (planned again
    here, independently of the stored verdicts), no two objects' exact footprints overlap, and
    every object lies on the table top."""
    from sr_mjx.scenes.footprints import polygons_overlap_np
    from sr_mjx.scenes.plan_filter import plan_survivor
    from sr_mjx.world.table import TableSpec

    d, cfg = planned_selection
    scenes, _ = load_scenes(d / "scenes_selected.json")
    assert len(scenes) == 2 and all("ompl" in s.filters_passed for s in scenes)
    table = TableSpec()
    for s in scenes:
        row = {"chunk": s.meta["chunk"], "index": s.meta["index"], "objects": [o.object_id for o in s.objects],
               "poses": [list(o.pose) for o in s.objects], "stable_poses": [o.stable_pose for o in s.objects]}
        verdict = plan_survivor((row, cfg.robot, cfg.source, table.to_dict(), str(d / "grasps"), cfg.ycb_root))
        assert verdict["feasible"], verdict
        hulls = scene_hulls(s)
        for i in range(len(hulls)):
            assert table.contains_xy(hulls[i]).all()
            for j in range(i + 1, len(hulls)):
                assert not polygons_overlap_np(hulls[i], hulls[j]), (s.scene_id, i, j)
