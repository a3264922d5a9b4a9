#!/usr/bin/env python
"""Re-stamp the shipped grasp sets with the current ``geometry_digest`` (version 2 hashes the mass
and the stable-pose probabilities besides the geometry) without re-scoring them, and only where
that is true to what they were scored with:

- the stored digest must be the version-1 digest of the object as loaded now (the same mesh,
  collision parts and stable-pose transforms);
- the stored stable-pose weights must be the object's probabilities (renormalised over the scored
  poses, to the file's 4 decimals);
- with ``--verify-trials`` (default) every stored unperturbed trial is re-run on the native
  backend and must come out as stored (the physics, mass included, is deterministic).

Anything else is reported and left alone (re-score it with ``scripts/make_grasp_db.py``).

    python scripts/restamp_grasp_digests.py [--ycb-root ../shared/ycb] [--no-verify-trials]
"""
from __future__ import annotations

import argparse
import copy
import hashlib
import re
import sys

import numpy as np

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.gripper import get_gripper
from sr_mjx.assets.objects import load_object
from sr_mjx.common.files import atomic_write_text
from sr_mjx.grasps.database import BUILTIN_DIR, geometry_digest, pose_exact_success, set_filename
from sr_mjx.grasps.grasp_set import GraspSet
from sr_mjx.grasps.trials import score_exact


def digest_v1(model) -> str:
    """``geometry_digest`` as version 1 computed it: geometry and stable-pose transforms only."""
    h = hashlib.sha256(model.object_id.encode())
    for a in [model.visual.vertices, model.visual.faces, *[p.vertices for p in model.collision_parts], model.stable_poses.transforms]:
        h.update(np.ascontiguousarray(np.round(np.asarray(a, float), 6)).tobytes())
    return h.hexdigest()[:16]


def exact_trials_reproduce(gs: GraspSet, model, gripper) -> bool:
    """Whether ``score_exact`` (on a copy of the set, native backend) gives every stored
    unperturbed outcome again."""
    poses = gs.meta.get("scoring", {}).get("stable_poses", [])
    stored = [pose_exact_success(gs, k) for k in poses]
    if any(v is None for v in stored):
        return False
    rerun = score_exact(copy.deepcopy(gs), model, gripper, poses, "native")
    return all(np.array_equal((out == 0).astype(float), v) for out, v in zip(rerun, stored))


def check(gs: GraspSet, model, verify: bool) -> str | None:
    """None when the set may be re-stamped, else the reason it may not."""
    stored = gs.meta.get("geometry_digest")
    if stored == geometry_digest(model):
        return "already current"
    if stored != digest_v1(model):
        return "geometry differs from the object's (version-1 digest does not match)"
    scoring = gs.meta.get("scoring", {})
    poses = scoring.get("stable_poses", [])
    if poses:
        p = np.asarray(model.stable_poses.probabilities, float)[poses]
        if not np.allclose(np.asarray(scoring["stable_pose_weights"]), p / p.sum(), atol=5.1e-5):
            return "stored stable-pose weights are not the object's probabilities"
    if verify and len(gs) and not exact_trials_reproduce(gs, model, get_gripper(gs.gripper)):
        return "a stored unperturbed trial does not reproduce"
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ycb-root", default=None)
    ap.add_argument("--no-verify-trials", action="store_true")
    args = ap.parse_args(argv)
    sources = ["proxy"] + (["ycb"] if args.ycb_root else [])
    refused = 0
    for source in sources:
        for gripper in ("fetch", "panda"):
            for object_id in object_ids():
                path = BUILTIN_DIR / source / set_filename(gripper, object_id)
                if not path.is_file():
                    continue
                model = load_object(object_id, source, args.ycb_root)
                gs = GraspSet.load(path)
                reason = check(gs, model, not args.no_verify_trials)
                if reason == "already current":
                    print(f"{source} {gripper} {object_id}: already current")
                    continue
                if reason:
                    refused += 1
                    print(f"{source} {gripper} {object_id}: NOT re-stamped: {reason}")
                    continue
                text = path.read_text()
                old = f'"geometry_digest": "{gs.meta["geometry_digest"]}"'
                if len(re.findall(re.escape(old), text)) != 1:
                    refused += 1
                    print(f"{source} {gripper} {object_id}: NOT re-stamped: digest not found once in the file text")
                    continue
                atomic_write_text(path, text.replace(old, f'"geometry_digest": "{geometry_digest(model)}"'))
                print(f"{source} {gripper} {object_id}: re-stamped")
    return 1 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
