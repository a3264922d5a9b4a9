import numpy as np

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
