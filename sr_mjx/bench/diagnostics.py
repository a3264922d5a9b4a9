"""Execution diagnostics of one pick, measured from its rollout states, so that a pick that was
not held has a measured cause in its record (``picks.jsonl``'s ``"execution"``).

Frames and units: positions in the world frame, metres; the hand is the robot's ee site
(``RobotSpec.ee_site``), its orientation that site's frame; hand orientation errors in degrees,
joint errors in radians, forces in newtons. The reference of the tracking errors is what the arm
was commanded: the position servos' targets (the planned trajectory sampled at the physics step),
whose last approach sample is the plan's grasp configuration (``PickResult.grasp_reached``: the
forward kinematics of the approach's last waypoint, within ``PickConfig.max_shortfall`` = 2 mm of
the grasp requested); the robot's fixed joints (Fetch's torso and head) at their set values.

``ExecutionDiagnostics`` fields:

- ``grasp_position_error_m`` / ``grasp_rotation_error_deg``: the ee site at the end of the
  ``approach`` stage against the planned grasp pose (position distance; angle of the relative
  rotation);
- ``approach_joint_error_rad``: the largest |q - q_commanded| over the arm joints and the steps of
  the approach;
- ``close_finger_m``: each finger joint's position at the end of the ``close`` stage (0 closed;
  the opening is their sum); ``close_touching``: whether each finger touches the target there;
  ``close_force_n``: the total normal force between the finger bodies and the target there;
- ``lift_slip_m``: the target centre's displacement in the hand frame from the end of the close to
  the end of the ``lift`` stage (the taxonomy's ``slip_after_lift`` is only the change of its
  distance to the ee site, blind to a slide or swing at constant distance);
  ``lift_turn_deg``: the target's rotation in the hand frame over the same interval;
  ``lift_force_n``: the finger-target normal force at the end of the lift.

Contact forces are MuJoCo's (``mj_contactForce``, normal component) at the recorded state under
that step's controls.

Measured on the benchmark's own runs (2026-12-17, grasp protocol 6, native physics, the four
oracle reports of ``benchmarks/results/reports``: 784 executed picks; the robot's arm without the
gym Fetch's forearm-roll spring, ``assets.robots._servos_only``): the Fetch's hand ends the
approach a median 1.5 mm (95th percentile 2.6 mm, at most 3.6 mm) and 0.09 deg (at most 0.25
deg) from its planned grasp pose, the Panda's 0.8 mm (at most 3.0 mm) and 0.11 deg; the arm
joints track their targets to a median 3.0 mrad over the approach (the Fetch; at most 3.9); on
one traced pick (the mustard bottle's grasp 24) that is lag of the timed approach: 1.3 mm at its
end, 0.4 mm 0.2 s into the close. With the spring (protocol 5's runs) the Fetch's hand ended the
approach a median 2.8 mm and 0.44 deg off; the forearm roll sat 4.6 mrad off its target at home
and 6.8 mrad at that traced grasp, at rest. Under the database's perception noise
(``model_based_trial_noise``) one of 199 picks ended 8.6 mm / 1.1 deg off (16 mrad at a joint):
the hand met the displaced object before the grasp (inferred, not traced). Placed picks closed
with both fingers on the object at 60.0 N (two fingers at half of the rated 60 N each) and
slipped a median 2.1 mm in the hand over the lift; picks later dropped in transit slipped 7.4 mm
(default set; YCB replica 3.7 and 15.8 mm). ``TRACKING_BOUND_M`` / ``TRACKING_BOUND_DEG`` bound
the tracking error at the grasp of an unperturbed pick with margin over that.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

TRACKING_BOUND_M = 0.004  # m: the ee site's position error at the grasp stays under this (oracle runs: <= 3.6 mm)
TRACKING_BOUND_DEG = 0.5  # deg: ... and its orientation error (oracle runs: <= 0.29 deg)
EXECUTION_KEYS = ("grasp_position_error_m", "grasp_rotation_error_deg", "approach_joint_error_rad", "close_finger_m",
                  "close_touching", "close_force_n", "lift_slip_m", "lift_turn_deg", "lift_force_n")
_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass
class ExecutionDiagnostics:
    """One executed pick's diagnostics (module docstring: frames, units)."""

    grasp_position_error_m: float
    grasp_rotation_error_deg: float
    approach_joint_error_rad: float
    close_finger_m: list
    close_touching: list
    close_force_n: float
    lift_slip_m: float | None = None
    lift_turn_deg: float | None = None
    lift_force_n: float | None = None

    def to_record(self) -> dict:
        """The ``"execution"`` record: plain JSON, metres and radians to 6 decimals, degrees and
        newtons to 4."""
        def r(v, n):
            return None if v is None else round(float(v), n)

        out = {k: r(v, 4 if k.endswith(("_deg", "_n")) else 6) for k, v in asdict(self).items() if not isinstance(v, list)}
        out["close_finger_m"] = [r(v, 6) for v in self.close_finger_m]
        out["close_touching"] = [bool(v) for v in self.close_touching]
        return {k: out[k] for k in EXECUTION_KEYS}


def rotation_angle_deg(Ra, Rb) -> float:
    """The angle (deg) of the rotation taking frame ``Ra`` to ``Rb`` (3x3 each)."""
    c = (np.trace(np.asarray(Ra).T @ np.asarray(Rb)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def finger_target_contacts(model: mujoco.MjModel, data: mujoco.MjData, finger_bodies, target_body: int) -> tuple[list, float]:
    """(per finger body: does one of its contacts touch ``target_body``; the total normal contact
    force in N between the fingers and the target) of ``data`` after ``mj_forward``."""
    touching, total, f6 = [False] * len(finger_bodies), 0.0, np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        pair = {int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])}
        for k, fb in enumerate(finger_bodies):
            if pair == {int(fb), int(target_body)}:
                touching[k] = True
                if c.efc_address >= 0:
                    mujoco.mj_contactForce(model, data, i, f6)
                    total += float(f6[0])
    return touching, total


def _arm(model: mujoco.MjModel, robot) -> tuple[np.ndarray, np.ndarray]:
    """(qpos addresses, position actuator ids) of the arm joints."""
    return (np.array([model.jnt_qposadr[model.joint(j).id] for j in robot.arm_joints]),
            np.array([model.actuator(f"act:{j}").id for j in robot.arm_joints]))


def measure(run, states: np.ndarray, data: mujoco.MjData | None = None) -> ExecutionDiagnostics | None:
    """The diagnostics of a finite rollout ``states`` (T, nstate; ``mjSTATE_FULLPHYSICS``, state
    t after step t) of ``run`` (an ``execution.PickRun``), or None when its marks lack the
    approach or the close. ``data``: scratch MjData of the run's model (overwritten)."""
    marks = run.marks
    if not all(k in marks for k in ("standoff", "approach", "close")):
        return None
    world = run.world.world
    model, robot = world.model, world.robot
    data = mujoco.MjData(model) if data is None else data
    qpos = states[:, 1:1 + model.nq]
    adr, act = _arm(model, robot)
    site = model.site(robot.ee_site).id
    fingers = [int(model.joint(j).bodyid[0]) for j in robot.gripper_joints]
    target = int(model.body(run.target).id)

    def hand(q) -> tuple[np.ndarray, np.ndarray]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy()

    def grip(t) -> tuple[list, float]:
        mujoco.mj_setState(model, data, states[t], _FULL)
        data.ctrl[:] = run.ctrl[min(t, len(run.ctrl) - 1)]
        mujoco.mj_forward(model, data)
        return finger_target_contacts(model, data, fingers, target)

    t_grasp = marks["approach"] - 1
    planned = np.array(run.qpos0, float)
    planned[adr] = run.ctrl[t_grasp, act]
    (p_ref, R_ref), (p, R) = hand(planned), hand(qpos[t_grasp])
    steps = slice(marks["standoff"], marks["approach"])
    joint_error = float(np.abs(qpos[steps][:, adr] - run.ctrl[steps][:, act]).max())
    t_close = marks["close"] - 1
    touching, force = grip(t_close)
    out = ExecutionDiagnostics(float(np.linalg.norm(p - p_ref)), rotation_angle_deg(R_ref, R), joint_error,
                               [float(qpos[t_close, model.jnt_qposadr[model.joint(j).id]]) for j in robot.gripper_joints],
                               touching, force)
    if "lift" in marks:
        t_lift = marks["lift"] - 1
        sl = run.world.slices[run.target]

        def in_hand(t) -> tuple[np.ndarray, np.ndarray]:
            e, Re = hand(qpos[t])
            v = qpos[t, sl]
            Ro = np.empty(9)
            mujoco.mju_quat2Mat(Ro, v[3:] / np.linalg.norm(v[3:]))
            return Re.T @ (v[:3] - e), Re.T @ Ro.reshape(3, 3)

        (a, Ra), (b, Rb) = in_hand(t_close), in_hand(t_lift)
        out.lift_slip_m, out.lift_turn_deg = float(np.linalg.norm(b - a)), rotation_angle_deg(Ra, Rb)
        out.lift_force_n = grip(t_lift)[1]
    return out
