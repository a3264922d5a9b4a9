"""The SceneReplica-20 replica keeps the published objects and orders; bad references fail clearly."""
import pytest

from sr_mjx.scenes.files import load_scenes

from .helpers import CFG, job_dir


def test_replica_keeps_published_objects_and_orders(tmp_path, coarse_reach_dir):
    """The replica stage places exactly the published object list of each reference scene, passes
    it through the same filters, and keeps both published pick orders."""
    import json

    from sr_mjx.scenes.replica import replica_stage

    objs = ["003_cracker_box", "005_tomato_soup_can", "024_bowl", "025_mug", "011_banana"]
    ref = {"scenes": [{"scene_id": 7, "nearest_first": objs, "random": objs[::-1]}]}
    (tmp_path / "ref.json").write_text(json.dumps(ref))
    d = job_dir(tmp_path, coarse_reach_dir, "replica")
    out = replica_stage(CFG, d, tmp_path / "ref.json", batch=64, max_batches=4, plan=False)
    assert out["scenes"] == 1
    scenes, _ = load_scenes(d / "scenes_replica.json")
    s = scenes[0]
    assert sorted(o.object_id for o in s.objects) == sorted(objs)
    assert s.order_near_to_far == objs and s.order_random == objs[::-1]


def test_replica_with_unreadable_reference_is_a_clear_error(tmp_path):
    from sr_mjx.common.errors import SrMjxError
    from sr_mjx.scenes.replica import replica_stage

    with pytest.raises(SrMjxError, match="nope.json"):
        replica_stage(CFG, tmp_path, tmp_path / "nope.json")


def test_order_disagreement_counts_swapped_pairs():
    from sr_mjx.scenes.replica import order_disagreement

    ref = ["a", "b", "c", "d"]
    assert order_disagreement(ref, ref) == 0
    assert order_disagreement(["b", "a", "c", "d"], ref) == 1
    assert order_disagreement(ref[::-1], ref) == 6


def test_a_reference_scene_of_two_objects_is_refused_naming_the_field(tmp_path):
    import json

    from sr_mjx.common.errors import SrMjxError
    from sr_mjx.scenes.replica import load_reference

    objs = ["003_cracker_box", "024_bowl"]
    (tmp_path / "ref.json").write_text(json.dumps({"scenes": [{"scene_id": 1, "nearest_first": objs, "random": objs}]}))
    with pytest.raises(SrMjxError, match="nearest_first"):
        load_reference(tmp_path / "ref.json")
