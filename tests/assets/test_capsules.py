import numpy as np
import pytest

from sr_mjx.assets.capsules import fit_capsule, link_capsules


def _segment_distance(points, p0, p1):
    d = p1 - p0
    t = np.clip((points - p0) @ d / max(d @ d, 1e-18), 0, 1)
    return np.linalg.norm(points - (p0 + t[:, None] * d), axis=1)


def test_capsule_contains_all_points():
    """The fitted capsule contains every input point and is not much fatter than the cloud."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(400, 3)) * [0.15, 0.03, 0.03]
    p0, p1, r = fit_capsule(pts)
    assert np.all(_segment_distance(pts, p0, p1) <= r + 1e-9)
    assert r < 0.15


def test_every_arm_link_has_a_capsule():
    """Both robots get a capsule per meshed link (Fetch 7 arm links among them)."""
    names = {c.body for c in link_capsules("fetch")}
    assert {"robot0:shoulder_pan_link", "robot0:wrist_roll_link", "robot0:gripper_link"} <= names
    assert len(link_capsules("panda")) >= 8


@pytest.mark.parametrize("robot", ["fetch", "panda"])
def test_hand_boxes_contain_the_hand_meshes_and_stay_behind_the_grasp_point(robot):
    """Each collision mesh of the hand bodies has a bounding box that holds every vertex of it (one
    box per mesh: the Panda's link7 carries the wrist and the hand), and no box reaches the ee site
    (the grasp point between the fingers), where the palm's fitted capsule of the Fetch bulges
    1.9 cm past it."""
    import mujoco

    from sr_mjx.assets.capsules import geom_vertices_in_body, hand_boxes
    from sr_mjx.assets.robots import EE_SITE, default_qpos, get_robot, robot_model

    m = robot_model(robot)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(get_robot(robot), m)
    mujoco.mj_kinematics(m, d)
    boxes = hand_boxes(robot)
    assert boxes

    def local(box, pts):
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, box.quat_wxyz)
        return (pts - box.pos) @ R.reshape(3, 3)

    hand = {m.body(b).id for b in get_robot(robot).hand_bodies}
    meshes = [g for g in range(m.ngeom) if m.geom_bodyid[g] in hand and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_contype[g]]
    assert len(meshes) == len(boxes)
    for g in meshes:
        pts = geom_vertices_in_body(m, g)
        own = [box for box in boxes if m.body(box.body).id == m.geom_bodyid[g]]
        assert any(np.all(np.abs(local(box, pts)) <= box.half_size + 1e-6) for box in own), m.geom(g).name
    for box in boxes:
        b = m.body(box.body).id
        ee_in_body = d.xmat[b].reshape(3, 3).T @ (d.site(EE_SITE).xpos - d.xpos[b])
        assert np.any(np.abs(local(box, ee_in_body[None])[0]) > box.half_size)
    if robot == "fetch":
        cap = next(c for c in link_capsules("fetch") if c.body == "robot0:gripper_link")
        assert max(cap.p0[0], cap.p1[0]) + cap.radius > 0.01  # the capsule palm reaches past the ee origin
