"""MJX forward kinematics and Jacobians of the end effector, as a ``kinematics`` backend for
``kinematics.solve_ik`` / ``manipulability`` (the reach map's ``backend="mjx"``).

MJX runs on the robot model alone (``assets.robots.robot_model``): qpos is the model's default
(``default_qpos``: fixed joints such as Fetch's torso and head at their values, gripper open) with
the arm joints set from ``q`` (n,) in radians. ``mjx.kinematics`` gives the ``sr_mjx:ee`` site's
world position (m) and rotation matrix (columns: x = approach, y = closing direction), the same
frames as the pure-JAX chain; ``mjx.com_pos`` + ``mjx.jac`` give the site's 6 x n geometric
Jacobian on the arm joints' dofs (linear rows first, world frame). Pure JAX, jit/vmap-able;
``tests/reach/test_mjx_kinematics.py`` checks both against the chain.
"""
from __future__ import annotations

import jax.numpy as jnp
import mujoco
import numpy as np

from ..assets.robots import EE_SITE, RobotSpec, default_qpos, robot_model
from ..common.mjx import mjx


class MjxKinematics:
    """FK / Jacobian of ``robot``'s end-effector site by MJX (``fk(q)``, ``fk_jac(q)``)."""

    def __init__(self, robot: RobotSpec, model: mujoco.MjModel | None = None):
        model = model if model is not None else robot_model(robot.name)
        self.mx = mjx.put_model(model)
        self.d0 = mjx.make_data(self.mx)
        self.qpos0 = jnp.asarray(default_qpos(robot, model), jnp.float32)
        self.qadr = np.array([model.jnt_qposadr[model.joint(j).id] for j in robot.arm_joints])
        self.dadr = np.array([model.jnt_dofadr[model.joint(j).id] for j in robot.arm_joints])
        self.site = int(model.site(EE_SITE).id)
        self.body = int(model.site_bodyid[self.site])

    def _kinematics(self, q):
        d = self.d0.replace(qpos=self.qpos0.at[self.qadr].set(jnp.asarray(q, self.qpos0.dtype)))
        return mjx.kinematics(self.mx, d)

    def fk(self, q):
        """(ee_pos (3,), ee_rot (3, 3)) of the site at arm joints ``q``."""
        d = self._kinematics(q)
        return d.site_xpos[self.site], d.site_xmat[self.site].reshape(3, 3)

    def fk_jac(self, q):
        """(ee_pos, ee_rot, J (6, n)): the site pose and its geometric Jacobian on the arm joints."""
        d = mjx.com_pos(self.mx, self._kinematics(q))
        pos = d.site_xpos[self.site]
        jacp, jacr = mjx.jac(self.mx, d, pos, self.body)  # (nv, 3) each
        J = jnp.concatenate([jacp[self.dadr].T, jacr[self.dadr].T], axis=0)
        return pos, d.site_xmat[self.site].reshape(3, 3), J
