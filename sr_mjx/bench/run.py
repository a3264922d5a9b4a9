"""``sr-mjx bench run``: SceneReplica's pick-and-place protocol over a scene set, episodes advancing
together, results streamed and resumable.

An episode is one (scene, pick order, pipeline, seed) (``episodes``). Round k takes the k-th pick
of every unfinished episode: perception estimates every object still on the table (the pipeline's
pose-error model, drawn from the episode's own seed), all k-th picks are planned on a process pool
against those estimates (``planning``), all planned picks run as one batched whole-robot rollout
(``execution``), each is judged from the simulated truth (``taxonomy``), and the round's records
are appended to ``picks.jsonl`` in one fsynced write. Objects stay where physics left them for the
next pick (SceneReplica re-perceives and never resets), unless ``reset_between_picks``.

Run directory: ``run.json`` (the settings; a run with other settings is refused), ``picks.jsonl``
(one record per pick; each carries the poses after it, so ``--resume`` rebuilds every episode and
continues with no pick lost or repeated) and ``timing.json`` (seconds per stage, summed over
sessions). Stored poses are rounded to 1e-6 and the live state uses the rounded values, so a
resumed run writes the records an uninterrupted one would.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..common.errors import SrMjxError
from ..common.files import atomic_write_json, check_writable_dir, file_sha256
from ..common.jsonl import append_jsonl, read_jsonl
from .episodes import EpisodeKey, EpisodeState, episode_keys, parse_orders
from .execution import ExecutionWorld, PickRun, check_backend, execute, pick_controls
from .perceive import perceive_pick
from .pipelines import get_pipeline
from .planning import RESTING_TILT_DEG, PickPlanner, PickRequest, ensure_grasp_sets, matching_stable_pose
from .records import judge_pick, parse_row
from .settings import RunSettings, Timing, check_settings
from .taxonomy import DEFAULT_THRESHOLD

__all__ = ["BenchmarkRun", "parse_row"]


class BenchmarkRun:
    """One run directory (see the module docstring)."""

    def __init__(self, scene_file, out, pipeline: str, orders="nearest_first,random", seeds: int = 1, backend: str = "native",
                 reset_between_picks: bool = False, threshold: float = DEFAULT_THRESHOLD, grasp_dir=None, ycb_root=None,
                 workers: int | None = None, planner_options: dict | None = None, grip_force_scale: float = 1.0,
                 dropoff_pan_shift: float = 0.0, threads: int | None = None, pose_file=None, grasp_file=None):
        """``pipeline``: a name of ``pipelines.PIPELINES`` or a ``Pipeline``. ``grasp_dir``: the
        grasp sets, which must all be there; unset, the scene file's ``grasps/`` folder, filled
        from the built-in database (or generated) where missing. ``grip_force_scale`` and
        ``dropoff_pan_shift`` (rad) change the robot's finger force and the drop-off pan angle: they are
        recorded in ``run.json`` and exist for tests and sensitivity studies. ``workers`` planning
        processes (default: one per core) and ``threads`` execution threads (default: all cores)
        change the speed, never the records. ``pose_file`` / ``grasp_file``: a real estimator's
        output for the exported steps (``perception.estimate_files``): the pipeline becomes its
        ``+poses`` / ``+grasps`` variant (``pipelines.with_estimate_files``)."""
        from ..perception.estimate_files import load_estimates
        from ..scenes.files import load_scenes
        from .pipelines import Pipeline, with_estimate_files

        base = pipeline if isinstance(pipeline, Pipeline) else get_pipeline(pipeline)
        self.pipeline = with_estimate_files(base, poses=pose_file is not None, grasps=grasp_file is not None)
        self.files = {k: load_estimates(v, k) for k, v in (("poses", pose_file), ("grasps", grasp_file)) if v is not None}
        self.orders = parse_orders(orders) if isinstance(orders, str) else parse_orders(",".join(orders))
        if int(seeds) < 1:
            raise SrMjxError(f"--seeds must be at least 1, got {seeds}")
        check_backend(backend)  # before any work, not after the first round's planning
        if not (threshold > 0 and np.isfinite(threshold)):
            raise SrMjxError(f"perception threshold must be a positive number of metres, got {threshold}")
        self.scene_file, self.out = Path(scene_file), Path(out)
        self.scenes, _ = load_scenes(self.scene_file, ycb_root=ycb_root)
        self.ycb_root, self.workers, self.planner_options, self.threads = ycb_root, workers, planner_options, threads
        self.grasp_dir = Path(grasp_dir) if grasp_dir is not None else self.scene_file.parent / "grasps"
        self.require_grasps = grasp_dir is not None
        self.settings = RunSettings(str(self.scene_file), file_sha256(self.scene_file), self.pipeline.to_dict(), self.orders, int(seeds),
                                    backend, bool(reset_between_picks), float(threshold), str(self.grasp_dir),
                                    float(grip_force_scale), float(dropoff_pan_shift),
                                    {k: {"path": f.path, "sha256": f.sha256} for k, f in self.files.items()})
        self.by_id = {s.scene_id: s for s in self.scenes}
        self.worlds: dict[int, ExecutionWorld] = {}
        self.timing = Timing()

    # ----------------------------------------------------------------- setup
    def _grasp_sets(self) -> dict:
        return ensure_grasp_sets(self.scenes, self.grasp_dir, self.require_grasps, self.ycb_root)

    def _world(self, scene) -> ExecutionWorld:
        if scene.scene_id not in self.worlds:
            self.worlds[scene.scene_id] = ExecutionWorld.build(scene.robot, scene.table.to_dict(),
                                                               [(o.object_id, scene.source, tuple(o.pose)) for o in scene.objects],
                                                               self.ycb_root, self.settings.grip_force_scale)
        return self.worlds[scene.scene_id]

    def _restore(self, rows: list[dict]) -> dict[EpisodeKey, EpisodeState]:
        states = {}
        keys = episode_keys(self.scenes, self.orders, self.pipeline.name, self.settings.seeds, self.pipeline.seed_name)
        for key in keys:
            states[key] = EpisodeState.start(key, self.by_id[key.scene_id])
        seen = set()
        for r in rows:
            key = EpisodeKey(r["scene_id"], r["order"], r["pipeline"], r["seed"])
            if key not in states:
                raise SrMjxError(f"{self.out / 'picks.jsonl'}: a record of episode {key.name}, which this run does not have")
            st = states[key]
            if (key, r["order_index"]) in seen or r["order_index"] != st.next_pick:
                raise SrMjxError(f"{self.out / 'picks.jsonl'}: episode {key.name} pick {r['order_index']} is repeated or out of order")
            seen.add((key, r["order_index"]))
            st.replay(r, f"{self.out / 'picks.jsonl'}: episode {key.name} pick {r['order_index']}")
        return states

    # ----------------------------------------------------------------- one round
    def _requests(self, states: list[EpisodeState]) -> tuple[list[PickRequest], list[dict]]:
        reqs, context = [], []
        for st in states:
            scene, k = st.scene, st.next_pick
            truth = st.table_truth(self.settings.reset_between_picks)
            on_table = list(truth)
            seen = perceive_pick(st, truth, on_table, self.pipeline, self._world(scene), self.ycb_root, self.files)
            target = st.target
            # the stable pose the target truly rests in, for the database's predicted success (an
            # untouched object creeps by a fraction of a millimetre between picks; a knocked-over
            # one may rest in another stable pose, or lean on a neighbour in none)
            stable = (matching_stable_pose(self._world(scene).models[target], truth[target], RESTING_TILT_DEG)
                      if target in truth else None)
            reqs.append(PickRequest(st.key.name, target, scene.robot, scene.table.to_dict(), scene.source,
                                    {o: (None if p is None else tuple(p)) for o, p in seen.estimates.items()}, self.pipeline,
                                    str(self.grasp_dir), st.key.rng_seed(k, 1), self.ycb_root, stable, self.settings.dropoff_pan_shift,
                                    seen.boxes, seen.cloud, seen.file_grasps))
            context.append({"truth": truth, "errors": seen.errors, "metrics": seen.metrics, "estimate_file": seen.estimate_file})
        return reqs, context

    def _round(self, states: list[EpisodeState], planner: PickPlanner, versions: dict) -> list[dict]:
        t0 = time.perf_counter()
        reqs, context = self._requests(states)
        t1 = time.perf_counter()
        plans = planner.plan(reqs)
        t2 = time.perf_counter()
        runs, run_of = [], {}
        for i, (st, plan, ctx) in enumerate(zip(states, plans, context)):
            if plan.success:
                ew = self._world(st.scene)
                ctrl, marks = pick_controls(ew.world, plan.stages)
                run_of[i] = len(runs)
                runs.append(PickRun(ew, ew.table_qpos(ctx["truth"]), ctrl, marks, plan.target))  # as this pick finds the table
        traces = execute(runs, backend=self.settings.backend, threads=self.threads) if runs else []
        t3 = time.perf_counter()
        rows = [judge_pick(st, plan, ctx, traces[run_of[i]] if i in run_of else None, self._world(st.scene), self.settings, versions)
                for i, (st, plan, ctx) in enumerate(zip(states, plans, context))]
        t4 = time.perf_counter()
        self.timing.perception += t1 - t0
        self.timing.planning += t2 - t1
        self.timing.execution += t3 - t2
        self.timing.judging += t4 - t3
        self.timing.picks += len(rows)
        self.timing.rounds += 1
        return rows

    # ----------------------------------------------------------------- the run
    def run(self, resume: bool = False, progress: bool = True) -> dict:
        """Run (or continue) every episode; returns a summary. Records stream to ``picks.jsonl``."""
        from tqdm import tqdm

        check_writable_dir(self.out, "benchmark run directory (--out)")
        check_settings(self.out, self.settings, resume)
        versions = self._grasp_sets()
        atomic_write_json(self.out / "run.json", self.settings.to_dict())
        picks = self.out / "picks.jsonl"
        rows = read_jsonl(picks, parse_row, repair=True)
        states = self._restore(rows)
        timing_path = self.out / "timing.json"
        self.timing = Timing.load(timing_path)
        total = sum(len(s.order) for s in states.values())
        done = sum(s.next_pick for s in states.values())
        t_start, new = time.perf_counter(), 0
        bar = tqdm(total=total, initial=done, desc="picks", unit="pick", disable=not progress)
        with PickPlanner(self.workers, self.planner_options) as planner:
            while True:
                active = [s for s in states.values() if not s.done]
                if not active:
                    break
                k = min(s.next_pick for s in active)
                batch = [s for s in active if s.next_pick == k]
                new_rows = self._round(batch, planner, versions)
                append_jsonl(picks, new_rows)
                atomic_write_json(timing_path, self.timing.to_dict())
                new += len(new_rows)
                bar.update(len(new_rows))
        bar.close()
        self.timing.sessions.append({"picks": new, "wall_s": round(time.perf_counter() - t_start, 3)})
        atomic_write_json(timing_path, self.timing.to_dict())
        all_rows = read_jsonl(picks, parse_row)
        return {"out": str(self.out), "picks": len(all_rows), "new_picks": new, "pick_place_success": sum(r["pick_place_success"] for r in all_rows),
                "grasp_success": sum(r["grasp_success"] for r in all_rows), "timing": self.timing.to_dict()}

