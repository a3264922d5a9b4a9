"""``sr-mjx grasps generate|score|plot|topdown``: grasp-set files per object, scored by batched
trials in every stable pose, one picture per object, SceneReplica's PCA top-down grasps."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.errors import SrMjxError
from .common import SEED, add_json, add_parser, add_source_args, integer


def _objects_and_gripper(p) -> None:
    add_source_args(p)
    p.add_argument("--objects", default="all", help="comma-separated object ids (or numbers, or names), or 'all'")
    p.add_argument("--gripper", default="fetch", choices=["fetch", "panda"], help="the gripper the grasps are for")


def _out(p) -> None:
    p.add_argument("--out", default="out/grasps", metavar="DIR",
                   help="sets are read from and written to DIR/<source>/<gripper>_gripper-<object>.json (pictures beside them)")


def register(sub) -> None:
    g = sub.add_parser("grasps", help="grasp sets: generate | score | plot | topdown").add_subparsers(dest="action", required=True, metavar="ACTION")
    actions = {
        "generate": ("antipodal grasps on the mesh, spread by farthest point sampling, one file per object",
                     [("--count", 100, "grasps per object after farthest point sampling"), ("--seed", 0, "sampling seed")], True),
        "score": ("score each set by batched grasp trials in every stable pose (generated first when missing)",
                  [("--count", 100, "grasps per object when a set has to be generated first"),
                   ("--perturb", 10, "perception-perturbed trials per grasp and stable pose"),
                   ("--seed", 0, "seed of the sampling and of the perturbations")], True),
        "plot": ("one PNG per object: pre-grasp poses around the mesh, coloured by best-pose success", [], True),
        "topdown": ("SceneReplica's PCA top-down grasp of each object in its first stable pose (width, yaw, fits or not)", [], False),
    }
    for name, (help, ints, has_out) in actions.items():
        p = add_parser(g, name, help)
        _objects_and_gripper(p)
        for flag, default, text in ints:
            p.add_argument(flag, type=SEED if flag == "--seed" else integer(1, 100_000), default=default, help=text)
        if name == "score":
            p.add_argument("--backend", default="native", choices=["native", "mjx"], help="physics backend of the trials")
        if has_out:
            _out(p)
        add_json(p)
        p.set_defaults(func=cmd_grasps)


def cmd_grasps(args) -> dict:
    from ..assets.catalogue import object_ids, resolve_object_id
    from ..assets.gripper import get_gripper
    from ..assets.objects import load_object
    from ..common.files import check_writable_dir
    from ..grasps.database import set_filename

    ids = object_ids() if args.objects == "all" else [resolve_object_id(o) for o in args.objects.split(",")]
    if hasattr(args, "out"):
        check_writable_dir(args.out, "grasp-set directory (--out)")
    gripper = get_gripper(args.gripper)
    models = {oid: load_object(oid, args.source, args.ycb_root) for oid in ids}
    paths = {oid: Path(getattr(args, "out", "out/grasps")) / m.source / set_filename(gripper.name, oid) for oid, m in models.items()}
    if args.action == "plot":
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise SrMjxError(f"no grasp set at {missing[0]!r}{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''}; "
                             "run `sr-mjx grasps generate` or `score` first")
    results = {}
    iterator = ids
    if not args.json:
        from tqdm import tqdm

        iterator = tqdm(ids, desc=f"grasps {args.action}", unit="object")
    for oid in iterator:
        results[oid] = ACTIONS[args.action](args, models[oid], gripper, paths[oid])
    if not args.json:
        for oid, r in results.items():
            print(oid, r)
    return results


def _generate(args, obj, gripper, path) -> dict:
    from ..grasps.database import geometry_digest
    from ..grasps.sampling import generate_grasp_set

    gs = generate_grasp_set(obj, gripper, count=args.count, seed=args.seed)
    gs.meta["geometry_digest"] = geometry_digest(obj)
    gs.save(path)
    return {"grasps": len(gs), "file": str(path)}


def _score(args, obj, gripper, path) -> dict:
    from ..grasps.database import graspable_poses, score_set
    from ..grasps.grasp_set import GraspSet
    from ..grasps.sampling import generate_grasp_set

    gs = GraspSet.load(path) if path.is_file() else generate_grasp_set(obj, gripper, count=args.count, seed=args.seed)
    score_set(gs, obj, gripper, n_perturb=args.perturb, seed=args.seed, backend=args.backend)
    gs.save(path)
    sc = gs.meta["scoring"]
    n_success = sum(float(np.sum(gs.scores[f"success_rate_pose{k}"])) * sc["n_perturb"] for k in sc.get("stable_poses", []))
    return {"grasps": len(gs), "trials": sc["trials"], "trials_simulated": sc["trials_simulated"],
            "success_of_simulated": round(n_success / max(1, sc["trials_simulated"]), 3),
            "graspable_poses": graspable_poses(gs, len(obj.stable_poses)).astype(int).tolist(), "file": str(path)}


def _plot(args, obj, gripper, path) -> dict:
    from ..grasps.figures import save_grasp_figure
    from ..grasps.grasp_set import GraspSet

    gs = GraspSet.load(path)
    score = "success_rate_best_pose" if "success_rate_best_pose" in gs.scores else None
    return {"figure": str(save_grasp_figure(obj, gs, path.with_suffix(".png"), **({"score": score} if score else {})))}


def _topdown(args, obj, gripper, path) -> dict:
    from ..grasps.topdown import topdown_grasp
    from ..grasps.trial_world import build_trial_world, object_world_pose

    tw = build_trial_world(gripper, obj, 0)
    T = object_world_pose(tw)
    g = topdown_grasp(obj.visual.vertices @ T[:3, :3].T + T[:3, 3], tw.table_z, gripper)
    return {"ok": g.ok, "reason": g.reason, "width_m": round(g.width, 4), "yaw_rad": round(g.yaw, 4)}


ACTIONS = {"generate": _generate, "score": _score, "plot": _plot, "topdown": _topdown}
