import shutil

import numpy as np

import pytest

from sr_mjx.pipeline import JobConfig, generate, read_jsonl, select_stage
from sr_mjx.scenes import load_scenes

CFG = JobConfig(n_candidates=700, chunk=256, seed=3, reach_resolution=0.04)  # last chunk partly used


def _job_dir(tmp_path, coarse_reach_dir, name):
    d = tmp_path / name
    d.mkdir()
    for f in coarse_reach_dir.iterdir():
        shutil.copy(f, d / f.name)
    return d


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, coarse_reach_dir):
    d = _job_dir(tmp_path_factory.mktemp("job"), coarse_reach_dir, "full")
    counts = generate(CFG, d, progress=False)
    return d, counts


def test_filter_counts_add_up(full_run):
    """Every sampled candidate is counted once: rejected by one filter or surviving."""
    d, c = full_run
    assert c["sampled"] == CFG.n_candidates
    assert c["rejected_footprint"] + c["rejected_reach"] + c["rejected_settle"] + c["survivors"] == c["sampled"]
    assert c["passed_settle"] == c["survivors"] > 20


def test_resumed_run_matches_uninterrupted(full_run, tmp_path, coarse_reach_dir):
    """A run stopped after one chunk and resumed gives exactly the uninterrupted survivors."""
    d, _ = full_run
    r = _job_dir(tmp_path, coarse_reach_dir, "resumed")
    generate(CFG, r, progress=False, stop_after_chunks=1)
    assert len(read_jsonl(r / "progress.jsonl")) == 1
    with open(r / "survivors.jsonl", "a") as f:  # a crash mid-write leaves a torn line
        f.write('{"chunk": 1, "index"')
    generate(CFG, r, resume=True, progress=False)
    key = lambda rows: sorted((x["chunk"], x["index"], tuple(x["objects"])) for x in rows)  # noqa: E731
    assert key(read_jsonl(r / "survivors.jsonl")) == key(read_jsonl(d / "survivors.jsonl"))


def test_same_seed_identical_scene_files(full_run, tmp_path, coarse_reach_dir):
    """Two runs with the same seed write identical selected scene files."""
    d, _ = full_run
    other = _job_dir(tmp_path, coarse_reach_dir, "again")
    generate(CFG, other, progress=False)
    a = select_stage(CFG, d, n=6, count_range=(0, 4), require_plan=False)
    b = select_stage(CFG, other, n=6, count_range=(0, 4), require_plan=False)
    assert a["score_nats"] == b["score_nats"]
    assert (d / "scenes_selected.json").read_text() == (other / "scenes_selected.json").read_text()


def test_selected_scenes_are_valid_files(full_run):
    """The selected set loads through the validating loader (objects on the table, orders match)."""
    d, _ = full_run
    select_stage(CFG, d, n=6, count_range=(0, 4), require_plan=False)
    scenes, header = load_scenes(d / "scenes_selected.json")
    assert len(scenes) == 6 and all(len(s.objects) == 5 for s in scenes)


def test_replica_keeps_published_objects_and_orders(tmp_path, coarse_reach_dir):
    """The replica stage places exactly the published object list of each reference scene, passes
    it through the same filters, and keeps both published pick orders."""
    import json

    from sr_mjx.pipeline import replica_stage

    objs = ["003_cracker_box", "005_tomato_soup_can", "024_bowl", "025_mug", "011_banana"]
    ref = {"scenes": [{"scene_id": 7, "nearest_first": objs, "random": objs[::-1]}]}
    (tmp_path / "ref.json").write_text(json.dumps(ref))
    d = _job_dir(tmp_path, coarse_reach_dir, "replica")
    out = replica_stage(CFG, d, tmp_path / "ref.json", batch=64, max_batches=4, plan=False)
    assert out["scenes"] == 1
    scenes, _ = load_scenes(d / "scenes_replica.json")
    s = scenes[0]
    assert sorted(o.object_id for o in s.objects) == sorted(objs)
    assert s.order_near_to_far == objs and s.order_random == objs[::-1]


def test_replica_with_unreadable_reference_is_a_clear_error(tmp_path):
    from sr_mjx.errors import SrMjxError
    from sr_mjx.pipeline import replica_stage

    with pytest.raises(SrMjxError, match="nope.json"):
        replica_stage(CFG, tmp_path, tmp_path / "nope.json")


def test_order_disagreement_counts_swapped_pairs():
    from sr_mjx.pipeline import order_disagreement

    ref = ["a", "b", "c", "d"]
    assert order_disagreement(ref, ref) == 0
    assert order_disagreement(["b", "a", "c", "d"], ref) == 1
    assert order_disagreement(ref[::-1], ref) == 6


def _scene_hulls(scene):
    """Exact XY convex hulls (CCW) of each object's collision geometry at its scene pose."""
    from scipy.spatial import ConvexHull

    from sr_mjx.grasps import xyzquat_to_pose
    from sr_mjx.objects import load_object

    hulls = []
    for o in scene.objects:
        T = xyzquat_to_pose(o.pose)
        pts = np.vstack([p.vertices for p in load_object(o.object_id, "proxy").collision_parts]) @ T[:3, :3].T + T[:3, 3]
        xy = pts[:, :2]
        hulls.append(xy[ConvexHull(xy).vertices])
    return hulls


def test_planned_selection_has_plans_and_clear_footprints(full_run, tmp_path):
    """With the OMPL filter on, every selected scene has a plan for every object (planned again
    here, independently of the stored verdicts), no two objects' exact footprints overlap, and
    every object lies on the table top."""
    from dataclasses import replace

    from sr_mjx.footprints import polygons_overlap_np
    from sr_mjx.pipeline import _plan_scene_worker, plan_stage
    from sr_mjx.world import TableSpec

    d, _ = full_run
    cfg = replace(CFG, max_planned=8, plan_workers=1)
    plan_stage(cfg, d, progress=False)
    select_stage(cfg, d, n=2, count_range=(0, 2), require_plan=True)
    scenes, _ = load_scenes(d / "scenes_selected.json")
    assert len(scenes) == 2 and all("ompl" in s.filters_passed for s in scenes)
    table = TableSpec()
    for s in scenes:
        row = {"chunk": s.meta["chunk"], "index": s.meta["index"], "objects": [o.object_id for o in s.objects],
               "poses": [list(o.pose) for o in s.objects], "stable_poses": [o.stable_pose for o in s.objects]}
        verdict = _plan_scene_worker((row, cfg.robot, cfg.source, table.to_dict(), str(d / "grasps"), 24, cfg.ycb_root))
        assert verdict["feasible"], verdict
        hulls = _scene_hulls(s)
        for i in range(len(hulls)):
            assert table.contains_xy(hulls[i]).all()
            for j in range(i + 1, len(hulls)):
                assert not polygons_overlap_np(hulls[i], hulls[j]), (s.scene_id, i, j)
