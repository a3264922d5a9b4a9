"""The planner's collision checker: its allowed-contact rules and agreement with the dense re-check."""
from __future__ import annotations

import numpy as np

from .helpers import BOX, CAN, TABLE


def test_checker_rules_and_agreement_with_dense_check(planner, dense):
    """Home is valid; only parent/child links and the fingers are excluded (no pair is excused
    for touching at home); on random configurations the planner's checker never accepts one the
    independent check rejects, and it does see self-collisions that the world's own collision
    bits filter out."""
    assert planner.is_valid(planner.home)
    excluded = planner.checker.excluded_pairs
    assert ("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link") in excluded
    m = planner.world.model
    parent = {m.body(b).name: m.body(int(m.body_parentid[b])).name for b in range(m.nbody)}
    assert all(parent.get(a) == b or parent.get(b) == a or "finger" in a for a, b in excluded)
    rng = np.random.default_rng(3)
    qs = rng.uniform(planner.limits[:, 0], planner.limits[:, 1], size=(300, 7))
    ours = np.array([planner.is_valid(q) for q in qs])
    theirs = np.array([not dense.collisions(q[None]) for q in qs])
    assert not np.any(ours & ~theirs), "planner accepted a configuration in collision"
    assert np.mean(ours == theirs) > 0.85
    self_only = [q for q in qs if dense.collisions(q[None]) and all(b.startswith("self") for b in dense.collisions(q[None]))]
    assert self_only and not any(planner.is_valid(q) for q in self_only)


def _carry_box_at(planner, q, object_pose):
    """Configure the checker so the box is carried with its pose ``object_pose`` (4x4) at arm ``q``."""
    from sr_mjx.plan.checker import Attachment

    ee_T_obj = np.linalg.inv(planner.ee_pose(q)) @ object_pose
    planner.checker.configure(attachment=Attachment(BOX, ee_T_obj))


def test_a_carried_object_collides_with_other_objects_and_the_table(planner):
    """Carrying the box through the can, or into the table, is a collision (MuJoCo filters whole
    bodies by body_conaffinity first: raising only the geoms' affinity checked nothing)."""
    try:
        q = planner.home
        can = planner.checker.body_pose(CAN)
        _carry_box_at(planner, q, can)  # the box where the can stands
        assert not planner.checker.valid(q)
        assert any({CAN, BOX} == {a, b} for a, b, _ in planner.checker.contacts(q))
        below = can.copy()
        below[:3, 3] = [0.9, 0.3, TABLE.top_z]  # the box's centre on the table top: half of it inside
        _carry_box_at(planner, q, below)
        assert not planner.checker.valid(q)
        above = can.copy()
        above[:3, 3] = [0.9, 0.3, TABLE.top_z + 0.3]  # in free space: fine
        _carry_box_at(planner, q, above)
        assert planner.checker.valid(q)
    finally:
        planner.checker.configure()


def test_resting_contacts_include_a_touching_neighbour():
    """Objects do not collide with each other in the composed world, yet a neighbour touching the
    target (0.5 mm apart) is one of its resting contacts, as is the table under it."""
    from sr_mjx.plan.checker import resting_contacts
    from sr_mjx.plan.description import WorldDescription

    half = (0.03, 0.03, 0.05)
    desc = WorldDescription("fetch", TABLE.to_dict(), [("003_cracker_box", "proxy", (0.6, 0.0, 0.80, 0, 0, 0, 1)),
                                                       ("004_sugar_box", "proxy", (0.6, 0.0605, 0.80, 0, 0, 0, 1)),
                                                       ("005_tomato_soup_can", "proxy", (0.6, 0.3, 0.80, 0, 0, 0, 1))],
                            boxes={"003_cracker_box": half, "004_sugar_box": half, "005_tomato_soup_can": half})
    others = {b for _, b in resting_contacts(desc.build(), "003_cracker_box")}
    assert others == {"004_sugar_box", "world"}  # the neighbour and the table (a world geom); not the far can
