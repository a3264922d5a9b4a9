import numpy as np
import pytest
import trimesh
from PIL import Image

from sr_mjx.assets.objects import load_object
from sr_mjx.common.errors import SrMjxError
from sr_mjx.grasps.figures import decimate, draw_grasp_set, save_grasp_figure
from sr_mjx.grasps.grasp_set import GraspSet

SIZE = 200


@pytest.fixture(scope="module")
def sugar():
    return load_object("004_sugar_box", "proxy")


def _pose(approach, closing, pos):
    x, y = np.asarray(approach, float), np.asarray(closing, float)
    T = np.eye(4)
    T[:3, :3] = np.c_[x, y, np.cross(x, y)]
    T[:3, 3] = pos
    return T


def _grasps(scores=None, object_id="004_sugar_box"):
    """Four hand-made Fetch grasps on the sugar box (extents 0.049 x 0.094 x 0.176 m): two top-down, two from the sides."""
    poses = np.array([_pose([0, 0, -1], [1, 0, 0], [0, 0.02, 0.07]), _pose([0, 0, -1], [1, 0, 0], [0, -0.02, 0.07]),
                      _pose([0, -1, 0], [1, 0, 0], [0, 0.03, 0.0]), _pose([0, 1, 0], [1, 0, 0], [0, -0.03, -0.03])])
    scores = {"success_rate": np.full(4, 0.5)} if scores is None else scores
    return GraspSet(object_id, "fetch", "proxy", poses, np.full(4, 0.049), 0, scores)


def _panels(img):
    """The view panels (without the title strip) as an (H, W, 3) int array."""
    return np.asarray(img.crop((0, img.height - SIZE, img.width, img.height)), int)


def _green(a):
    return (a[..., 1] > 130) & (a[..., 0] < 90) & (a[..., 2] < 110)


def _red(a):
    return (a[..., 0] > 170) & (a[..., 1] < 80) & (a[..., 2] < 80)


def test_image_is_two_panels_side_by_side_plus_title_strip(sugar):
    img = draw_grasp_set(sugar, _grasps(), size=SIZE)
    assert img.width == 2 * SIZE
    assert SIZE < img.height <= 1.3 * SIZE


def test_one_view_gives_one_panel(sugar):
    assert draw_grasp_set(sugar, _grasps(), size=SIZE, views=("top",)).width == SIZE


def test_score_one_draws_green_grasps(sugar):
    a = _panels(draw_grasp_set(sugar, _grasps({"success_rate": np.ones(4)}), size=SIZE))
    assert _green(a).sum() > 50 and _red(a).sum() == 0


def test_score_zero_draws_red_grasps(sugar):
    a = _panels(draw_grasp_set(sugar, _grasps({"success_rate": np.zeros(4)}), size=SIZE))
    assert _red(a).sum() > 50 and _green(a).sum() == 0


def test_grasp_set_without_scores_is_drawn_grey(sugar):
    a = _panels(draw_grasp_set(sugar, _grasps({}), size=SIZE))
    assert _red(a).sum() == 0 and _green(a).sum() == 0


def test_mesh_is_drawn_with_several_shades(sugar):
    """The box's visible faces get different Lambert shades: several large grey areas of distinct levels."""
    a = _panels(draw_grasp_set(sugar, _grasps(), size=SIZE, views=("iso",)))
    grey = (np.ptp(a, axis=-1) <= 12) & (a.mean(-1) > 60) & (a.mean(-1) < 235)
    _, counts = np.unique(a[..., 0][grey] // 8, return_counts=True)
    assert (counts > 300).sum() >= 2


def test_unknown_score_raises_naming_available_scores(sugar):
    with pytest.raises(SrMjxError, match=r"'lift_rate'.*success_rate"):
        draw_grasp_set(sugar, _grasps(), score="lift_rate", size=SIZE)


def test_mismatched_object_id_raises(sugar):
    with pytest.raises(SrMjxError, match="003_cracker_box"):
        draw_grasp_set(sugar, _grasps(object_id="003_cracker_box"), size=SIZE)


def test_empty_grasp_set_raises(sugar):
    empty = GraspSet("004_sugar_box", "fetch", "proxy", np.zeros((0, 4, 4)), np.zeros(0), 0, {})
    with pytest.raises(SrMjxError, match="no grasps"):
        draw_grasp_set(sugar, empty, size=SIZE)


def test_decimate_caps_faces_and_keeps_the_shape():
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=0.05)  # 81920 faces
    v, f = decimate(sphere.vertices, sphere.faces, max_faces=20000)
    assert 1000 < len(f) <= 20000 and f.max() < len(v)
    assert np.abs(np.linalg.norm(v, axis=1) - 0.05).max() < 1e-3


def test_save_writes_a_png(sugar, tmp_path):
    path = save_grasp_figure(sugar, _grasps(), tmp_path / "figs" / "sugar.png", size=SIZE)
    with Image.open(path) as img:
        assert img.format == "PNG" and img.width == 2 * SIZE


def _pose_grasps(model, rates):
    g = _grasps({"success_rate": np.asarray(rates, float)})
    g.scores.update({f"success_rate_pose{k}": np.asarray(rates, float) for k in range(len(model.stable_poses))})
    return g


def test_pose_figure_has_one_panel_per_stable_pose(sugar):
    from sr_mjx.grasps.figures import draw_pose_panels

    img = draw_pose_panels(sugar, _pose_grasps(sugar, [0.5] * 4), size=SIZE)
    assert img.width == len(sugar.stable_poses) * SIZE


def test_pose_figure_draws_only_the_best_grasps_solid(sugar):
    """With best=1, one grasp at success 1 is drawn saturated green; the three at 0 are faint
    (no saturated red), and the table top is drawn."""
    from sr_mjx.grasps.figures import draw_pose_panels

    a = _panels(draw_pose_panels(sugar, _pose_grasps(sugar, [1.0, 0.0, 0.0, 0.0]), size=SIZE, best=1))
    assert _green(a).sum() > 20 and _red(a).sum() == 0
    table = (np.abs(a[..., 0] - 222) < 6) & (np.abs(a[..., 1] - 206) < 6) & (np.abs(a[..., 2] - 180) < 6)
    assert table.sum() > 500
    faint_red = (a[..., 0] > 235) & (a[..., 1] > 195) & (a[..., 1] < 225) & (a[..., 2] > 195) & (a[..., 2] < 225)
    assert faint_red.sum() > 5
