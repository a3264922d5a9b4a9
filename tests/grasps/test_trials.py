import numpy as np
import pytest

from sr_mjx.assets.gripper import FETCH_GRIPPER
from sr_mjx.assets.objects import load_object
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.sampling import generate_grasp_set
from sr_mjx.grasps.topdown import topdown_grasp
from sr_mjx.grasps.trial_world import build_trial_world, object_world_pose
from sr_mjx.grasps.trials import OUTCOMES, make_trials, run_trials, score_grasp_set


def _standing_pose(obj):
    """The stable pose that holds the object's centre highest above the table: standing upright
    (the narrowest footprint ties between the sugar box's standing and side poses)."""
    return int(np.argmax(obj.stable_poses.transforms[:, 2, 3]))


@pytest.fixture(scope="module")
def sugar():
    obj = load_object("004_sugar_box", "proxy")
    k = _standing_pose(obj)
    return obj, k, build_trial_world(FETCH_GRIPPER, obj, k)


def _topdown_obj(tw, obj):
    T = object_world_pose(tw)
    g = topdown_grasp(obj.visual.vertices @ T[:3, :3].T + T[:3, 3], 0.75, FETCH_GRIPPER)
    assert g.ok
    return np.linalg.inv(T) @ g.pose, T


def test_box_grasped_across_short_side_succeeds(sugar):
    """A top-down grasp across the sugar box's 4.9 cm side lifts it 25 cm: success."""
    obj, k, tw = sugar
    G, _ = _topdown_obj(tw, obj)
    assert OUTCOMES[run_trials(tw, make_trials(tw, G[None]))[0]] == "success"


def test_grasp_in_air_is_missed(sugar):
    """The same grasp shifted 30 cm sideways closes on nothing: missed."""
    obj, k, tw = sugar
    G, T = _topdown_obj(tw, obj)
    G[:3, 3] += T[:3, :3].T @ np.array([0.0, 0.3, 0.0])
    assert OUTCOMES[run_trials(tw, make_trials(tw, G[None]))[0]] == "missed"


def test_grasp_across_wide_side_fails():
    """Closing across a side wider than the opening (cracker box lying flat, 16.4 cm) fails."""
    obj = load_object("003_cracker_box", "proxy")
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    T = object_world_pose(tw)
    pts = obj.visual.vertices @ T[:3, :3].T + T[:3, 3]
    g = topdown_grasp(pts, 0.75, FETCH_GRIPPER)
    pose = g.pose.copy()  # same approach, closing turned 90 degrees: across the major (wide) axis
    major = np.cross(pose[:3, 0], g.pose[:3, 1])
    pose[:3, 1] = major
    pose[:3, 2] = np.cross(pose[:3, 0], major)
    out = OUTCOMES[run_trials(tw, make_trials(tw, (np.linalg.inv(T) @ pose)[None]))[0]]
    assert out in ("table_collision", "slipped", "missed") and out != "success"


def test_grasp_into_table_is_table_collision(sugar):
    """A top-down grasp pushed 10 cm down into the table is classed table_collision."""
    obj, k, tw = sugar
    G, T = _topdown_obj(tw, obj)
    G[:3, 3] += T[:3, :3].T @ np.array([0.0, 0.3, -0.1])
    assert OUTCOMES[run_trials(tw, make_trials(tw, G[None]))[0]] == "table_collision"


@pytest.mark.parametrize("object_id", ["009_gelatin_box", "007_tuna_fish_can"])
def test_backends_agree_on_fixed_batch(object_id):
    """Native and MJX (at the tuned solver caps, ``common.mjx_settings.GRASP_TRIALS``) give the
    same outcome on >= 90 % of a fixed batch of 24 trials (the same collision parts on both). The
    tuna can is a 24-sided cylinder: with MJX's hull faces kept whole (``common.mjx_hull_faces``)
    its rims are there, which MJX's own thinning drops (79 % on this batch, 52 % over 42
    benchmark trials, README)."""
    obj = load_object(object_id, "proxy")
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=12, seed=3)
    tw = build_trial_world(FETCH_GRIPPER, obj, 0, geometry="parts")
    batch = make_trials(tw, gs.poses, 0.003, 0.03, 2, seed=1)
    outs = {backend: run_trials(tw, batch, backend) for backend in ("native", "mjx")}
    assert np.mean(outs["native"] == outs["mjx"]) >= 0.9


def test_scores_are_stored_per_stable_pose(sugar):
    """Scoring writes per-pose success rates, their probability-weighted mean and the settings."""
    obj, k, tw = sugar
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=6, seed=0)
    out = score_grasp_set(gs, obj, FETCH_GRIPPER, n_perturb=3, stable_poses=[k, 0])
    assert out.shape == (2, 6, 3)
    rates = np.stack([gs.scores[f"success_rate_pose{j}"] for j in (k, 0)])
    p = np.asarray(obj.stable_poses.probabilities)[[k, 0]]  # the model's, renormalised over the scored poses
    assert np.allclose(gs.scores["success_rate"], (p / p.sum()) @ rates)
    assert np.all((gs.scores["success_rate"] >= 0) & (gs.scores["success_rate"] <= 1))
    assert gs.meta["scoring"]["n_perturb"] == 3 and gs.meta["scoring"]["stable_poses"] == [k, 0]


def test_scoring_refuses_another_grippers_set_and_a_repeated_pose(sugar):
    """A Panda set is not scored with the Fetch gripper (it would keep its label), and a repeated
    pose index is refused instead of doubling that pose's trials."""
    obj, k, tw = sugar
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=2, seed=0)
    panda = type(gs)(gs.object_id, "panda", gs.source, gs.poses, gs.widths, gs.seed, {}, {})
    with pytest.raises(SrMjxError, match="panda gripper"):
        score_grasp_set(panda, obj, FETCH_GRIPPER, n_perturb=1, stable_poses=[k])
    with pytest.raises(SrMjxError, match="repeat"):
        score_grasp_set(gs, obj, FETCH_GRIPPER, n_perturb=1, stable_poses=[k, k])


def test_table_collision_trials_are_not_simulated(sugar, monkeypatch):
    """A batch of grasps that all drive into the table never reaches the simulator."""
    import sr_mjx.grasps.trials as trials

    obj, k, tw = sugar
    G, T = _topdown_obj(tw, obj)
    G[:3, 3] += T[:3, :3].T @ np.array([0.0, 0.0, -0.1])
    monkeypatch.setattr(trials, "run_native", lambda *a, **kw: pytest.fail("simulated a table-collision trial"))
    out = run_trials(tw, make_trials(tw, np.stack([G, G])))
    assert [OUTCOMES[o] for o in out] == ["table_collision"] * 2


def test_unknown_backend(sugar):
    """An unknown backend is an SrMjxError."""
    obj, k, tw = sugar
    with pytest.raises(SrMjxError):
        run_trials(tw, make_trials(tw, np.eye(4)[None]), backend="warp")


def test_hand_tracks_the_grasp_pose_when_closing_starts(sugar):
    """With the velocity feed-forward servo the hand is within 3 mm of the commanded grasp
    position when the fingers start to close (a plain position servo lagged ~2 cm)."""
    from sr_mjx.grasps.trials import run_native

    obj, k, tw = sugar
    G, _ = _topdown_obj(tw, obj)
    batch = make_trials(tw, G[None])
    q = run_native(tw, batch)["approached"][0][0]
    assert np.linalg.norm(q[tw.hand_qadr[:3]] - batch.grasp_world[0, :3, 3]) < 0.003


def test_fingers_do_not_sink_into_their_stop():
    """Closed on nothing, each finger rests within 1 mm of its closed stop (the full 60 N squeeze
    must not push a light finger through MuJoCo's soft joint limit)."""
    import mujoco

    obj = load_object("009_gelatin_box", "proxy")
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    m, d = tw.model, mujoco.MjData(tw.model)
    d.qpos[tw.hand_qadr[:3]] = d.ctrl[:3] = [0.3, 0.3, 1.2]
    d.ctrl[6:8] = -0.06
    mujoco.mj_step(m, d, nstep=100)
    assert np.all(d.qpos[tw.finger_qadr] > -0.001)


def test_the_light_ycb_marker_is_not_ejected(ycb_root):
    """The 15.8 g marker scan, 40 grasps x 5 perturbations: under 1 % of the simulated trials end
    unstable (60 N per finger ejected 9.5 % before the contact study)."""
    obj = load_object("040_large_marker", "ycb", ycb_root)
    gs = generate_grasp_set(obj, FETCH_GRIPPER, count=40, seed=0)
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    out = run_trials(tw, make_trials(tw, gs.poses, 0.005, np.radians(3.0), 5, seed=0))
    simulated = out != OUTCOMES.index("table_collision")
    assert simulated.sum() >= 100
    assert (out[simulated] == OUTCOMES.index("unstable")).mean() < 0.01


@pytest.mark.parametrize("source", ["proxy", "ycb"])
def test_shipped_scores_have_under_one_percent_unstable_trials(source, request):
    """Every object's built-in grasp set (both grippers): under 1 % of its simulated trials ended
    unstable (protocol 4's worst: the YCB drill with the Panda gripper, 0.18 %; protocol 3: the
    YCB mug, 1.02 %; before the trial physics study the lying marker reached 9.5 %)."""
    from sr_mjx.assets.catalogue import object_ids
    from sr_mjx.grasps.database import BUILTIN_DIR, set_filename
    from sr_mjx.grasps.grasp_set import GraspSet

    if source == "ycb":
        request.getfixturevalue("ycb_root")
    for gripper in ("fetch", "panda"):
        for oid in object_ids():
            gs = GraspSet.load(BUILTIN_DIR / source / set_filename(gripper, oid))
            if len(gs):
                rate = gs.scores["n_unstable"].sum() / max(1, gs.meta["scoring"]["trials_simulated"])
                assert rate < 0.01, (oid, gripper, rate)


def test_fingers_meet_the_object_at_the_gripper_finger_speed(sugar):
    """The finger reference closes at the gripper's 0.05 m/s, so no finger strikes the box faster
    than 1.5 x 0.05 m/s (protocol 3's stepped target struck at 1-2 m/s and sank ~6 mm into the object)."""
    import mujoco

    from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

    obj, k, tw = sugar
    G, _ = _topdown_obj(tw, obj)
    batch = make_trials(tw, G[None])
    m = tw.model
    states = native_rollout_states(m, full_physics_states(m, batch.qpos0), batch.ctrl, 1)[0]
    qpos, qvel = split_state(m, states)
    d = mujoco.MjData(m)
    dof = [m.jnt_dofadr[m.joint(f"gripper:{s}").id] for s in ("left", "right")]
    first = None
    for i in range(batch.marks["approached"], batch.marks["closed"]):
        d.qpos[:] = qpos[i]
        mujoco.mj_forward(m, d)
        pairs = {frozenset((c.geom1, c.geom2)) for c in d.contact[: d.ncon]}
        if any(frozenset((f, o)) in pairs for f in tw.finger_geoms for o in tw.object_geoms):
            first = i
            break
    assert first is not None
    assert np.abs(qvel[batch.marks["approached"]:first + 1][:, dof]).max() < 1.5 * FETCH_GRIPPER.finger_speed


def test_exact_scores_store_each_grasps_unperturbed_outcome_and_survive_a_reload(sugar, sugar_grasps, tmp_path):
    from sr_mjx.grasps.grasp_set import GraspSet
    from sr_mjx.grasps.trials import score_exact

    obj, k, tw = sugar
    from sr_mjx.grasps.trials import PROTOCOL

    gs = GraspSet(sugar_grasps.object_id, sugar_grasps.gripper, sugar_grasps.source, sugar_grasps.poses[:8], sugar_grasps.widths[:8],
                  0, {}, {"scoring": {"protocol": PROTOCOL}}, sugar_grasps.contacts[:8], sugar_grasps.depths[:8])
    out = score_exact(gs, obj, FETCH_GRIPPER, [k])
    v = gs.scores[f"exact_success_pose{k}"]
    assert set(np.unique(v)) <= {0.0, 1.0} and np.array_equal(v, (out[0] == 0).astype(float))
    assert gs.meta["scoring"]["exact_trials"] == 8
    back = GraspSet.load(gs.save(tmp_path / "s.json"))
    assert np.array_equal(back.scores[f"exact_success_pose{k}"], v)


def test_a_box_that_slides_down_in_the_fingers_but_stays_held_is_a_success(ycb_root):
    """Protocol 7 judges trials by the benchmark's lift rule: the YCB sugar box standing, offline
    grasp 64, slides ~6 cm down between the fingers during the 25 cm lift and stays held.
    Protocols 1-6 asked for 80 % of the lift and called it slipped, while the benchmark's robot
    lifted it in both of protocol 6's replica picks."""
    from sr_mjx.common.lift_rule import LIFT_SHARE
    from sr_mjx.grasps.trials import LIFT_M, run_native
    from sr_mjx.scenes.grasp_pool import grasp_set_poses
    from sr_mjx.grasps.database import BUILTIN_DIR

    obj = load_object("004_sugar_box", "ycb", ycb_root)
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    batch = make_trials(tw, grasp_set_poses(str(BUILTIN_DIR / "ycb"), "fetch", "004_sugar_box", 0)[0][64][None])
    states = run_native(tw, batch, threads=1)
    a = tw.object_qadr
    rise = states["end"][0][0][a + 2] - states["approached"][0][0][a + 2]
    assert LIFT_SHARE * LIFT_M <= rise < 0.8 * LIFT_M
    assert OUTCOMES[run_trials(tw, batch)[0]] == "success"


def test_a_trial_is_judged_at_the_end_of_its_lift(sugar):
    """Protocol 8: the last simulated step is the lift's last, where the benchmark judges its
    robot's lift; shaking adds ``SHAKE_S`` after it."""
    from sr_mjx.grasps.trials import APPROACH_S, DWELL_S, LIFT_S, SHAKE_S, TIMESTEP, close_duration

    obj, k, tw = sugar
    G, _ = _topdown_obj(tw, obj)
    lift_end = sum(round(s / TIMESTEP) for s in (APPROACH_S, DWELL_S, close_duration(tw.gripper), LIFT_S)) - 1
    batch = make_trials(tw, G[None])
    assert batch.marks["end"] == lift_end == batch.ctrl.shape[1] - 1
    assert np.allclose(batch.ctrl[0, -1, 2] - batch.ctrl[0, batch.marks["closed"], 2], 0.25)  # the hand is at the lift's top
    assert make_trials(tw, G[None], shake=True).marks["end"] == lift_end + round(SHAKE_S / TIMESTEP)


def test_a_grasp_that_loses_the_object_after_the_lift_succeeds(ycb_root):
    """The YCB drill standing, offline grasp 18: it turns and slides in the fingers through the
    lift and is held at its top (the benchmark's robot lifts it in every replica pick, then loses
    it on the way to the drop-off); 0.2 s later, where protocols 1-7 judged, the trial has lost it."""
    from sr_mjx.common.lift_rule import held_through_lift
    from sr_mjx.grasps.database import BUILTIN_DIR
    from sr_mjx.grasps.trials import LIFT_M, TIMESTEP, _to_hand
    from sr_mjx.scenes.grasp_pool import grasp_set_poses
    from sr_mjx.world.sim import full_physics_states, native_rollout_states, split_state

    obj = load_object("035_power_drill", "ycb", ycb_root)
    tw = build_trial_world(FETCH_GRIPPER, obj, 0)
    batch = make_trials(tw, grasp_set_poses(str(BUILTIN_DIR / "ycb"), "fetch", "035_power_drill", 0)[0][18][None])
    assert OUTCOMES[run_trials(tw, batch)[0]] == "success"
    hold = round(0.2 / TIMESTEP)  # protocols 1-7: hold the lift's top this long, then judge
    ctrl = np.concatenate([batch.ctrl, np.repeat(batch.ctrl[:, -1:], hold, axis=1)], axis=1)
    m = tw.model
    q = split_state(m, native_rollout_states(m, full_physics_states(m, batch.qpos0), ctrl, 1)[0])[0]
    a, mk = tw.object_qadr, batch.marks
    slip = abs(_to_hand(tw, q[-1]) - _to_hand(tw, q[mk["closed"]]))
    assert not held_through_lift(q[-1][a + 2] - q[mk["approached"]][a + 2], LIFT_M, slip, 2)
