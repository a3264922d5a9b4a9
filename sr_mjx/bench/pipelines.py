"""The manipulation pipelines a benchmark run evaluates: what perception believes (a pose-error
model), which grasps are tried and how (SceneReplica's model-based protocol), by name.

SceneReplica's model-based protocol (``PROTOCOL_NOTES``): the object's offline grasps placed at
its *estimated* pose, grasps at most 2 cm above the table dropped, the rest tried nearest to the
gripper first; when none plans, the PCA top-down grasp of the estimated model (not for the mug and
the extra-large clamp). Standoff 10 cm. Metres, radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import SrMjxError
from ..perception.pose_noise import ORACLE, PoseNoise

TOPDOWN_EXCLUDED = ("025_mug", "052_extra_large_clamp")  # SceneReplica never grasps these top-down


@dataclass(frozen=True)
class Pipeline:
    """One pipeline: ``perception`` (pose-error model; unused by model-free pipelines), grasp source
    (``"model_based"``: the offline set at the estimated pose; ``"model_free"``: the PCA top-down
    grasp of the target's partial cloud among PCA boxes, ``perception.model_free``), ``standoff`` (m), ``max_grasps`` offline grasps tried
    (None: all), ``topdown``
    (the PCA top-down grasp when no offline grasp plans)."""

    name: str
    perception: PoseNoise = ORACLE
    grasps: str = "model_based"
    standoff: float = 0.10
    max_grasps: int | None = None
    topdown: bool = True
    description: str = ""
    mask_noise_px: int = 0  # model-free: masks eroded / dilated by up to this many pixels per pick
    min_visible_fraction: float = 0.0  # model-free: objects seen less than this (``perception.visibility``) are missed
    pose_file: bool = False  # model-based: pose estimates read from a file (``perception.estimate_files``), not drawn
    grasp_file: bool = False  # the target's grasps read from a file instead of the offline set / the PCA top-down grasp
    seed_name: str = ""  # the pipeline whose planner seeds this one shares (file-based variants: their base)

    def to_dict(self) -> dict:
        d = {"name": self.name, "perception": self.perception.to_dict(), "grasps": self.grasps, "standoff_m": self.standoff,
             "max_grasps": self.max_grasps, "topdown": self.topdown, "description": self.description}
        extra = {"mask_noise_px": self.mask_noise_px, "min_visible_fraction": self.min_visible_fraction, "pose_file": self.pose_file,
                 "grasp_file": self.grasp_file, "seed_name": self.seed_name}
        d.update({k: v for k, v in extra.items() if v})  # only where set, so the settings of earlier runs still compare equal
        return d


PIPELINES = {
    p.name: p
    for p in (
        Pipeline("model_based_oracle", ORACLE, description="true object poses; offline grasps + top-down (SceneReplica model-based)"),
        Pipeline("model_based_noisy_low", PoseNoise(sigma_xy=0.005, sigma_z=0.002, sigma_rot=np.radians(2.0), miss_prob=0.0),
                 description="poses with 5 mm / 2 mm / 2 deg Gaussian error, no misses; offline grasps + top-down"),
        Pipeline("model_based_noisy", PoseNoise(sigma_xy=0.01, sigma_z=0.003, sigma_rot=np.radians(5.0), miss_prob=0.02),
                 description="poses with 1 cm / 3 mm / 5 deg Gaussian error and 2 % misses; offline grasps + top-down"),
        Pipeline("model_based_trial_noise", PoseNoise(sigma_xy=0.005, sigma_z=0.0, sigma_rot=np.radians(3.0), yaw_only=True),
                 description="the grasp database's trial noise (5 mm per table axis, 3 deg about the vertical): execution "
                             "comparable with the database's predicted success; offline grasps + top-down"),
        Pipeline("model_free_topdown", ORACLE, grasps="model_free", standoff=0.15,
                 description="the head camera's depth and segmentation of the simulated scene; PCA top-down grasp of the target's "
                             "partial cloud, PCA boxes of the seen objects as obstacles (SceneReplica model-free, top-down only)"),
        Pipeline("model_free_topdown_noisy_masks", ORACLE, grasps="model_free", standoff=0.15, mask_noise_px=3, min_visible_fraction=0.2,
                 description="model_free_topdown with each mask eroded or dilated by up to 3 px per pick (a segmentation "
                             "network's tight or bleeding masks); objects less than 20 % visible and masks eroded below 50 px "
                             "are missed objects"),
        Pipeline("model_based_noisy_occluded", PoseNoise(sigma_xy=0.01, sigma_z=0.003, sigma_rot=np.radians(5.0), miss_prob=0.02,
                                                         visibility_scaled=True, min_visible=0.1),
                 description="model_based_noisy with every sigma divided by the object's visible fraction in the robot's camera "
                             "(at most 4x) and objects less than 10 % visible missed; offline grasps + top-down"),
        Pipeline("model_based_noisy_high", PoseNoise(sigma_xy=0.02, sigma_z=0.005, sigma_rot=np.radians(10.0), miss_prob=0.05),
                 description="poses with 2 cm / 5 mm / 10 deg Gaussian error and 5 % misses; offline grasps + top-down"),
    )
}


DEFAULT_PIPELINE = "model_based_oracle"
MAX_FILE_GRASPS = 40  # grasps of a grasp file tried per pick, best scores first (SceneReplica's model-free limit)


def with_estimate_files(base: Pipeline, poses: bool = False, grasps: bool = False) -> Pipeline:
    """``base`` with its pose estimates (model-based only) and / or its grasps read from files
    (``perception.estimate_files``). The variant is named ``<base>+poses`` / ``+grasps`` and plans
    with ``base``'s seeds, so it differs from a run of ``base`` only by what the files say."""
    from dataclasses import replace

    if not (poses or grasps):
        return base
    if poses and base.grasps != "model_based":
        raise SrMjxError(f"--poses replaces a model-based pipeline's pose estimates; {base.name} is {base.grasps}")
    suffix = "+poses" * poses + "+grasps" * grasps
    what = " and ".join(w for w, on in (("pose estimates", poses), (f"grasps (best {MAX_FILE_GRASPS} scores)", grasps)) if on)
    return replace(base, name=base.name + suffix, perception=ORACLE if poses else base.perception, pose_file=poses,
                   grasp_file=grasps, seed_name=base.seed_name or base.name, description=f"{base.name} with its {what} read from files")


def get_pipeline(name: str) -> Pipeline:
    try:
        return PIPELINES[name]
    except KeyError:
        raise SrMjxError(f"unknown pipeline {name!r}; expected one of {', '.join(PIPELINES)}") from None
