"""Batched drop-and-settle check of scene candidates (native MuJoCo rollout threads by default).

One model holds the table and one instance of every catalogue object; for each candidate the
chosen objects are put at their sampled poses, ``DROP_HEIGHT`` above contact, and the others are
parked ``PARK_Z`` m up, far from everything and from each other: they fall freely during the
settle (1.2 m in 0.5 s) and cost no contacts. One model serves every candidate on both backends
(per-candidate model copies with weightless parked objects took 15 GB for one 4,096-candidate
chunk of the YCB scans). After ``SETTLE_S`` seconds (or once every placed object is well at rest: the early exit of
``SettleConfig``) a candidate passes when every
placed object moved at most ``max_shift`` m (from its resting pose), turned at most
``max_turn_deg``, is still on the table top, is at rest (linear speed below ``max_rest_speed``
m/s and angular below ``max_rest_spin`` rad/s at the end: an object still rocking or sliding
has not settled), and no two objects interpenetrate by more than ``max_penetration`` m.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..assets.objects import ObjectModel
from ..common.mjx_settings import SETTLE, MjxSettings
from ..common.poses import quat_angle_deg
from ..world.compose import PlacedObject, compose_world, resting_pose
from ..world.sim import full_physics_states, native_rollout_states, rollout, split_state
from ..world.table import TableSpec

DROP_HEIGHT = 0.001  # m: a 14 ms fall; the resting poses are exact to float rounding and margins are 0, so no object starts in contact


SETTLE_S = 0.5


PARK_Z = 10.0  # m: parked objects fall freely for 1.4 s before they could reach the floor


@dataclass(frozen=True)
class SettleConfig:
    max_shift: float = 0.01  # m
    max_turn_deg: float = 5.0
    max_penetration: float = 0.005  # m
    max_rest_speed: float = 0.02  # m/s at the end of the settle
    max_rest_spin: float = 0.3  # rad/s at the end of the settle
    seconds: float = SETTLE_S
    backend: str = "native"
    # MJX backend only: the MJX copy's solver caps and edge-contact rules (common.mjx_settings;
    # SETTLE: the model's own caps, MuJoCo's Newton 100 / 50, and the "segments" rule).
    mjx_settings: MjxSettings = SETTLE
    # Early exit (native backend): the rollout runs in blocks of ``check_every_s``; a candidate
    # whose placed objects are all below ``rest_fraction`` of the rest thresholds at two block
    # ends in a row (after at least ``min_seconds``) has settled and leaves the batch, and its
    # state then is its final one. 0 turns the early exit off (every candidate runs ``seconds``).
    # Measured (benchmarks/bench_scenes.py): candidates leave at 0.10 s, with the verdicts and
    # final poses of the full 0.5 s.
    check_every_s: float = 0.02
    min_seconds: float = 0.04
    rest_fraction: float = 0.5  # of max_rest_speed / max_rest_spin that counts as settled early


class SettleWorld:
    """The shared model of table + all objects, and the bookkeeping to load a candidate into it."""

    def __init__(self, models: list[ObjectModel], table: TableSpec, variant: str = "native", mjx_object_geometry: str = "parts"):
        """``mjx_object_geometry`` (MJX variant only, ``compose_world``'s): each object's convex
        parts, as native has them (the default), or one simplified hull (cheaper to compile, but
        not the shape the stable poses were computed on: of 64 stressed proxy candidates native
        MuJoCo passed 9 on the hulls, 47 turning more than 5 deg, against 52 on the parts,
        ``bench_mjx_settle_agreement.py``)."""
        self.models = models
        self.table = table
        parked = [PlacedObject(m, (3.0 + 0.5 * k, 3.0, PARK_Z, 0.0, 0.0, 0.0, 1.0)) for k, m in enumerate(models)]
        self.world = compose_world(None, parked, table, variant=variant, mjx_object_geometry=mjx_object_geometry)
        self.slices = self.world.object_qpos_slices()
        m = self.world.model
        dof = [int(m.jnt_dofadr[m.body_jntadr[m.body(n).id]]) for n in self.world.object_bodies]
        self.vel_slices = [slice(a, a + 6) for a in dof]  # free-joint velocity of each object
        self.qpos_parked = self.world.model.qpos0.copy()
        self.body_ids = np.array([self.world.model.body(n).id for n in self.world.object_bodies])

    def candidate_qpos(self, obj_idx, pose_idx, yaws, xy) -> tuple[np.ndarray, np.ndarray]:
        """qpos of one candidate (dropped) and the resting target poses (N, 7) of its objects."""
        q = self.qpos_parked.copy()
        targets = []
        for o, p, yaw, (x, y) in zip(obj_idx, pose_idx, yaws, xy):
            pose = np.array(resting_pose(self.models[o], int(p), float(x), float(y), float(yaw), self.table))
            targets.append(pose)
            s = self.slices[o]
            q[s] = np.r_[pose[:2], pose[2] + DROP_HEIGHT, pose[6], pose[3:6]]
        return q, np.array(targets)


def _settle_native(sw: SettleWorld, objects: np.ndarray, qpos: np.ndarray, nstep: int, cfg: SettleConfig, targets=None):
    """Native rollout in blocks with the early exit of ``SettleConfig``: (final qpos (B, nq),
    final qvel (B, nv), steps run per candidate (B,)). With ``targets`` (B, N, 7 resting poses),
    a candidate leaves early only while every object is within half of ``max_shift`` and
    ``max_turn_deg`` of its target: one near a limit runs the full time (a slow creep could still
    carry it over)."""
    m = sw.world.model
    B = len(qpos)
    state = full_physics_states(m, qpos)
    block = nstep if cfg.check_every_s <= 0 else max(1, int(round(cfg.check_every_s / m.opt.timestep)))
    min_steps = int(round(cfg.min_seconds / m.opt.timestep))
    dof = np.array([[sw.vel_slices[o].start for o in row] for row in objects])  # (B, N) first dof of each placed object
    adr = np.array([[sw.slices[o].start for o in row] for row in objects])  # (B, N) first qpos index
    steps = np.zeros(B, int)
    calm = np.zeros(B, int)  # consecutive block ends at rest
    active = np.arange(B)
    while active.size and steps[active[0]] < nstep:
        k = min(block, nstep - int(steps[active[0]]))
        states = native_rollout_states(m, state[active], np.zeros((len(active), k, m.nu)))
        state[active] = states[:, -1]
        steps[active] += k
        if cfg.check_every_s <= 0:
            continue
        _, v = split_state(m, state[active])
        d = dof[active]
        lin = np.stack([v[np.arange(len(active))[:, None], d + j] for j in range(3)], axis=-1)
        ang = np.stack([v[np.arange(len(active))[:, None], d + 3 + j] for j in range(3)], axis=-1)
        rest = (np.linalg.norm(lin, axis=-1).max(axis=1) < cfg.rest_fraction * cfg.max_rest_speed) & \
               (np.linalg.norm(ang, axis=-1).max(axis=1) < cfg.rest_fraction * cfg.max_rest_spin)
        if targets is not None:
            q, _ = split_state(m, state[active])
            rows = np.arange(len(active))[:, None]
            a = adr[active]
            pos = np.stack([q[rows, a + j] for j in range(3)], axis=-1)
            quat = np.stack([q[rows, a + 3 + j] for j in range(4)], axis=-1)  # w x y z
            tg = targets[active]
            shift = np.linalg.norm(pos - tg[..., :3], axis=-1).max(axis=1)
            turn = quat_angle_deg(quat, tg[..., [6, 3, 4, 5]]).max(axis=1)
            rest &= (shift < 0.5 * cfg.max_shift) & (turn < 0.5 * cfg.max_turn_deg)
        calm[active] = np.where(rest, calm[active] + 1, 0)
        done = ((calm[active] >= 2) & (steps[active] >= min_steps)) | ~np.all(np.isfinite(state[active]), axis=1)  # a blow-up leaves too
        active = active[~done]
    q_end, v_end = split_state(m, state)
    return q_end.copy(), v_end.copy(), steps


def settle_candidates(sw: SettleWorld, objects, poses, yaws, xy, cfg: SettleConfig = SettleConfig()):
    """(passed (B,), final object poses (B, N, 7) as [x y z qx qy qz qw], reasons (B,) str)."""
    m = sw.world.model
    B, N = objects.shape
    qpos = np.empty((B, m.nq))
    targets = np.empty((B, N, 7))
    for b in range(B):
        qpos[b], targets[b] = sw.candidate_qpos(objects[b], poses[b], yaws[b], xy[b])
    nstep = int(round(cfg.seconds / m.opt.timestep))
    if cfg.backend == "native":
        q_end, v_end, _ = _settle_native(sw, objects, qpos, nstep, cfg, targets)
    else:
        q_end, v_end = rollout(sw.world, qpos, np.zeros((B, m.nv)), np.zeros((B, m.nu)), nstep, backend=cfg.backend, mjx_settings=cfg.mjx_settings)
    final = np.empty((B, N, 7))
    passed = np.ones(B, bool)
    reasons = np.array(["ok"] * B, dtype=object)
    data = mujoco.MjData(m)
    top = sw.table
    for b in range(B):
        for i, o in enumerate(objects[b]):
            s = sw.slices[o]
            qo = q_end[b, s]
            final[b, i] = np.r_[qo[:3], qo[4:7], qo[3]]
        shift = np.linalg.norm(final[b, :, :3] - targets[b, :, :3], axis=1)
        turn = quat_angle_deg(final[b][:, [6, 3, 4, 5]], targets[b][:, [6, 3, 4, 5]])
        on_table = top.contains_xy(final[b, :, :2]) & (final[b, :, 2] > top.top_z)
        vel = np.array([v_end[b, sw.vel_slices[o]] for o in objects[b]])  # (N, 6): linear then angular
        speed, spin = np.linalg.norm(vel[:, :3], axis=1).max(), np.linalg.norm(vel[:, 3:], axis=1).max()
        if not (np.all(np.isfinite(final[b])) and np.all(np.isfinite(v_end[b]))):
            passed[b], reasons[b] = False, "blew up (non-finite state)"
        elif not np.all(on_table):
            passed[b], reasons[b] = False, "fell off the table"
        elif np.any(shift > cfg.max_shift):
            passed[b], reasons[b] = False, f"moved {shift.max() * 100:.1f} cm"
        elif np.any(turn > cfg.max_turn_deg):
            passed[b], reasons[b] = False, f"turned {turn.max():.1f} deg"
        elif speed > cfg.max_rest_speed or spin > cfg.max_rest_spin:
            passed[b], reasons[b] = False, f"not at rest ({speed * 100:.1f} cm/s, {spin:.2f} rad/s)"
        else:
            data.qpos[:] = q_end[b]
            mujoco.mj_forward(m, data)
            n = data.ncon
            b1, b2 = m.geom_bodyid[data.contact.geom1[:n]], m.geom_bodyid[data.contact.geom2[:n]]
            placed = sw.body_ids[objects[b]]
            between = np.isin(b1, placed) & np.isin(b2, placed) & (b1 != b2)
            depth = -data.contact.dist[:n][between]
            if depth.size and depth.max() > cfg.max_penetration:
                passed[b], reasons[b] = False, f"objects interpenetrate by {depth.max() * 1000:.1f} mm"
    return passed, final, reasons
