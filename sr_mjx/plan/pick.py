"""SceneReplica's pick sequence as one planning call: the grasp screening test (``first_feasible_grasp``)
and ``plan_pick`` (standoff, approach, close, lift, drop-off, open, retreat). World frame, metres,
radians, seconds.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..assets.robots import RobotSpec, get_robot
from ..common.errors import PlanningError
from ..common.files import atomic_write_json, read_json
from ..common.validate import Field
from ..world.table import TableSpec
from .cartesian import CartesianResult
from .checker import Attachment, resting_contacts
from .description import WorldDescription
from .ik import IK_CHUNK
from .planner import PlanResult, WorldPlanner
from .poses import (
    CARTESIAN_STEP,
    MIN_GRASP_HEIGHT,
    STANDOFF,
    as_grasps,
    line_waypoints,
    order_grasps,
    standoff_pose,
    top_down_pose,
)
from .trajectory import TRAJECTORY_KEYS, hold, parse_trajectory

LIFT = 0.25  # m straight up after closing


RETREAT = 0.10  # m back along the approach axis after opening


GRIPPER_TIME = 1.0  # s held for closing / opening the gripper


@dataclass
class GraspChoice:
    """Result of ``first_feasible_grasp``: the chosen grasp (index into the input), its plan to
    the standoff pose and its straight approach, or the reason none was feasible."""

    success: bool
    reason: str = ""
    index: int | None = None
    grasp: np.ndarray | None = None
    plan: PlanResult | None = None
    approach: CartesianResult | None = None
    order: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    tried: int = 0
    failures: dict = field(default_factory=dict)  # grasp index -> reason
    furthest_stage: str = "standoff"  # "standoff" or "approach": where the best grasp failed
    seconds: float = 0.0


def check_object(planner: WorldPlanner, name: str) -> None:
    if name not in planner.world.object_bodies:
        raise PlanningError(f"unknown object {name!r} in this world; objects: {', '.join(planner.world.object_bodies) or 'none'}")


def first_feasible_grasp(planner: WorldPlanner, object_name: str | None, grasps_world, start_q=None, standoff: float = STANDOFF,
                         max_grasps: int | None = None, step: float = CARTESIAN_STEP) -> GraspChoice:
    """SceneReplica's feasibility test for one object.

    Grasps (N, 4, 4) world ee poses are ordered by ``order_grasps`` (too-low grasps dropped,
    nearest to the ee at ``start_q`` first). For each: collision-free IK solutions of the
    standoff pose (``standoff`` m back along the approach axis, target object in collision), the
    straight approach from each to the grasp (target object ignored, >= 90 % feasible), then an
    OMPL plan from ``start_q`` to the standoff solutions that passed. The first grasp with a plan
    wins. Standoff IK runs batched over ``IK_CHUNK`` grasps at a time. ``object_name=None``: no
    target object (pure reachability screening)."""
    t_start = time.perf_counter()
    if object_name is not None:
        check_object(planner, object_name)
    grasps = as_grasps(grasps_world)
    start = planner.home if start_q is None else np.asarray(start_q, float)
    order = order_grasps(grasps, planner.ee_pose(start)[:3, 3], planner.world.table.top_z)
    if max_grasps is not None:
        order = order[:max_grasps]
    choice = GraspChoice(False, order=order)
    if len(order) == 0:
        choice.reason = f"no grasp of {len(grasps)} ends at least {MIN_GRASP_HEIGHT * 100:.0f} cm above the table top"
        return choice
    ignored = tuple(set(planner.checker.ignored) | ({object_name} if object_name else set()))
    solutions: dict[int, tuple[np.ndarray, int]] = {}
    for pos, i in enumerate(order.tolist()):
        choice.tried += 1
        G = grasps[i]
        S = standoff_pose(G, standoff)
        if i not in solutions:  # standoff IK for the next IK_CHUNK grasps in one batched call
            chunk = order[pos:pos + IK_CHUNK].tolist()
            solved = planner.ik_batch(np.stack([standoff_pose(grasps[j], standoff) for j in chunk]), start)
            solutions.update(zip(chunk, solved))
        cands, n_conv = solutions[i]
        if len(cands) == 0:
            choice.failures[i] = "standoff pose: " + ("no IK solution" if n_conv == 0 else "IK solutions in collision")
            continue
        with planner.scene(ignored, planner.checker.attachment):
            lines = planner.straight_lines(cands, line_waypoints(S[:3, 3], G[:3, 0], standoff, step), G[:3, :3])
        good = [k for k, ln in enumerate(lines) if ln.success]
        if not good:
            choice.failures[i] = f"approach: {max(lines, key=lambda ln: ln.fraction).reason}"
            continue
        plan = planner.plan(cands[good], start)
        if not plan.success:
            choice.failures[i] = f"standoff plan: {plan.reason}"
            continue
        k = good[int(np.argmin(np.linalg.norm(cands[good] - plan.goal, axis=1)))]
        choice.success, choice.index, choice.grasp, choice.plan, choice.approach = True, i, G, plan, lines[k]
        break
    reasons = list(choice.failures.values())
    if not choice.success and not any(r.startswith("standoff plan") for r in reasons) and any(r.startswith("approach") for r in reasons):
        choice.furthest_stage = "approach"
    if not choice.success:
        counts: dict[str, int] = {}
        for r in choice.failures.values():
            key = r.split(":")[0]
            counts[key] = counts.get(key, 0) + 1
        summary = ", ".join(f"{v} failed at {k}" for k, v in counts.items())
        first = next(iter(choice.failures.values()))
        choice.reason = f"none of {choice.tried} grasps is feasible ({summary}); nearest: {first}"
    choice.seconds = time.perf_counter() - t_start
    return choice


def default_dropoff(robot: RobotSpec, table: TableSpec) -> np.ndarray:
    """Drop-off ee pose on the robot's right (-y): pointing down with the fingers closing along y,
    0.30 m above the table top, 0.05 m in from its near edge and 0.15 m in from its right edge
    (Fetch reaches it and the 0.10 m retreat above it)."""
    x = table.centre_x - table.size_x / 2 + 0.05
    y = table.centre_y - table.size_y / 2 + 0.15
    return top_down_pose([x, y, table.top_z + 0.30], np.pi / 2)


STAGES = ("standoff", "approach", "close", "lift", "dropoff", "open", "retreat")


@dataclass
class PickResult:
    """SceneReplica's pick sequence. ``stages`` maps stage name -> ``Trajectory`` in execution
    order (only the stages planned); ``failed_stage`` is one of ``STAGES`` when ``success`` is
    False, with ``reason``."""

    success: bool
    reason: str = ""
    failed_stage: str | None = None
    stages: dict = field(default_factory=dict)
    object_name: str = ""
    grasp_index: int | None = None
    grasp: np.ndarray | None = None
    lift_height: float = 0.0  # m, ee z gain over the lift stage
    seconds: dict = field(default_factory=dict)  # s per stage

    def to_dict(self, robot: RobotSpec | None = None) -> dict:
        return {"format": "sr_mjx.pick_plan", "format_version": 1, "robot": robot.name if robot else None,
                "object": self.object_name, "success": self.success, "reason": self.reason, "failed_stage": self.failed_stage,
                "grasp_index": self.grasp_index, "grasp_world": None if self.grasp is None else np.round(self.grasp, 6).tolist(),
                "lift_height_m": round(self.lift_height, 4), "seconds": {k: round(v, 4) for k, v in self.seconds.items()},
                "stages": [{"name": k, **v.to_dict()} for k, v in self.stages.items()]}

    def save(self, path: str | Path, robot: RobotSpec | None = None) -> Path:
        """Write the pick plan as JSON (``to_dict``), atomically."""
        return atomic_write_json(path, self.to_dict(robot), indent=None)

    @classmethod
    def load(cls, path: str | Path) -> "PickResult":
        """Read a pick-plan file, every field checked (stages in execution order, each a trajectory)."""
        return parse_pick_plan(Field(read_json(path, "pick-plan file"), str(path)))


PICK_KEYS = ("format", "format_version", "robot", "object", "success", "reason", "failed_stage", "grasp_index", "grasp_world",
             "lift_height_m", "seconds", "stages")


def parse_pick_plan(f: Field) -> PickResult:
    """A ``PickResult`` from its JSON form, strictly checked."""
    from ..assets.robots import ROBOTS

    f.expect_format("sr_mjx.pick_plan", "pick-plan")
    d = f.dict(required=PICK_KEYS)
    d["format"].str(choices=("sr_mjx.pick_plan",))
    d["format_version"].int(1, 1)
    d["robot"].optional("str", choices=ROBOTS)
    stages = {}
    for e in d["stages"].list(max_len=len(STAGES)):
        name = e.dict(required=("name",), optional=TRAJECTORY_KEYS)["name"].str(choices=STAGES)
        if name in stages or (stages and STAGES.index(name) < STAGES.index(list(stages)[-1])):
            e.fail(f"stage {name!r} repeats or comes out of order (order: {list(STAGES)})")
        stages[name] = parse_trajectory(e, extra_keys=("name",))
    success = d["success"].bool()
    failed = d["failed_stage"].optional("str", choices=STAGES)
    if success and (failed is not None or list(stages) != list(STAGES)):
        d["success"].fail(f"a successful pick has every stage {list(STAGES)} and no failed stage")
    grasp = None if d["grasp_world"].value is None else d["grasp_world"].matrix(4, 4, 4)
    if grasp is not None and (not np.allclose(grasp[3], [0, 0, 0, 1]) or not np.allclose(grasp[:3, :3].T @ grasp[:3, :3], np.eye(3), atol=1e-4)
                              or np.abs(grasp[:3, 3]).max() > 10.0):
        d["grasp_world"].fail("expected a rigid transform (orthonormal rotation, last row [0 0 0 1], position within 10 m)")
    seconds = {k: v.float(0.0, 1e7, unit="s") for k, v in d["seconds"].dict(optional=("standoff+approach",) + STAGES).items()}
    return PickResult(success, d["reason"].str(max_len=100_000), failed, stages, d["object"].str(max_len=200),
                      d["grasp_index"].optional("int", 0, 10**9), grasp, d["lift_height_m"].float(-10.0, 10.0, unit="m"), seconds)


def plan_pick(planner: WorldPlanner, object_name: str, grasps_world, start_q=None, dropoff=None,
              standoff: float = STANDOFF, lift: float = LIFT, retreat: float = RETREAT) -> PickResult:
    """Plan SceneReplica's pick sequence for ``object_name`` as one call.

    Stages: ``standoff`` (OMPL to ``standoff`` m behind the first feasible grasp, see
    ``first_feasible_grasp``; target in collision), ``approach`` (straight line to the grasp;
    target ignored), ``close``, ``lift`` (``lift`` m straight up; the target carried, its resting
    contacts allowed), ``dropoff`` (OMPL to ``dropoff``: a 4x4 ee pose, an (n,) configuration, or
    ``default_dropoff``; the target carried), ``open``, ``retreat`` (``retreat`` m back along the
    approach axis; the target released and ignored)."""
    check_object(planner, object_name)
    out = PickResult(False, object_name=object_name)
    robot = planner.robot
    t = time.perf_counter()
    choice = first_feasible_grasp(planner, object_name, grasps_world, start_q, standoff)
    out.seconds["standoff+approach"] = time.perf_counter() - t
    if not choice.success:
        out.failed_stage, out.reason = choice.furthest_stage, choice.reason
        return out
    out.grasp_index, out.grasp = choice.index, choice.grasp
    out.stages["standoff"] = choice.plan.trajectory
    out.stages["approach"] = choice.approach.trajectory
    q_grasp = choice.approach.path[-1]
    out.stages["close"] = hold(q_grasp, GRIPPER_TIME, robot.arm_joints, robot.gripper_closed_q)
    ee_T_obj = np.linalg.inv(planner.ee_pose(q_grasp)) @ planner.checker.body_pose(object_name)
    carry = Attachment(object_name, ee_T_obj)
    up = _timed_stage(out, "lift", planner.scene(attachment=Attachment(object_name, ee_T_obj, resting_contacts(planner.world, object_name))),
                      lambda: planner.straight_line(q_grasp, [0.0, 0.0, 1.0], lift), robot.gripper_closed_q)
    if up is None:
        return out
    q_lift = up.path[-1]
    out.lift_height = float(planner.ee_pose(q_lift)[2, 3] - planner.ee_pose(q_grasp)[2, 3])
    goal = default_dropoff(robot, planner.world.table) if dropoff is None else np.asarray(dropoff, float)
    drop = _timed_stage(out, "dropoff", planner.scene(attachment=carry), lambda: planner.plan(goal, q_lift), robot.gripper_closed_q)
    if drop is None:
        return out
    q_drop = drop.path[-1]
    out.stages["open"] = hold(q_drop, GRIPPER_TIME, robot.arm_joints, robot.gripper_open_q)
    back = _timed_stage(out, "retreat", planner.scene(ignored=(object_name,)),
                        lambda: planner.straight_line(q_drop, -planner.ee_pose(q_drop)[:3, 0], retreat))
    if back is None:
        return out
    out.success = True
    return out


def _timed_stage(out: "PickResult", name: str, scene, motion, gripper_q: float | None = None):
    """Run ``motion()`` inside the planner ``scene`` context, record its time in ``out.seconds``;
    on success store its trajectory (holding ``gripper_q`` if given) and return the result, on
    failure set ``out.failed_stage``/``out.reason`` and return None."""
    t = time.perf_counter()
    with scene:
        res = motion()
    out.seconds[name] = time.perf_counter() - t
    if not res.success:
        out.failed_stage, out.reason = name, f"{name}: {res.reason}"
        return None
    out.stages[name] = res.trajectory
    if gripper_q is not None:
        out.stages[name].gripper_q = gripper_q
    return res


def top_down_grasps(planner: WorldPlanner, object_name: str, n_yaw: int = 12, depth: float = 0.03,
                    width_margin: float = 0.01) -> np.ndarray:
    """Simple top-down grasp candidates (N, 4, 4) for an object (until a grasp module exists):
    above the centre of its collision geometry's bounding box, ``depth`` m below its top (at most
    half its height), closing directions at ``n_yaw`` yaws over [0, pi) whose width across the
    object fits the gripper (``gripper_max_opening - width_margin``)."""
    check_object(planner, object_name)
    pts = planner.world.body_points(object_name)
    lo, hi = pts.min(0), pts.max(0)
    centre = 0.5 * (lo + hi)
    z = hi[2] - min(depth, 0.5 * (hi[2] - lo[2]))
    out = []
    for k in range(n_yaw):
        yaw = k * np.pi / n_yaw
        u = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        width = np.ptp(pts @ u)
        if width <= planner.robot.gripper_max_opening - width_margin:
            out.append(top_down_pose([centre[0], centre[1], z], yaw))
    return np.array(out).reshape(-1, 4, 4)


def plan_scene_object(scene_path: str | Path, object_id: str, out_path: str | Path, robot: str | None = None,
                      **planner_options) -> dict:
    """``sr-mjx plan``: load a scene JSON (``WorldDescription`` form), plan the pick of
    ``object_id`` with ``top_down_grasps`` and ``plan_pick``, write the pick plan (every stage's
    trajectory) as JSON to ``out_path`` and return a summary dict. ``robot``, when given, must
    match the scene's robot; ``planner_options`` go to ``WorldPlanner``. A pick that cannot be
    planned is written and returned with ``success: false`` and its reason, not raised."""
    desc = WorldDescription.load(scene_path)
    if robot is not None and get_robot(robot).name != get_robot(desc.robot).name:
        raise PlanningError(f"scene {str(scene_path)!r} is for robot {desc.robot!r}, not {robot!r}")
    t0 = time.perf_counter()
    planner = WorldPlanner.from_description(desc, **planner_options)
    if object_id not in planner.world.object_bodies:
        raise PlanningError(f"object {object_id!r} is not in scene {str(scene_path)!r}; objects: {', '.join(planner.world.object_bodies) or 'none'}")
    grasps = top_down_grasps(planner, object_id)
    result = plan_pick(planner, object_id, grasps)
    path = result.save(out_path, planner.robot)
    return {"scene": str(scene_path), "object": object_id, "robot": planner.robot.name, "success": result.success,
            "failed_stage": result.failed_stage, "reason": result.reason, "grasps": len(grasps), "grasp_index": result.grasp_index,
            "stages": list(result.stages), "duration_s": round(sum(t.duration for t in result.stages.values()), 3),
            "lift_height_m": round(result.lift_height, 4), "planning_s": round(time.perf_counter() - t0, 3), "out": str(path)}
