"""Validation of one scene: the schema of its JSON form and the physics a scene must obey.

Schema: exactly the keys of ``files.Scene`` (no defaults for missing fields, unknown keys refused),
typed and ranged. Physics, checked against the object models of the scene's source (the
collision geometry the simulation uses), world frame, metres:

- 1 to 16 distinct catalogue objects, each with a stable-pose index in range;
- each object rests on the table top: the lowest point of its collision geometry within
  ``REST_TOLERANCE`` (3 mm) of the top;
- each orientation is its stated stable pose turned about the vertical: the object's up axis
  within ``TILT_TOLERANCE`` (5 deg, the settle filter's limit) of the stable pose's;
- each footprint (exact XY hull of the collision geometry) lies on the table top, and no two
  footprints overlap by more than ``OVERLAP_TOLERANCE`` (1 mm);
- each grid cell is the reach-map cell of the object's position, within one cell and the
  settle filter's 1 cm shift;
- the near-to-far order is the order of XY distance from the robot base (for the replica's
  published orders: as far from it as the file records, at most 2 swapped pairs); the random
  order lists the same objects;
- a robot standing on the floor (its base below the table top: the Fetch) stands clear of the
  table: its base's footprint, a circle of ``FLOOR_BASE_RADIUS_M``, does not reach under the top
  (the Panda is mounted on the table and exempt);
- a scene that claims the reach filter holds every object within the arm's reach sphere.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ..assets.catalogue import CATALOGUE
from ..assets.objects import load_object
from ..assets.robots import ROBOTS, get_robot
from ..common.poses import xyzquat_to_pose
from ..common.validate import Field
from ..world.table import TableSpec, parse_table
from .footprints import polygons_overlap_np

REST_TOLERANCE = 0.003  # m between an object's lowest point and the table top
TILT_TOLERANCE_DEG = 5.0  # between the object's up axis and its stable pose's
OVERLAP_TOLERANCE = 0.001  # m of footprint overlap tolerated (contact, rounding)
CELL_TOLERANCE = 0.011  # m beyond one cell: the settle filter moves objects up to 1 cm
MAX_OBJECTS = 16
MAX_PUBLISHED_SWAPS = 2
SCENE_KEYS = ("scene_id", "robot", "table", "objects", "order_near_to_far", "order_random", "seed", "source", "filters_passed", "meta")
FILTERS = ("footprint", "reach", "settle", "ompl")


def parse_scene(f: Field, scene_cls, object_cls):
    """A ``Scene`` from its JSON form, every field type- and range-checked."""
    d = f.dict(required=SCENE_KEYS)
    table = parse_table(d["table"])
    objects = []
    for o in d["objects"].list(min_len=1, max_len=MAX_OBJECTS):
        od = o.dict(required=("object_id", "pose", "stable_pose", "cell"))
        objects.append(object_cls(od["object_id"].str(choices=CATALOGUE), od["pose"].pose().tolist(), od["stable_pose"].int(0, 63),
                                  [c.int(0, 100_000) for c in od["cell"].list(length=2)]))
    orders = [[e.str(choices=CATALOGUE) for e in d[k].list(max_len=MAX_OBJECTS)] for k in ("order_near_to_far", "order_random")]
    meta = d["meta"]
    if not isinstance(meta.value, dict):
        meta.fail("expected an object")
    md = meta.mapping()
    for k in ("chunk", "index"):  # the candidate's key: seeds the planner (scenes.pick_plan), so it must be an integer
        if k in md:
            md[k].int(-(2**31), 2**63 - 1)
    return scene_cls(d["scene_id"].int(0, 10**9), d["robot"].str(choices=ROBOTS), table, objects, orders[0], orders[1],
                     d["seed"].int(0, 2**63 - 1), d["source"].str(choices=("proxy", "ycb")),
                     [e.str(choices=FILTERS) for e in d["filters_passed"].list(max_len=len(FILTERS))], dict(meta.value))


def _fail(where: str, problem: str):
    from ..common.errors import SceneFileError

    raise SceneFileError(f"{where}: {problem}")


def _kendall(order: list[str], reference: list[str]) -> int:
    rank = {o: i for i, o in enumerate(order)}
    ref = [rank[o] for o in reference]
    return sum(ref[i] > ref[j] for i in range(len(ref)) for j in range(i + 1, len(ref)))


FLOOR_BASE_RADIUS_M = 0.28  # the Fetch's round mobile base, 0.56 m across


def _check_robot_clear_of_table(scene, where: str) -> None:
    base = np.asarray(get_robot(scene.robot).base_pos, float)
    t = scene.table
    if base[2] >= t.top_z - t.thickness:  # mounted on (or above) the table: its own business
        return
    gap = float(np.hypot(max(abs(base[0] - t.centre_x) - t.size_x / 2, 0.0), max(abs(base[1] - t.centre_y) - t.size_y / 2, 0.0)))
    if gap < FLOOR_BASE_RADIUS_M:
        _fail(where, f"the table reaches within {gap:.2f} m of the {scene.robot}'s base at {base[:2].round(3).tolist()}: "
                     f"its {FLOOR_BASE_RADIUS_M} m base would stand under the table top")


def check_scene(scene, where: str, physics: bool = True, ycb_root=None, grid_resolution: float = 0.01) -> None:
    """Raise ``SceneFileError`` (naming ``where``) unless ``scene`` obeys the rules of the module
    docstring; ``physics=False`` checks only what needs no object model."""
    from .files import near_to_far

    _check_robot_clear_of_table(scene, where)

    ids = [o.object_id for o in scene.objects]
    if len(set(ids)) != len(ids):
        _fail(where, f"object(s) {sorted({i for i in ids if ids.count(i) > 1})} appear more than once")
    for name, order in (("order_near_to_far", scene.order_near_to_far), ("order_random", scene.order_random)):
        if sorted(order) != sorted(ids):
            _fail(where, f"{name} {order} does not list the scene's objects {ids}")
    if physics:
        _check_physics(scene, ids, where, ycb_root, grid_resolution)

    xy = np.array([o.pose[:2] for o in scene.objects])
    own = near_to_far(ids, xy, get_robot(scene.robot).base_pos[:2])
    if scene.meta.get("published_orders"):
        swaps = _kendall(own, scene.order_near_to_far)
        if swaps > MAX_PUBLISHED_SWAPS or swaps != scene.meta.get("order_disagreement_pairs"):
            _fail(where, f"the published near-to-far order {scene.order_near_to_far} is {swaps} swapped pairs from the objects' "
                         f"distance order {own}; the file records {scene.meta.get('order_disagreement_pairs')!r}")
    elif scene.order_near_to_far != own:
        _fail(where, f"order_near_to_far {scene.order_near_to_far} is not the objects' order of distance from the robot base {own}")


def _check_physics(scene, ids, where, ycb_root, grid_resolution) -> None:
    """Stable-pose index, orientation, resting height, footprint on the table, overlap, cells."""
    table, hulls = scene.table, []
    for o in scene.objects:
        model = load_object(o.object_id, scene.source, ycb_root)
        n = len(model.stable_poses)
        if o.stable_pose >= n:
            _fail(where, f"{o.object_id}: stable_pose {o.stable_pose} is out of range; the object has {n} stable poses (0..{n - 1})")
        T = xyzquat_to_pose(o.pose)
        pts = model.collision_points(T)
        up_stable = model.stable_poses.transforms[o.stable_pose][:3, :3].T @ [0.0, 0.0, 1.0]
        up_file = T[:3, :3].T @ [0.0, 0.0, 1.0]
        tilt = float(np.degrees(np.arccos(np.clip(up_stable @ up_file, -1.0, 1.0))))
        if tilt > TILT_TOLERANCE_DEG:
            _fail(where, f"{o.object_id}: orientation is {tilt:.1f} deg from stable pose {o.stable_pose} turned about the vertical "
                         f"(tolerance {TILT_TOLERANCE_DEG:.0f} deg)")
        gap = float(pts[:, 2].min() - table.top_z)
        if abs(gap) > REST_TOLERANCE:
            _fail(where, f"{o.object_id} does not rest on the table top: its lowest point is {gap * 1000:+.1f} mm from it "
                         f"(tolerance {REST_TOLERANCE * 1000:.0f} mm)")
        hull = pts[:, :2][ConvexHull(pts[:, :2]).vertices]
        if not table.contains_xy(hull).all():
            _fail(where, f"{o.object_id}: its footprint leaves the table top")
        hulls.append(hull)
        if "reach" in scene.filters_passed:
            _check_within_reach(scene.robot, o, model, where)
    for i in range(len(hulls)):
        for j in range(i + 1, len(hulls)):
            if polygons_overlap_np(hulls[i], hulls[j], clearance=-OVERLAP_TOLERANCE):
                _fail(where, f"the footprints of {ids[i]} and {ids[j]} overlap by more than {OVERLAP_TOLERANCE * 1000:.0f} mm")
    for o in scene.objects:
        _check_cell(o, table, grid_resolution, where)


def _check_within_reach(robot: str, o, model, where: str) -> None:
    """A scene that claims the reach filter must hold its objects where the arm can get a hand on
    them: the object's centre within the end effector's reach sphere (``reach.solve``) widened by
    half the object's largest extent (a grasp point lies on the object). A necessary condition
    only (the reach map decides more finely); it catches a table and objects moved off the robot."""
    from ..reach.solve import robot_reach_sphere

    centre, radius = robot_reach_sphere(robot)
    d = float(np.linalg.norm(np.asarray(o.pose[:3]) - np.asarray(centre, float)))
    if d > float(radius) + float(np.max(model.extents)) / 2:
        _fail(where, f"{o.object_id} is {d:.2f} m from the {robot} arm's reach-sphere centre, beyond its radius {float(radius):.2f} m "
                     f"(+ half the object): the scene claims the reach filter, but no grasp on it can be reached")


def _check_cell(o, table: TableSpec, resolution: float, where: str) -> None:
    """The cell must be the reach-map cell (edge margin 2 cm, ``resolution`` m) of the position."""
    x0 = table.centre_x - table.size_x / 2 + 0.02
    y0 = table.centre_y - table.size_y / 2 + 0.02
    centre = np.array([x0, y0]) + resolution * np.asarray(o.cell, float)
    off = float(np.abs(centre - np.asarray(o.pose[:2])).max())
    if off > resolution + CELL_TOLERANCE:
        _fail(where, f"{o.object_id}: cell {o.cell} is centred {off * 100:.1f} cm from the object's position "
                     f"(grid {resolution * 100:g} cm from the table's corner)")
