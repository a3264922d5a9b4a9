"""SceneReplica's pick sequence as one planning call, ``plan_pick``: every stage of the pick is
planned for a grasp before the grasp is taken, and a grasp whose later stages fail gives way to
the next one (SceneReplica moves on to the next grasp when the pick cannot go on). World frame,
metres, radians, seconds.

Stages (``STAGES``), with the values of SceneReplica's real runs (``PickConfig``):
standoff (OMPL to 10 cm behind the grasp) -> approach (straight, target ignored; see
``grasp_choice``) -> close (2 s: squeeze with the robot's grip force and hold) -> lift (25 cm straight up, the
object carried, its resting contacts allowed) -> wrist (turn the wrist roll by 30 deg) -> dropoff
(OMPL to ``carried_dropoff``: the object above the robot's drop-off bin, the hand turned only
about the vertical, so the grasp carries the same load as during the lift; carried) -> open ->
retreat (10 cm back along the approach axis, else straight up, else none where both run into the
robot; the object released and ignored) -> home (OMPL).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..assets.robots import RobotSpec
from ..common.files import atomic_write_json, read_json
from ..common.validate import Field
from .cartesian import MIN_FRACTION, CartesianResult
from .checker import Attachment, resting_contacts
from .grasp_choice import MAX_SHORTFALL, GraspChoice, check_object, feasible_grasps
from .planner import WorldPlanner
from .poses import STANDOFF
from .trajectory import Trajectory, hold

STAGES = ("standoff", "approach", "close", "lift", "wrist", "dropoff", "open", "retreat", "home")
CARRIED = ("lift", "wrist", "dropoff")  # stages that move the object with the hand
FORMAT_VERSION = 2


@dataclass(frozen=True)
class PickConfig:
    """SceneReplica's pick protocol values (``PROTOCOL_NOTES``; metres, radians, seconds)."""

    standoff: float = STANDOFF
    min_fraction: float = MIN_FRACTION  # of a straight move's waypoints
    max_shortfall: float = MAX_SHORTFALL  # m between the approach's end and the grasp
    close_time: float = 2.0  # s: the gripper closes and holds before the lift
    lift: float = 0.25
    wrist_turn: float = np.radians(30.0)
    open_time: float = 1.0
    retreat: float = 0.10
    max_grasps: int | None = None  # grasps tried, in order (None: all)
    dropoff_pan_shift: float = 0.0  # rad the release point turns about the arm's base axis (tests: a release outside the bin)


def _base_axis_xy(planner: WorldPlanner) -> np.ndarray:
    """World (x, y) of the arm's first joint axis (vertical for Fetch and Panda), m."""
    import mujoco

    m = planner.world.model
    data = mujoco.MjData(m)
    mujoco.mj_kinematics(m, data)
    return data.xanchor[m.joint(planner.robot.arm_joints[0]).id][:2].copy()


def carried_dropoff(planner: WorldPlanner, q_carry, ee_T_object, shift: float = 0.0) -> np.ndarray:
    """The ee pose (4x4) where the gripper opens: the carried object's centre ``release_height``
    above the table top over the centre of the robot's drop-off bin, the hand turned from its
    carrying orientation only about the vertical (so the grasp keeps the load it had in the lift;
    a hand turned to point down drops objects held off their centre). ``shift`` (rad) turns the
    release point about the arm's base axis away from the bin (tests: a release outside it).
    SceneReplica's real runs turn the shoulder pan to the side with the arm as lifted."""
    robot, table = planner.robot, planner.world.table
    T = planner.ee_pose(q_carry)
    obj = T @ np.asarray(ee_T_object, float)
    axis = _base_axis_xy(planner)
    b = robot.dropoff
    goal_xy = np.array([b.centre_x, b.centre_y]) - axis
    c, s_ = np.cos(shift), np.sin(shift)
    goal_xy = axis + np.array([c * goal_xy[0] - s_ * goal_xy[1], s_ * goal_xy[0] + c * goal_xy[1]])
    now = obj[:2, 3] - axis
    yaw = np.arctan2(goal_xy[1] - axis[1], goal_xy[0] - axis[0]) - np.arctan2(now[1], now[0])
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    out = np.eye(4)
    out[:3, :3] = Rz @ T[:3, :3]
    offset = Rz @ (obj[:3, 3] - T[:3, 3])  # object centre from the ee, after the turn
    out[:3, 3] = np.array([goal_xy[0], goal_xy[1], table.top_z + b.release_height]) - offset
    return out


@dataclass
class PickResult:
    """The planned pick. ``stages`` maps stage name -> ``Trajectory`` in execution order (only the
    stages planned, for the grasp taken or the last one tried); ``failed_stage`` is one of
    ``STAGES`` when ``success`` is False, with ``reason``. ``grasp`` is the grasp as requested,
    ``grasp_reached`` the ee pose where the gripper closes (within ``max_shortfall`` of it);
    ``attempts`` lists every grasp tried: index, the stage it failed at (None: taken), reason."""

    success: bool
    reason: str = ""
    failed_stage: str | None = None
    stages: dict = field(default_factory=dict)
    object_name: str = ""
    grasp_index: int | None = None
    grasp: np.ndarray | None = None
    grasp_reached: np.ndarray | None = None
    ee_T_object: np.ndarray | None = None  # the carried object in the ee frame at the close
    lift_height: float = 0.0  # m, ee z gain over the lift stage
    attempts: list = field(default_factory=list)
    seconds: dict = field(default_factory=dict)  # s per stage

    def to_dict(self, robot: RobotSpec | None = None) -> dict:
        mat = lambda T: None if T is None else np.round(T, 6).tolist()  # noqa: E731
        return {"format": "sr_mjx.pick_plan", "format_version": FORMAT_VERSION, "robot": robot.name if robot else None,
                "object": self.object_name, "success": self.success, "reason": self.reason, "failed_stage": self.failed_stage,
                "grasp_index": self.grasp_index, "grasp_world": mat(self.grasp), "grasp_reached": mat(self.grasp_reached),
                "ee_T_object": mat(self.ee_T_object), "lift_height_m": round(self.lift_height, 4), "attempts": self.attempts,
                "seconds": {k: round(v, 4) for k, v in self.seconds.items()},
                "stages": [{"name": k, **v.to_dict()} for k, v in self.stages.items()]}

    def save(self, path: str | Path, robot: RobotSpec | None = None) -> Path:
        """Write the pick plan as JSON (``to_dict``), atomically."""
        return atomic_write_json(path, self.to_dict(robot), indent=None)

    @classmethod
    def load(cls, path: str | Path) -> "PickResult":
        """Read a pick-plan file, every field checked (stages in execution order, each a trajectory)."""
        from .pick_file import parse_pick_plan

        return parse_pick_plan(Field(read_json(path, "pick-plan file"), str(path)))


def plan_pick(planner: WorldPlanner, object_name: str, grasps_world, start_q=None, config: PickConfig = PickConfig(),
              dropoff=None) -> PickResult:
    """Plan SceneReplica's pick of ``object_name`` (see the module docstring): grasps (N, 4, 4)
    world ee poses are tried in SceneReplica's order (``grasp_choice.feasible_grasps``) and the
    first whose every stage plans is taken. ``dropoff``: a 4x4 ee pose or an (n,) configuration
    (default: ``carried_dropoff`` of the carrying configuration). Never raises for an
    infeasible pick: the result says why."""
    check_object(planner, object_name)
    t0 = time.perf_counter()
    out = PickResult(False, object_name=object_name)
    goal = None if dropoff is None else np.asarray(dropoff, float)
    best = None
    screened = set()  # grasps whose screening failure is listed
    for choice in feasible_grasps(planner, object_name, grasps_world, start_q, config.standoff, config.max_grasps,
                                  min_fraction=config.min_fraction, max_shortfall=config.max_shortfall):
        for i, reason in choice.failures.items():  # every grasp that failed its standoff or approach so far
            if i not in screened:
                screened.add(i)
                out.attempts.append({"index": int(i), "failed_stage": reason.split(":")[0].split(" ")[0], "reason": reason})
        if not choice.success:
            if best is None:
                out.failed_stage, out.reason = choice.furthest_stage, choice.reason
            break
        attempt = _after_grasp(planner, object_name, choice, config, goal)
        out.attempts.append({"index": int(choice.index), "failed_stage": attempt.failed_stage, "reason": attempt.reason})
        if attempt.success:
            best = attempt
            break
        if best is None or STAGES.index(attempt.failed_stage) > STAGES.index(best.failed_stage):
            best = attempt  # the failure that got furthest
    if best is not None:
        attempts, out = out.attempts, best
        out.attempts = attempts
    out.seconds["total"] = time.perf_counter() - t0
    return out


def _after_grasp(planner: WorldPlanner, name: str, choice: GraspChoice, config: PickConfig, dropoff) -> PickResult:
    """The stages after the standoff and approach of one grasp (a failed result names the stage)."""
    robot = planner.robot
    out = PickResult(False, object_name=name, grasp_index=choice.index, grasp=choice.grasp)
    out.stages["standoff"] = choice.plan.trajectory
    out.stages["approach"] = choice.approach.trajectory
    q_grasp = choice.approach.path[-1]
    out.grasp_reached = planner.ee_pose(q_grasp)
    out.stages["close"] = hold(q_grasp, config.close_time, robot.arm_joints, robot.gripper_closed_q)
    out.ee_T_object = np.linalg.inv(out.grasp_reached) @ planner.checker.body_pose(name)
    carry = Attachment(name, out.ee_T_object)
    resting = Attachment(name, out.ee_T_object, resting_contacts(planner.world, name))
    up = _stage(out, "lift", planner.scene(attachment=resting), lambda: planner.straight_line(q_grasp, [0.0, 0.0, 1.0], config.lift,
                                                                                              min_fraction=config.min_fraction))
    if up is None:
        return out
    q_lift = up.path[-1]
    out.lift_height = float(planner.ee_pose(q_lift)[2, 3] - out.grasp_reached[2, 3])
    turned = q_lift.copy()
    turned[-1] += config.wrist_turn if q_lift[-1] + config.wrist_turn <= planner.limits[-1, 1] else -config.wrist_turn
    wrist = _stage(out, "wrist", planner.scene(attachment=carry), lambda: planner.plan(turned, q_lift))
    if wrist is None:
        return out
    if dropoff is None:
        dropoff = carried_dropoff(planner, wrist.path[-1], out.ee_T_object, config.dropoff_pan_shift)
    drop = _stage(out, "dropoff", planner.scene(attachment=carry), lambda: planner.plan(dropoff, wrist.path[-1]))
    if drop is None:
        return out
    q_drop = drop.path[-1]
    out.stages["open"] = hold(q_drop, config.open_time, robot.arm_joints, robot.gripper_open_q)
    def retreat():  # back along the approach axis; else straight up; else none (home plans from the drop-off)
        for direction in (-planner.ee_pose(q_drop)[:3, 0], [0.0, 0.0, 1.0]):
            line = planner.straight_line(q_drop, direction, config.retreat, min_fraction=config.min_fraction)
            if line.success:
                return line
        return CartesianResult(True, 0.0, q_drop[None], "no straight retreat: home is planned from the drop-off",
                               hold(q_drop, 0.0, robot.arm_joints, robot.gripper_open_q))

    back = _stage(out, "retreat", planner.scene(ignored=(name,)), retreat)
    if back is None:
        return out
    home = _stage(out, "home", planner.scene(ignored=(name,)), lambda: planner.plan(planner.home, back.path[-1]))
    out.success = home is not None
    return out


def _stage(out: PickResult, name: str, scene, motion):
    """Run ``motion()`` inside the planner ``scene``, record its time; on success store its
    trajectory (the gripper held closed while carrying, open otherwise) and return the result, on
    failure set ``out.failed_stage`` / ``out.reason`` and return None."""
    t = time.perf_counter()
    with scene:
        res = motion()
    out.seconds[name] = time.perf_counter() - t
    if not res.success:
        out.failed_stage, out.reason = name, f"{name}: {res.reason}"
        return None
    traj: Trajectory = res.trajectory
    if name in CARRIED:
        traj.gripper_q = out.stages["close"].gripper_q
    out.stages[name] = traj
    return res
