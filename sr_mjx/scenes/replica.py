"""The SceneReplica-20 replica: for each published scene, candidates with exactly its object list,
screened by the job's filters, the most faithful to the published near-to-far order kept with
both published pick orders.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import jax
import numpy as np

from ..assets.catalogue import CATALOGUE
from ..assets.robots import get_robot
from ..common.files import read_json
from ..common.validate import Field
from ..world.table import TableSpec
from .config import JobConfig
from .files import near_to_far, save_scenes
from .job import Screener, survivor_scene
from .plan_filter import plan_survivor
from .sampler import N_OBJECTS
from .scene_checks import MAX_PUBLISHED_SWAPS


def order_disagreement(order: list[str], reference: list[str]) -> int:
    """Kendall tau distance: object pairs whose order in ``order`` differs from ``reference``."""
    rank = {o: i for i, o in enumerate(order)}
    ref = [rank[o] for o in reference]
    return sum(ref[i] > ref[j] for i in range(len(ref)) for j in range(i + 1, len(ref)))


def load_reference(path: str | Path) -> list[dict]:
    """The published scene list: ``{"scenes": [{"scene_id", "nearest_first", "random"}]}`` with
    ``N_OBJECTS`` (5) distinct catalogue objects per scene (the sampler's scene size), both orders listing the same objects, distinct ids."""
    top = Field(read_json(path, "SceneReplica scene list (pass --reference FILE)"), str(path)).dict(required=("scenes",), optional=("description",))
    if "description" in top:
        top["description"].str(max_len=100_000)
    out = []
    for e in top["scenes"].list(min_len=1, max_len=1000):
        d = e.dict(required=("scene_id", "nearest_first", "random"))
        near = [o.str(choices=CATALOGUE) for o in d["nearest_first"].list(min_len=N_OBJECTS, max_len=N_OBJECTS)]
        rand = [o.str(choices=CATALOGUE) for o in d["random"].list(min_len=N_OBJECTS, max_len=N_OBJECTS)]
        if len(set(near)) != len(near) or sorted(near) != sorted(rand):
            e.fail("nearest_first and random must list the same distinct objects")
        out.append({"scene_id": d["scene_id"].int(0, 10**6), "nearest_first": near, "random": rand})
    ids = [s["scene_id"] for s in out]
    if len(set(ids)) != len(ids):
        top["scenes"].fail("scene_id repeats")
    return out


def replica_stage(cfg: JobConfig, out: str | Path, reference: str | Path, batch: int = 256, max_batches: int = 20, plan: bool = True) -> dict:
    """The SceneReplica-20 replica: for each published scene, candidates with exactly its object
    list, screened by the same filters (footprints, reach, settle, OMPL when ``plan``). Settled
    survivors within ``MAX_PUBLISHED_SWAPS`` of the published near-to-far order (Kendall tau) are
    tried most faithful first, the first that passes is kept with both published pick orders;
    the remaining disagreement is recorded per scene. Writes ``scenes_replica.json``."""
    out = Path(out)
    ref = load_reference(reference)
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
            swaps = lambda r: order_disagreement(near_to_far(r["objects"], np.array([p[:2] for p in r["poses"]]),  # noqa: E731
                                                             get_robot(cfg.robot).base_pos[:2]), objs)
            rows = sorted((r for r in rows if swaps(r) <= MAX_PUBLISHED_SWAPS), key=swaps)  # what a scene file may record
            for r in rows:
                r["chunk"] = -int(s["scene_id"]) * 1000 - b
                if plan:
                    verdict = plan_survivor((r, cfg.robot, cfg.source, table.to_dict(), gdir, cfg.ycb_root))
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
