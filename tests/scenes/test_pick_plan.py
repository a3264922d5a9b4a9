"""``sr-mjx plan`` is the scene job's planner: every object of every selected scene plans through
it, and every stage of every such pick passes the independent audit (mesh world, 0.005 rad)."""
import json

from sr_mjx.cli import main
from sr_mjx.plan.audit import audit_model, audit_pick
from sr_mjx.plan.description import WorldDescription
from sr_mjx.plan.pick import STAGES, PickResult
from sr_mjx.scenes.files import load_scenes


def test_every_selected_object_plans_through_the_cli_and_passes_the_audit(planned_selection, tmp_path, capsys):
    """For each object of each selected scene: ``sr-mjx plan --scene FILE --scene-id N --object ID``
    plans the whole pick (the job's filter said it would), and its trajectories have no unallowed
    contact when re-checked densely with the carried object moved with the hand."""
    d, _ = planned_selection
    scenes, _ = load_scenes(d / "scenes_selected.json")
    for s in scenes:
        world = WorldDescription(s.robot, s.table.to_dict(), [(o.object_id, s.source, tuple(o.pose)) for o in s.objects]).build()
        model = audit_model(world)
        for o in s.objects:
            out = tmp_path / f"{s.scene_id}_{o.object_id}.json"
            assert main(["plan", "--scene", str(d / "scenes_selected.json"), "--scene-id", str(s.scene_id), "--object", o.object_id,
                         "--out", str(out), "--json"]) == 0
            summary = json.loads(capsys.readouterr().out)
            assert summary["success"], (s.scene_id, o.object_id, summary["reason"])
            pick = PickResult.load(out)
            assert list(pick.stages) == list(STAGES)
            audit = audit_pick(world, pick, o.object_id, model=model)
            assert audit.states > 500 and not audit.violations, audit.violations[:5]


def test_the_cli_reads_the_scene_source_not_the_environment(planned_selection, tmp_path, monkeypatch, capsys):
    """A proxy scene is planned against the proxies even with ``SR_MJX_YCB_ROOT`` set."""
    d, _ = planned_selection
    scenes, _ = load_scenes(d / "scenes_selected.json")
    s, o = scenes[0], scenes[0].objects[0]
    monkeypatch.setenv("SR_MJX_YCB_ROOT", str(tmp_path / "no_such_ycb"))
    out = tmp_path / "p.json"
    assert main(["plan", "--scene", str(d / "scenes_selected.json"), "--scene-id", str(s.scene_id), "--object", o.object_id,
                 "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["success"]


def test_the_plan_commands_seed_moves_every_objects_planning_seed_and_zero_keeps_the_jobs():
    """``sr-mjx plan --seed`` used to be overridden by the per-object reseed: now seed 0 gives the
    scene job's own seed and any other seed another one, for every (scene, object)."""
    from sr_mjx.scenes.pick_plan import object_seed

    keys = [((0, 3), "003_cracker_box"), ((7, 0), "011_banana"), ((2, 9), "025_mug")]
    job = [(k[0] * 1_000_003 + k[1] * 7919 + sum(ord(c) * 131 ** (len(o) - 1 - i) for i, c in enumerate(o))) % (2**31 - 1)
           for k, o in keys]
    assert [object_seed(k, o) for k, o in keys] == [object_seed(k, o, 0) for k, o in keys] == job
    assert all(object_seed(k, o, 5) != j for (k, o), j in zip(keys, job))
