import mujoco
import numpy as np
import pytest

from sr_mjx.assets.objects import load_object
from sr_mjx.assets.robots import FETCH
from sr_mjx.common.errors import WorldError
from sr_mjx.world.compose import PlacedObject, compose_world, put_mjx, resting_pose
from sr_mjx.world.table import TableSpec

FIVE = ("003_cracker_box", "005_tomato_soup_can", "024_bowl", "035_power_drill", "011_banana")


@pytest.fixture(scope="module")
def five_placed(table):
    placed = []
    for i, oid in enumerate(FIVE):
        m = load_object(oid, "proxy")
        placed.append(PlacedObject(m, resting_pose(m, 0, 0.7, -0.44 + 0.22 * i, 0.5 * i, table)))
    return placed


def test_native_world_has_robot_table_and_objects(five_placed, table):
    """A native world holds the robot, the table and the five objects at their given poses."""
    w = compose_world(FETCH, five_placed, table)
    assert w.object_bodies == list(FIVE)
    d = w.initial_data()
    for placed, name in zip(five_placed, w.object_bodies):
        np.testing.assert_allclose(d.body(name).xpos, placed.pose[:3], atol=1e-9)
    top = w.model.geom("table:top")
    assert w.model.geom_pos[top.id][2] + w.model.geom_size[top.id][2] == pytest.approx(table.top_z)


def test_objects_rest_on_table_natively(five_placed, table):
    """Objects placed in their top stable pose stay put over 1 s of native physics, robot at home."""
    w = compose_world(FETCH, five_placed, table)
    d = w.initial_data()
    q0 = d.qpos.copy()
    mujoco.mj_step(w.model, d, nstep=500)
    for s in w.object_qpos_slices():
        assert np.linalg.norm(d.qpos[s][:3] - q0[s][:3]) < 0.003


def test_mjx_world_is_mjx_ready(five_placed, table):
    """The MJX variant has capsule links, no visual or cylinder geoms, no margins, and put_model works."""
    w = compose_world(FETCH, five_placed, table, variant="mjx")
    m = w.model
    assert mujoco.mjtGeom.mjGEOM_CYLINDER not in set(m.geom_type)
    assert np.all((m.geom_contype != 0) | (m.geom_conaffinity != 0))
    assert np.all(m.geom_margin == 0)
    robot_bodies = {m.body(b).name for b in m.geom_bodyid}
    mesh_bodies = {m.body(m.geom_bodyid[g]).name for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH}
    assert mesh_bodies <= set(FIVE) and robot_bodies
    assert put_mjx(w) is not None


@pytest.mark.parametrize("robot", ["fetch", "panda"])
def test_mjx_robot_keeps_the_native_link_masses(robot, table):
    """Capsules replace the links' meshes but not their dynamics: every body of the MJX world has
    the native world's mass, centre of mass and inertia (the gym Panda's links take theirs from
    their meshes; before they were frozen, its MJX world did not compile: massless moving links)."""
    from sr_mjx.assets.robots import get_robot

    native = compose_world(get_robot(robot), table=table).model
    twin = compose_world(get_robot(robot), table=table, variant="mjx").model
    for i in range(native.nbody):
        j = twin.body(native.body(i).name).id
        assert twin.body_mass[j] == pytest.approx(native.body_mass[i], abs=1e-12), native.body(i).name
        np.testing.assert_allclose(twin.body_ipos[j], native.body_ipos[i], atol=1e-12)
        np.testing.assert_allclose(twin.body_inertia[j], native.body_inertia[i], atol=1e-12)


def test_put_mjx_gives_the_mjx_copy_the_solver_caps_asked_for(small_mjx_world):
    from sr_mjx.common.mjx_settings import MjxSettings

    mx = put_mjx(small_mjx_world, MjxSettings(iterations=7, ls_iterations=3))
    assert (int(mx.opt.iterations), int(mx.opt.ls_iterations)) == (7, 3)
    assert (small_mjx_world.model.opt.iterations, small_mjx_world.model.opt.ls_iterations) == (100, 50)


def test_native_world_is_rejected_by_mjx(five_placed, table):
    """Putting a native (mesh-robot) world on MJX gives a WorldError that says what to do."""
    w = compose_world(FETCH, five_placed, table, variant="native")
    with pytest.raises(WorldError, match="variant='mjx'"):
        put_mjx(w)


def test_bad_pose_and_table_are_rejected(table):
    """A NaN pose, a non-unit quaternion or a zero-size table raise WorldError naming the value."""
    m = load_object("003_cracker_box", "proxy")
    with pytest.raises(WorldError, match="003_cracker_box"):
        PlacedObject(m, (0.7, 0.0, np.nan, 0, 0, 0, 1))
    with pytest.raises(WorldError, match="unit"):
        PlacedObject(m, (0.7, 0.0, 0.8, 0, 0, 0, 2))
    with pytest.raises(WorldError, match="size_x"):
        TableSpec(size_x=0.0)
    with pytest.raises(WorldError, match="stable poses"):
        resting_pose(m, 99, 0.7, 0.0, 0.0, table)


def test_duplicate_objects_get_distinct_bodies(table):
    """The same object twice in one world gets two bodies."""
    m = load_object("007_tuna_fish_can", "proxy")
    placed = [PlacedObject(m, resting_pose(m, 0, 0.7, y, 0.0, table)) for y in (-0.1, 0.1)]
    w = compose_world(None, placed, table)
    assert w.object_bodies == ["007_tuna_fish_can", "007_tuna_fish_can#1"]
