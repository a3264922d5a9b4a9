"""Parallel-jaw gripper geometry shared by grasp sampling and grasp trials.

Frame: the end-effector frame of ``robots`` (site ``sr_mjx:ee``): origin at the grasp centre,
x = approach (out of the palm towards the object), y = closing direction, z = x cross y.
A finger is a box ``finger_length`` long along x, ``finger_thickness`` along y, ``finger_height``
along z, its centre ``finger_offset`` m along x from the origin; with the gripper opened to
``width`` the fingers' inner faces are at y = +-width/2. The palm is a box behind the fingers.
Lengths in metres, forces in newtons.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import UnknownRobotError

# The finger drive, the same in the grasp-trial world and on the whole robot: a position servo
# whose reference moves from open towards a target past the closed stop at the gripper's finger
# speed (``finger_reference``); once a finger meets the object the reference runs on, the servo
# error grows at kp * speed (250 N/s) and the force limit sets the squeeze, GRIP_FORCE_SHARE of
# the gripper's rated force, about 0.12 s after the contact. A reflected drive inertia and stiff
# limit and pad time constants keep a 30 N finger from sinking into its stop or the object. Until
# grasp protocol 4 the reference jumped to the squeeze target: a finger struck at 1-2 m/s, sank
# ~6 mm into the object within two steps and MuJoCo pushed the hand out of the overlap, off
# shallow grasps (README, "finger speed"); a damper that capped the speed instead made the
# squeezing fingers chatter (3-17 N instead of 30 N).
FINGER_KP = 5000.0  # N/m
FINGER_KV = 75.0  # N s/m: about critical for the 0.25-0.3 kg finger plus armature
FINGER_ARMATURE = 0.2  # kg (slide joint)
FINGER_DAMPING = 2.0  # N s/m
SQUEEZE_TARGET = -0.06  # m: the finger target while closed
GRIP_FORCE_SHARE = 0.5  # of the rated force: 60 N ejected 8-10 % of light objects in trials (README)
PAD_FRICTION = (1.0, 0.01, 0.0001)  # sliding, torsional, rolling
PAD_CONDIM = 6  # torsional and rolling friction at the pads: a held cylinder does not spin out
# Contact impedance and margin of the pads and the palm, MuJoCo's defaults, set explicitly in both
# worlds: the gym Fetch's own (solimp 0.99 0.99 0.01, margin 1 mm, on every robot geom) made the
# robot's pad contacts about 10x less soft than the trial world's (MuJoCo's regulariser scales with
# (1 - d) / d: 0.01 against 0.11), so the robot held knife-edge grasps that the trials let slip
# (README, "one contact model").
HAND_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
HAND_MARGIN = 0.0  # m
HAND_SOLREF = (0.02, 1.0)  # palm; the pads use a 2-step time constant


@dataclass(frozen=True)
class GripperSpec:
    name: str
    max_opening: float
    finger_length: float
    finger_thickness: float
    finger_height: float
    finger_offset: float  # finger box centre along x
    palm_depth: float  # along x, behind the fingers
    palm_width: float  # along y
    palm_height: float  # along z
    finger_force: float  # N per finger
    finger_mass: float = 0.05
    finger_speed: float = 0.05  # m/s per finger: the closing speed of the finger reference

    def stroke_time(self) -> float:
        """Seconds the finger reference takes from fully open to the closed stop at ``finger_speed``."""
        return self.max_opening / 2 / self.finger_speed

    def boxes(self, width: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """(centre, half-size) of the two fingers and the palm in the ee frame, opened to ``width``."""
        hx, hy, hz = self.finger_length / 2, self.finger_thickness / 2, self.finger_height / 2
        out = [(np.array([self.finger_offset, s * (width / 2 + hy), 0.0]), np.array([hx, hy, hz])) for s in (1.0, -1.0)]
        palm_x = self.finger_offset - hx - self.palm_depth / 2
        out.append((np.array([palm_x, 0.0, 0.0]), np.array([self.palm_depth / 2, self.palm_width / 2, self.palm_height / 2])))
        return out

    @property
    def fingertip_x(self) -> float:
        """x of the fingertips (their far end along the approach) in the ee frame."""
        return self.finger_offset + self.finger_length / 2


# finger_speed: the Fetch URDF's finger joint velocity limit (0.05 m/s); the Panda is given the
# same speed (not checked against the Franka hand's specification)
FETCH_GRIPPER = GripperSpec("fetch", max_opening=0.10, finger_length=0.077, finger_thickness=0.014, finger_height=0.027,
                            finger_offset=0.0, palm_depth=0.04, palm_width=0.13, palm_height=0.06, finger_force=60.0)


PANDA_GRIPPER = GripperSpec("panda", max_opening=0.08, finger_length=0.054, finger_thickness=0.018, finger_height=0.02,
                            finger_offset=0.015, palm_depth=0.05, palm_width=0.2, palm_height=0.06, finger_force=70.0)


GRIPPERS = {g.name: g for g in (FETCH_GRIPPER, PANDA_GRIPPER)}


def get_gripper(name: str) -> GripperSpec:
    try:
        return GRIPPERS[str(name).lower()]
    except KeyError:
        raise UnknownRobotError(f"unknown gripper {name!r}; expected one of: {', '.join(GRIPPERS)}") from None


def points_in_gripper(points_ee: np.ndarray, gripper: GripperSpec, width: float, margin: float = 0.0) -> np.ndarray:
    """Boolean mask of points (..., M, 3) in the ee frame that lie inside a finger or the palm."""
    inside = np.zeros(points_ee.shape[:-1], bool)
    for centre, half in gripper.boxes(width):
        inside |= np.all(np.abs(points_ee - centre) <= half + margin, axis=-1)
    return inside


def gripper_below_table(G: np.ndarray, gripper: GripperSpec, table_z: float, tol: float = 0.001) -> np.ndarray:
    """Whether any corner of the gripper's boxes, opened fully, at ee poses G (B, 4, 4) reaches more
    than ``tol`` m below the plane z = ``table_z`` (same frame as G): the grasp would drive the hand
    into the table."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    corners = np.concatenate([centre + signs * half for centre, half in gripper.boxes(gripper.max_opening)])  # (24, 3) ee frame
    z = np.einsum("bj,kj->bk", G[:, 2, :3], corners) + G[:, 2, 3:4]
    return z.min(axis=1) < table_z - tol


def finger_reference(start: float, target: float, n: int, dt: float, speed: float) -> np.ndarray:
    """(n,) finger servo reference (m, joint position) over ``n`` steps of ``dt`` s: from ``start``
    towards ``target`` at ``speed`` m/s, then held at ``target`` (step k holds the value after k+1
    steps). With ``start == target`` a constant."""
    k = np.arange(1, n + 1) * dt * speed
    return np.where(target < start, np.maximum(start - k, target), np.minimum(start + k, target))
