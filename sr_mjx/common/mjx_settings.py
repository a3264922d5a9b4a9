"""MJX solver settings per workload, chosen by measurement, applied to a copy of the model that
goes to ``mjx.put_model`` (the native model keeps its own settings).

Under ``vmap`` MJX's constraint solver iterates until the slowest row of the batch converges, so
its iteration caps set the cost of a step: the solve is 79-89 % of a grasp-trial step on this CPU
(``benchmarks/study_mjx_settings.py``, ``benchmarks/results/mjx_settings.json``). Measured on the
real trial timeline (Fetch gripper, sugar-box proxy, 128 trials, batch 64, float32, 2-core CPU):

| setting | env-steps/s | outcome agreement with native |
|---|---|---|
| MuJoCo defaults (Newton, 100 iterations, 50 line-search) | 1,037 | 91.4 % |
| Newton 10 / 10 (``GRASP_TRIALS``) | 2,811 | 91.4 % (the same outcome as the defaults on every trial) |
| Newton 4 / 6 (an earlier probe's choice) | 3,579 | 53.1 %, 7 unstable |

Fewer iterations change outcomes; 10 / 10 changes none of the defaults' on those trials. The
issue's 95 % agreement is met by no setting (float64 93.0 %), so the gap to native is not the
caps; MJX stays the non-default backend on the CPU.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco


@dataclass(frozen=True)
class MjxSolverSettings:
    """Constraint-solver caps for one MJX workload."""

    iterations: int
    ls_iterations: int

    def apply(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of ``model`` with these caps (``model`` is not changed)."""
        out = copy.copy(model)
        out.opt.iterations = int(self.iterations)
        out.opt.ls_iterations = int(self.ls_iterations)
        return out


GRASP_TRIALS = MjxSolverSettings(iterations=10, ls_iterations=10)


EXECUTION = MjxSolverSettings(iterations=100, ls_iterations=50)
"""The whole-robot execution's caps (``bench.execution``, backend ``"mjx"``): MuJoCo's defaults.
Measured on one scene's 5 picks up to the end of the lift (``benchmarks/bench_mjx_execution.py
--until lift``, results/mjx_execution_until_lift*.json): against native MuJoCo on the same MJX
twin, Newton 10 / 10 gave the same verdict on 3 of 5 (it dropped a pudding box and a potted-meat
can the native twin lifts) at 41 env-steps/s, the defaults on 4 of 5 at 24 env-steps/s."""
