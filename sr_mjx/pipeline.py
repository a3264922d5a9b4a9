"""The scene-generation job: streamed, resumable candidate screening, OMPL filter, selection,
the SceneReplica-20 replica and reference images. Every stage reads and writes files under one
output directory, so a run can be stopped and resumed, and stages rerun on their own.

Files (``out/``):
- ``reach_<robot>.npz/.json``: the reach map used (computed once).
- ``progress.jsonl``: one line per finished chunk (filter counts); ``survivors.jsonl``: one line
  per candidate that passed footprints, reach and settle. Both are appended and flushed per chunk;
  ``--resume`` skips finished chunks (chunk c is sampled from ``fold_in(seed, c)``, so a resumed run
  produces exactly the survivors of an uninterrupted one).
- ``planned.jsonl``: the OMPL verdict per survivor (appended per scene, resumable).
- ``scenes_selected.json``, ``selection_summary.json``, ``scenes_replica.json``, ``images/``.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import jax
import numpy as np

from . import __version__
from .catalogue import object_ids
from .errors import SrMjxError
from .objects import load_object
from .reach import ReachConfig, ReachMap, compute_reach_map
from .sampler import REJECT_FOOTPRINT, REJECT_REACH, SamplerConfig, build_tables, sample_candidates
from .scenes import Scene, SceneObject, near_to_far, random_order, save_scenes
from .settle import SettleConfig, SettleWorld, settle_candidates
from .world import TableSpec


@dataclass(frozen=True)
class JobConfig:
    robot: str = "fetch"
    source: str = "proxy"
    ycb_root: str | None = None
    n_candidates: int = 10000
    chunk: int = 4096
    seed: int = 0
    reach_resolution: float = 0.01
    max_planned: int = 800  # settled survivors sent to OMPL (in order)
    plan_workers: int = 0  # 0: one per core
    graspable_poses_only: bool = True  # sample only stable poses with a grasp that works in trials (grasp_db)


def _append_jsonl(path: Path, rows: list[dict]) -> None:
    with path.open("a") as f:
        for r in rows:
            f.write(json.dumps(r) + "\n")
        f.flush()
        os.fsync(f.fileno())


def read_jsonl(path: Path) -> list[dict]:
    """Rows of a JSONL file; a torn last line (crash mid-write) is ignored."""
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return rows


def load_or_compute_reach(out: Path, robot: str, table: TableSpec, resolution: float) -> ReachMap:
    stem = out / f"reach_{robot}"
    if stem.with_suffix(".npz").is_file():
        rmap = ReachMap.load(stem)
        if rmap.config.resolution == resolution and rmap.table == table:
            return rmap
    rmap = compute_reach_map(robot, table, ReachConfig(resolution=resolution))
    rmap.save(stem)
    return rmap


class Screener:
    """Objects, sampler tables and the settle world for one job (built once)."""

    def __init__(self, cfg: JobConfig, out: Path, table: TableSpec = TableSpec(), sampler: SamplerConfig = SamplerConfig(),
                 settle: SettleConfig = SettleConfig()):
        self.cfg, self.out, self.table = cfg, out, table
        self.ids = object_ids()
        self.models = [load_object(o, cfg.source, cfg.ycb_root) for o in self.ids]
        self.reach = load_or_compute_reach(out, cfg.robot, table, cfg.reach_resolution)
        self.sampler_cfg, self.settle_cfg = sampler, settle
        self.grasp_dir, self.graspable = ensure_grasp_sets(cfg, out, models=self.models)
        mask = [self.graspable[o] if cfg.graspable_poses_only else None for o in self.ids]
        self.tables = build_tables(self.models, self.reach, sampler, pose_masks=mask)
        self.settle_world = SettleWorld(self.models, table)

    def screen_chunk(self, key, batch: int, fixed_objects=None, n_keep: int | None = None) -> tuple[list[dict], dict]:
        """Sample ``batch`` candidates (one compiled shape), keep the first ``n_keep`` (default all)
        and filter them; survivors as dict rows and per-filter counts."""
        t0 = time.perf_counter()
        c = sample_candidates(self.tables, self.sampler_cfg, key, batch, fixed_objects)
        t_sample = time.perf_counter() - t0
        n_keep = batch if n_keep is None else min(int(n_keep), batch)
        reject = c.reject[:n_keep]
        counts = {"sampled": n_keep, "rejected_footprint": int((reject == REJECT_FOOTPRINT).sum()),
                  "rejected_reach": int((reject == REJECT_REACH).sum())}
        v = np.flatnonzero(c.valid[:n_keep])
        t0 = time.perf_counter()
        ok, final, reasons = settle_candidates(self.settle_world, c.objects[v], c.poses[v], c.yaws[v], c.xy[v], self.settle_cfg) if len(v) else (np.zeros(0, bool), None, [])
        t_settle = time.perf_counter() - t0
        counts.update({"rejected_settle": int((~ok).sum()), "passed_settle": int(ok.sum()),
                       "sample_s": round(t_sample, 3), "settle_s": round(t_settle, 3)})
        rows = []
        res = self.reach.config.resolution
        for k in np.flatnonzero(ok):
            b = v[k]
            objs = [self.ids[o] for o in c.objects[b]]
            xy = c.xy[b]
            cells = np.round((xy - [self.reach.xs[0], self.reach.ys[0]]) / res).astype(int).tolist()
            rows.append({"index": int(b), "objects": objs, "stable_poses": c.poses[b].tolist(), "yaws": c.yaws[b].tolist(),
                         "poses": final[k].tolist(), "cells": cells})
        return rows, counts


def generate(cfg: JobConfig, out: str | Path, resume: bool = False, progress: bool = True, stop_after_chunks: int | None = None) -> dict:
    """Stream ``cfg.n_candidates`` candidates through footprints, reach and settle, appending
    survivors to ``survivors.jsonl``. Returns the summed filter counts."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    prog_path, surv_path = out / "progress.jsonl", out / "survivors.jsonl"
    header = {"job": asdict(cfg), "sr_mjx": __version__}
    if not resume:
        for p in (prog_path, surv_path, out / "planned.jsonl"):
            p.unlink(missing_ok=True)
        (out / "job.json").write_text(json.dumps(header, indent=1))
    else:
        old = json.loads((out / "job.json").read_text()) if (out / "job.json").is_file() else None
        if old and old["job"] != asdict(cfg):
            raise SrMjxError(f"--resume with different settings than the run in {str(out)!r}: {old['job']} vs {asdict(cfg)}")
        (out / "job.json").write_text(json.dumps(header, indent=1))
    done = {r["chunk"] for r in read_jsonl(prog_path)}
    # drop survivors of a chunk that crashed before its progress line was written
    kept = [r for r in read_jsonl(surv_path) if r["chunk"] in done]
    surv_path.write_text("".join(json.dumps(r) + "\n" for r in kept))
    screener = Screener(cfg, out)
    n_chunks = -(-cfg.n_candidates // cfg.chunk)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.n_candidates, unit="cand", desc="screen", initial=min(len(done) * cfg.chunk, cfg.n_candidates))
    base = jax.random.PRNGKey(cfg.seed)
    ran = 0
    for c in range(n_chunks):
        if c in done:
            continue
        batch = min(cfg.chunk, cfg.n_candidates - c * cfg.chunk)
        rows, counts = screener.screen_chunk(jax.random.fold_in(base, c), cfg.chunk, n_keep=batch)  # fixed compiled shape
        for r in rows:
            r["chunk"] = c
        _append_jsonl(surv_path, rows)
        _append_jsonl(prog_path, [{"chunk": c, **counts, "survivors": len(rows)}])
        if bar is not None:
            bar.update(batch)
        ran += 1
        if stop_after_chunks is not None and ran >= stop_after_chunks:
            break
    if bar is not None:
        bar.close()
    return summed_counts(out)


def summed_counts(out: Path) -> dict:
    total: dict[str, float] = {}
    for r in read_jsonl(Path(out) / "progress.jsonl"):
        for k, v in r.items():
            if k != "chunk":
                total[k] = total.get(k, 0) + v
    return total


def survivor_scene(row: dict, scene_id: int, cfg: JobConfig, table: TableSpec, filters: list[str]) -> Scene:
    objs = row["objects"]
    poses = row["poses"]
    xy = np.array([p[:2] for p in poses])
    seed = (cfg.seed * 1_000_003 + row["chunk"] * 10_007 + row["index"]) % 2**63  # replica chunks are negative
    return Scene(scene_id, cfg.robot, table, [SceneObject(o, p, int(s), c) for o, p, s, c in zip(objs, poses, row["stable_poses"], row["cells"])],
                 near_to_far(objs, xy), random_order(objs, seed), cfg.seed, cfg.source, filters,
                 {"chunk": row["chunk"], "index": row["index"]})


def select_stage(cfg: JobConfig, out: str | Path, n: int = 20, count_range=(5, 7), seed: int = 0, require_plan: bool = True) -> dict:
    """Select ``n`` scenes from the survivors (those with an OMPL plan when ``require_plan``);
    writes ``scenes_selected.json`` and ``selection_summary.json``."""
    from .select import select_scenes

    out = Path(out)
    table = TableSpec()
    rows = read_jsonl(out / "survivors.jsonl")
    filters = ["footprint", "reach", "settle"]
    if require_plan:
        verdict = {(r["chunk"], r["index"]): r for r in read_jsonl(out / "planned.jsonl")}
        rows = [r for r in rows if verdict.get((r["chunk"], r["index"]), {}).get("feasible")]
        filters.append("ompl")
    if len(rows) < n:
        raise SrMjxError(f"only {len(rows)} candidate scenes passed every filter in {str(out)!r}; need {n} (generate more candidates)")
    objs, poses = [r["objects"] for r in rows], [r["stable_poses"] for r in rows]
    lo, hi = count_range
    used, note = (lo, hi), None
    while True:  # relax the lower count bound only as far as the pool forces, and say so
        try:
            sel = select_scenes(objs, poses, object_ids(), n, used, seed)
            break
        except SrMjxError:
            if used[0] == 0 and used[1] >= n:
                raise
            used = (used[0] - 1, used[1]) if used[0] > 0 else (0, used[1] + 1)
    if used != (lo, hi):
        from collections import Counter

        avail = Counter(o for r in objs for o in r)
        scarce = {o: avail.get(o, 0) for o in object_ids() if avail.get(o, 0) < lo}
        note = (f"count range {count_range} is infeasible for this pool; used {used}. Objects in fewer than {lo} passing scenes: {scarce}"
                if scarce else f"count range {count_range} is infeasible for this pool; used {used}")
    scenes = [survivor_scene(rows[i], k, cfg, table, filters) for k, i in enumerate(sel.chosen)]
    summary = {"filters": summed_counts(out), "planned": len(read_jsonl(out / "planned.jsonl")), "pool": len(rows),
               "count_range_requested": list(count_range), "count_range_used": list(used), "note": note, **sel.summary()}
    save_scenes(out / "scenes_selected.json", scenes, {"job": asdict(cfg), "selection": sel.summary()})
    (out / "selection_summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def render_stage(scene_file: str | Path, out_dir: str | Path, camera=None, width: int = 640, height: int = 480, hfov_deg: float = 60.0,
                 source: str = "proxy", ycb_root: str | None = None) -> list[str]:
    """RGB, depth and segmentation PNGs per scene from the robot's head camera (arm stowed, head
    turned to look at the objects' centroid) or from ``camera`` (a ``render.CameraSpec``), a
    ``scene_<id>_camera.json`` with the intrinsics, the camera-to-world pose (OpenCV axes) and the
    head angles (to set the real robot's head the same), plus ``contact_sheet.png``."""
    from PIL import Image

    from .render import aim_head, fetch_head_camera, render, save_pngs
    from .robots import default_qpos, get_robot
    from .scenes import load_scenes
    from .world import PlacedObject, compose_world

    scenes, _ = load_scenes(scene_file)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written, thumbs = [], []
    for s in scenes:
        robot = get_robot(s.robot)
        placed = [PlacedObject(load_object(o.object_id, s.source if s.source in ("proxy", "ycb") else source, ycb_root), o.pose) for o in s.objects]
        world = compose_world(robot, placed, s.table)
        data = world.initial_data()
        data.qpos[:] = default_qpos(robot, world.model, arm_q=robot.stow)
        import mujoco

        mujoco.mj_forward(world.model, data)
        head = None
        if camera is None and robot.head_camera:
            head = aim_head(world, data, np.mean([o.pose[:3] for o in s.objects], axis=0))
        cam = camera if camera is not None else fetch_head_camera(world, data, width, height, hfov_deg)
        res = render(world, data, cam)
        paths = save_pngs(res, out_dir / f"scene_{s.scene_id:03d}")
        cam_file = out_dir / f"scene_{s.scene_id:03d}_camera.json"
        cam_file.write_text(json.dumps({"width": cam.width, "height": cam.height, "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                                        "camera_to_world": np.round(cam.pose, 6).tolist(), "axes": "OpenCV (x right, y down, z forward)",
                                        "head_pan_tilt_rad": None if head is None else [round(head[0], 4), round(head[1], 4)]}, indent=1))
        written += [str(p) for p in paths.values()] + [str(cam_file)]
        thumbs.append(Image.fromarray(res.rgb).resize((320, 240)))
    if thumbs:
        cols = 5
        rows_n = -(-len(thumbs) // cols)
        sheet = Image.new("RGB", (cols * 320, rows_n * 240), (255, 255, 255))
        for i, t in enumerate(thumbs):
            sheet.paste(t, ((i % cols) * 320, (i // cols) * 240))
        sheet.save(out_dir / "contact_sheet.png")
        written.append(str(out_dir / "contact_sheet.png"))
    return written


_PLAN_OPTIONS = {"time_limit": 0.5}


def scene_grasps(world, body: str) -> np.ndarray:
    """SceneReplica's model-based top-down grasp of one object in a world (PCA of its full
    collision geometry), world frame, (0 or 1, 4, 4)."""
    from .grasps import topdown_grasp
    from .gripper import get_gripper

    g = topdown_grasp(world.body_points(body), world.table.top_z, get_gripper(world.robot.name))
    return g.pose[None] if g.ok else np.zeros((0, 4, 4))


def ensure_grasp_sets(cfg: JobConfig, out: Path, count: int = 100, models=None) -> tuple[Path, dict]:
    """Scored grasp sets of every object for the robot's gripper in ``out/grasps``: copied from
    the built-in database when the geometry matches, else generated and scored once
    (``grasp_db``). Returns the directory and {object id: graspable-pose mask}."""
    from .grasp_db import graspable_poses, load_or_build

    gdir = Path(out) / "grasps"
    gdir.mkdir(parents=True, exist_ok=True)
    masks = {}
    for i, oid in enumerate(object_ids()):
        model = models[i] if models is not None else load_object(oid, cfg.source, cfg.ycb_root)
        gs, _ = load_or_build(model, cfg.robot, gdir, count=count, seed=cfg.seed)
        masks[oid] = graspable_poses(gs, len(model.stable_poses))
    return gdir, masks


_GRASP_CACHE: dict = {}


def _grasp_set_poses(gdir: str, robot: str, oid: str, stable_pose: int) -> tuple[np.ndarray, np.ndarray]:
    """(poses (N, 4, 4) object frame, success rate (N,) in ``stable_pose``) of a saved grasp set."""
    from .grasp_db import pose_success, set_filename
    from .grasps import GraspSet

    path = Path(gdir) / set_filename(robot, oid)
    key = (str(path), path.stat().st_mtime_ns)  # a rebuilt set is read again
    if key not in _GRASP_CACHE:
        _GRASP_CACHE[key] = GraspSet.load(path)
    gs = _GRASP_CACHE[key]
    return gs.poses, pose_success(gs, stable_pose)


def _plan_scene_worker(args) -> dict:
    """Worker: every object of one scene must have a feasible grasp (first_feasible_grasp) among
    its top-down grasps and its offline grasp set (SceneReplica's order: too-low grasps dropped,
    nearest to the wrist first; at most ``max_grasps`` tried)."""
    row, robot, source, table, gdir, max_grasps, ycb_root = args
    from .grasps import xyzquat_to_pose
    from .plan import WorldDescription, WorldPlanner, first_feasible_grasp, top_down_grasps

    t0 = time.perf_counter()
    desc = WorldDescription(robot, table, [(o, source, tuple(p)) for o, p in zip(row["objects"], row["poses"])], ycb_root)
    planner = WorldPlanner.from_description(desc, **_PLAN_OPTIONS)
    result = {"chunk": row["chunk"], "index": row["index"], "feasible": True, "objects": {}}
    for name in row["objects"]:
        k = row["objects"].index(name)
        T_obj = xyzquat_to_pose(row["poses"][k])
        poses, success = _grasp_set_poses(gdir, robot, name, int(row["stable_poses"][k]))
        offline = np.einsum("ij,njk->nik", T_obj, poses[success > 0])  # grasps that never held it in this pose are skipped
        parts = [scene_grasps(planner.world, name), top_down_grasps(planner, name, n_yaw=6), offline]
        grasps = np.concatenate([p for p in parts if len(p)] or [np.zeros((0, 4, 4))])
        # a tabletop arm approaches from above or the side: drop upward approaches and standoffs
        # under the table before SceneReplica's distance ordering
        standoff_z = grasps[:, 2, 3] - 0.10 * grasps[:, 2, 0]
        grasps = grasps[(grasps[:, 2, 0] <= 0.1) & (standoff_z >= planner.world.table.top_z + 0.03)]
        if len(grasps) == 0:
            result["objects"][name] = {"feasible": False, "reason": "no grasp approaches from above or the side"}
            result["feasible"] = False
            break
        choice = first_feasible_grasp(planner, name, grasps, max_grasps=max_grasps)
        result["objects"][name] = {"feasible": bool(choice.success), "reason": choice.reason, "seconds": round(choice.seconds, 3)}
        if not choice.success:
            result["feasible"] = False
            break
    result["seconds"] = round(time.perf_counter() - t0, 3)
    return result


def plan_stage(cfg: JobConfig, out: str | Path, progress: bool = True) -> dict:
    """OMPL feasibility of every object in up to ``cfg.max_planned`` survivors, in worker
    processes (OMPL callbacks hold the GIL); verdicts appended to ``planned.jsonl`` as they come."""
    import multiprocessing as mp

    out = Path(out)
    path = out / "planned.jsonl"
    done = {(r["chunk"], r["index"]) for r in read_jsonl(path)}
    rows = read_jsonl(out / "survivors.jsonl")[: cfg.max_planned]
    todo = [r for r in rows if (r["chunk"], r["index"]) not in done]
    table = TableSpec().to_dict()
    workers = cfg.plan_workers or os.cpu_count() or 1
    from .grasp_db import set_filename

    gdir = out / "grasps"  # made by the generate stage; rebuilt only if a set is missing
    if not all((gdir / set_filename(cfg.robot, o)).is_file() for o in object_ids()):
        gdir = ensure_grasp_sets(cfg, out)[0]
    gdir = str(gdir)
    args = [(r, cfg.robot, cfg.source, table, gdir, 24, cfg.ycb_root) for r in todo]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(rows), initial=len(rows) - len(todo), unit="scene", desc="ompl")
    t0 = time.perf_counter()
    if todo:
        if workers == 1:
            results = map(_plan_scene_worker, args)
            pool = None
        else:
            pool = mp.get_context("spawn").Pool(workers)
            results = pool.imap(_plan_scene_worker, args, chunksize=1)
        try:
            for res in results:
                _append_jsonl(path, [res])
                if bar is not None:
                    bar.update(1)
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    if bar is not None:
        bar.close()
    verdicts = read_jsonl(path)
    return {"planned": len(verdicts), "feasible": sum(v["feasible"] for v in verdicts), "seconds": round(time.perf_counter() - t0, 2)}


def order_disagreement(order: list[str], reference: list[str]) -> int:
    """Kendall tau distance: object pairs whose order in ``order`` differs from ``reference``."""
    rank = {o: i for i, o in enumerate(order)}
    ref = [rank[o] for o in reference]
    return sum(ref[i] > ref[j] for i in range(len(ref)) for j in range(i + 1, len(ref)))


def replica_stage(cfg: JobConfig, out: str | Path, reference: str | Path, batch: int = 256, max_batches: int = 20, plan: bool = True) -> dict:
    """The SceneReplica-20 replica: for each published scene, candidates with exactly its object
    list, screened by the same filters (footprints, reach, settle, OMPL when ``plan``). Settled
    survivors are tried in order of agreement between their own near-to-far order and the
    published one (Kendall tau), the first that passes is kept with both published pick orders;
    the remaining disagreement is recorded per scene. Writes ``scenes_replica.json``."""
    out = Path(out)
    try:
        ref = json.loads(Path(reference).read_text())["scenes"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SrMjxError(f"cannot read the SceneReplica scene list {str(reference)!r} ({type(exc).__name__}: {exc}); pass --reference FILE") from exc
    screener = Screener(cfg, out)
    gdir = str(screener.grasp_dir)
    table = TableSpec()
    scenes, report = [], []
    for s in ref:
        objs = list(s["nearest_first"])
        fixed = np.array([screener.ids.index(o) for o in objs], np.int32)
        found, tried = None, 0
        for b in range(max_batches):
            key = jax.random.fold_in(jax.random.PRNGKey(cfg.seed + 7919), int(s["scene_id"]) * 1000 + b)
            rows, counts = screener.screen_chunk(key, batch, fixed)
            tried += batch
            # most faithful first: fewest pairs whose distance order contradicts the published one
            rows.sort(key=lambda r: order_disagreement(near_to_far(r["objects"], np.array([p[:2] for p in r["poses"]])), objs))
            for r in rows:
                r["chunk"] = -int(s["scene_id"]) * 1000 - b
                if plan:
                    verdict = _plan_scene_worker((r, cfg.robot, cfg.source, table.to_dict(), gdir, 24, cfg.ycb_root))
                    if not verdict["feasible"]:
                        continue
                found = r
                break
            if found:
                break
        if found is None:
            report.append({"scene_id": s["scene_id"], "found": False, "candidates": tried})
            continue
        sc = survivor_scene(found, int(s["scene_id"]), cfg, table, ["footprint", "reach", "settle"] + (["ompl"] if plan else []))
        own = sc.order_near_to_far
        swapped = order_disagreement(own, objs)
        sc.order_near_to_far, sc.order_random = list(s["nearest_first"]), list(s["random"])
        sc.meta.update({"published_orders": True, "own_near_to_far": own, "order_disagreement_pairs": swapped})
        scenes.append(sc)
        report.append({"scene_id": s["scene_id"], "found": True, "candidates": tried, "order_disagreement_pairs": swapped})
    save_scenes(out / "scenes_replica.json", scenes, {"job": asdict(cfg), "replica_of": str(reference), "report": report})
    return {"scenes": len(scenes), "of": len(ref), "report": report}
