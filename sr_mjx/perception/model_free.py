"""Model-free perception (SceneReplica supplement A): what the robot's camera sees of the scene as
it is now, and the boxes a model-free pipeline plans around.

The robot's camera (``perception.view``: the Fetch's head camera framed on the objects on the
table, the Panda's fixed external camera; arm stowed) renders depth and segmentation of the
simulated truth; each object's partial cloud is back-projected from its mask (an object with
fewer than ``MIN_PIXELS`` visible pixels, or optionally below a visible fraction, is missed). Each cloud becomes a
PCA-oriented box (``grasps.topdown.pca_obstacle_box``: the XY principal axes, extruded from the
table to the cloud's top), which is all the planner knows of that object, and the target's cloud
gives the PCA top-down grasp. World frame, metres.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_PIXELS = 50  # fewer visible pixels than this: the object is not segmented


@dataclass(frozen=True)
class SeenObject:
    """One object as the camera saw it: its partial cloud (N, 3) and PCA box (centre (3,), half
    extents (3,), yaw rad), or ``missed``."""

    object_id: str
    pixels: int
    cloud: np.ndarray
    centre: np.ndarray | None = None
    half: np.ndarray | None = None
    yaw: float = 0.0
    visible_fraction: float | None = None  # measured only when a minimum visible fraction is asked

    @property
    def missed(self) -> bool:
        return self.centre is None

    def box_pose(self) -> tuple[float, ...]:
        """The box's pose ``[x y z qx qy qz qw]``."""
        h = self.yaw / 2.0
        return (*map(float, self.centre), 0.0, 0.0, float(np.sin(h)), float(np.cos(h)))


def perceive(ew, qpos: np.ndarray, on_table: list[str], width: int = 640, height: int = 480, hfov_deg: float = 60.0,
             min_pixels: int = MIN_PIXELS, mask_noise_px: int = 0, rng: np.random.Generator | None = None,
             min_visible_fraction: float = 0.0) -> dict[str, SeenObject]:
    """Render the execution world ``ew`` (``bench.execution.ExecutionWorld``) at ``qpos`` with the
    arm stowed, from the robot's camera (``perception.view.robot_view``: the head framed on the
    ``on_table`` objects); one ``SeenObject`` each. ``mask_noise_px`` > 0: each object's mask is
    eroded or dilated by a number of pixels drawn uniformly from -n..n (``rng``), as a real
    segmentation network's masks are too tight or bleed into the background (a dilated mask takes
    in depth pixels of whatever lies behind the object's edge); an eroded mask below
    ``min_pixels`` is a missed object. ``min_visible_fraction`` > 0: an object whose visible
    fraction (``perception.visibility``, before mask noise) is below it is missed too (a
    segmentation network drops heavily occluded instances)."""
    from ..grasps.topdown import pca_obstacle_box
    from ..world.camera import depth_to_points
    from ..world.render import render
    from .view import robot_view
    from .visibility import visible_fractions

    view = robot_view(ew, qpos, on_table, width, height, hfov_deg)
    world, cam = view.world, view.camera
    res = render(world, view.data, cam, what=("depth", "segmentation"))
    masks = {oid: res.object_mask(world.object_bodies.index(oid)) for oid in on_table}
    fraction = (visible_fractions(view, ew, on_table, {o: int(m.sum()) for o, m in masks.items()}) if min_visible_fraction > 0
                else {})
    out = {}
    for oid in on_table:
        mask = noisy_mask(masks[oid], mask_noise_px, rng) & (res.depth > 0)
        n = int(mask.sum())
        cloud = depth_to_points(res.depth, cam, mask) if n else np.zeros((0, 3))
        if n < min_pixels or len(cloud) < 5 or fraction.get(oid, 1.0) < min_visible_fraction:
            out[oid] = SeenObject(oid, n, cloud, visible_fraction=fraction.get(oid))
            continue
        centre, half, yaw = pca_obstacle_box(cloud, world.table.top_z)
        out[oid] = SeenObject(oid, n, cloud, centre, np.maximum(half, 0.005), yaw, fraction.get(oid))
    return out


def noisy_mask(mask: np.ndarray, max_px: int, rng: np.random.Generator | None) -> np.ndarray:
    """``mask`` eroded (k < 0) or dilated (k > 0) by ``|k|`` pixels, k uniform in -max_px..max_px;
    unchanged when ``max_px`` is 0."""
    if max_px <= 0 or not mask.any():
        return mask
    from scipy.ndimage import binary_dilation, binary_erosion

    if rng is None:
        raise ValueError("mask noise needs a random generator")
    k = int(rng.integers(-max_px, max_px + 1))
    if k == 0:
        return mask
    return binary_dilation(mask, iterations=k) if k > 0 else binary_erosion(mask, iterations=-k)
