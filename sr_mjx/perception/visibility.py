"""How much of each object the robot's camera sees: the visible fraction of an object is its
pixels in the segmentation of the scene over its pixels with the *other objects* taken out of the
world (the robot, stowed, and the table stay: they are in both renders, so only occlusion by other
objects lowers it; the image border crops both renders alike, so an object half out of view
counts as fully visible). Occluded objects get worse pose estimates
(``perception.pose_noise``, ``visibility_scaled``) and masks below a visible fraction are dropped
(``perception.model_free``). Fractions lie in [0, 1]; an object with no pixel even alone has 0.
"""
from __future__ import annotations

import mujoco

FAR_BELOW = -50.0  # m: where the other objects go while one is rendered alone (out of every view)


def alone_pixels(view, ew, on_table: list[str]) -> dict[str, int]:
    """Pixels each ``on_table`` object covers in ``view`` (``perception.view.RobotView``) with
    every other object moved far below the floor."""
    from ..world.render import render

    world, model = view.world, view.world.model
    data = mujoco.MjData(model)
    out = {}
    for oid in on_table:
        data.qpos[:] = view.data.qpos
        for other, sl in ew.slices.items():
            if other != oid:
                data.qpos[sl.start + 2] = FAR_BELOW
        mujoco.mj_kinematics(model, data)
        res = render(world, data, view.camera, what=("segmentation",))
        out[oid] = int(res.object_mask(world.object_bodies.index(oid)).sum())
    return out


def visible_fractions(view, ew, on_table: list[str], seen_pixels: dict[str, int] | None = None) -> dict[str, float]:
    """Visible fraction (see the module docstring) of each ``on_table`` object in ``view``;
    ``seen_pixels``: the objects' pixel counts in the scene's segmentation, when already rendered."""
    from ..world.render import render

    world = view.world
    if seen_pixels is None:
        res = render(world, view.data, view.camera, what=("segmentation",))
        seen_pixels = {o: int(res.object_mask(world.object_bodies.index(o)).sum()) for o in on_table}
    alone = alone_pixels(view, ew, on_table)
    return {o: (min(1.0, seen_pixels[o] / alone[o]) if alone[o] else 0.0) for o in on_table}
