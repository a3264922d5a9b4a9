import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import load_object
from sr_mjx.scenes.settle import SettleWorld, settle_candidates
from sr_mjx.world.table import TableSpec


def test_separated_objects_pass_and_overlapping_fail():
    """Five objects spread on the table settle; two dropped into each other do not."""
    models = [load_object(o, "proxy") for o in object_ids()]
    sw = SettleWorld(models, TableSpec())
    objs = np.array([[0, 4, 6, 8, 13], [0, 1, 6, 8, 13]])
    poses = np.zeros((2, 5), int)
    yaws = np.zeros((2, 5))
    xy = np.array([[[0.55, -0.3], [0.55, -0.1], [0.55, 0.1], [0.55, 0.3], [0.75, 0.0]],
                   [[0.55, -0.3], [0.58, -0.3], [0.55, 0.1], [0.55, 0.3], [0.75, 0.0]]])
    ok, final, reasons = settle_candidates(sw, objs, poses, yaws, xy)
    assert ok[0], reasons[0]
    assert not ok[1]


def test_objects_left_inside_each_other_fail_by_their_penetration_depth():
    """Two objects dropped 3 cm into each other, settled for one step with the shift, turn and
    rest limits opened wide: only the contact-depth rule can reject them, and it does (the reason
    names it); with that rule's limit opened as well the same state passes."""
    from sr_mjx.scenes.settle import SettleConfig

    models = [load_object(o, "proxy") for o in object_ids()]
    sw = SettleWorld(models, TableSpec())
    objs, poses, yaws = np.array([[0, 4]]), np.zeros((1, 2), int), np.zeros((1, 2))
    xy = np.array([[[0.55, -0.3], [0.58, -0.3]]])
    wide = dict(seconds=0.002, max_shift=1.0, max_turn_deg=180.0, max_rest_speed=1e3, max_rest_spin=1e3, rest_fraction=0.0)
    ok, _, reasons = settle_candidates(sw, objs, poses, yaws, xy, SettleConfig(**wide))
    assert not ok[0] and reasons[0].startswith("objects interpenetrate by"), reasons[0]
    ok, _, reasons = settle_candidates(sw, objs, poses, yaws, xy, SettleConfig(**wide, max_penetration=10.0))
    assert ok[0], reasons[0]


def test_rest_check_rejects_objects_still_moving():
    """With a rest-speed limit below any residual motion, a scene that settles otherwise is
    rejected as 'not at rest' (the check reads the objects' free-joint velocities)."""
    from sr_mjx.scenes.settle import SettleConfig

    models = [load_object(o, "proxy") for o in object_ids()]
    sw = SettleWorld(models, TableSpec())
    objs = np.array([[0, 4, 6, 8, 13]])
    xy = np.array([[[0.55, -0.3], [0.55, -0.1], [0.55, 0.1], [0.55, 0.3], [0.75, 0.0]]])
    ok, _, reasons = settle_candidates(sw, objs, np.zeros((1, 5), int), np.zeros((1, 5)), xy,
                                       SettleConfig(seconds=0.02, max_shift=1.0, max_turn_deg=90.0, max_rest_speed=1e-6))
    assert not ok[0] and reasons[0].startswith("not at rest"), reasons[0]


def test_mjx_settle_world_keeps_the_parts_unless_asked_for_hulls():
    """The MJX settle world gives each object its convex parts by default (as the native world
    has them), one simplified hull with ``mjx_object_geometry="hull"``."""
    models = [load_object(o, "proxy") for o in ("011_banana", "024_bowl")]

    def object_geoms(sw):  # the colliding geoms of each object (a native world also draws each object)
        m = sw.world.model
        collides = (m.geom_contype | m.geom_conaffinity) != 0
        return [int(np.sum((m.geom_bodyid == b) & collides)) for b in sw.body_ids]

    assert object_geoms(SettleWorld(models, TableSpec(), "mjx", "hull")) == [1, 1]
    parts = object_geoms(SettleWorld(models, TableSpec(), "mjx"))
    assert parts == [len(m.collision_parts) for m in models] == object_geoms(SettleWorld(models, TableSpec()))
