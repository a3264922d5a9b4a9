"""MJX settings per workload, chosen by measurement: the constraint solver's caps, applied to a
copy of the model that goes to ``mjx.put_model`` (the native model keeps its own settings), and
the separating-axis test's edge-contact rules (``common.mjx_sat_matmul``), which the workload's
compiled step is traced with.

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
caps. These figures predate ``common.mjx_clamped_actuators`` (MJX's implicit integrator damped
the force-clamped finger servos where native MuJoCo does not); re-run after it (2026-12-18,
protocol 8's 1,180-step trials, ``results/mjx_settings_clamped_fix.json``) Newton 10 / 10 gave
3,784 env-steps/s and 94.5 %, the defaults 1,415 and 92.2 %, float64 93.8 %: the caps and the
precision are still not the gap.
MJX stays the non-default backend on the CPU.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco


@dataclass(frozen=True)
class MjxSettings:
    """MJX settings of one workload: the constraint solver's caps (None: the model's own) and the
    edge-contact rules of ``common.mjx_sat_matmul.RULES`` its step is traced with."""

    iterations: int | None = None
    ls_iterations: int | None = None
    edge_rules: str = "matmul"

    def __post_init__(self):
        from .mjx_sat_matmul import check_rules

        check_rules(self.edge_rules)

    def apply(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of ``model`` with these caps (``model`` is not changed)."""
        out = copy.copy(model)
        if self.iterations is not None:
            out.opt.iterations = int(self.iterations)
        if self.ls_iterations is not None:
            out.opt.ls_iterations = int(self.ls_iterations)
        return out


GRASP_TRIALS = MjxSettings(iterations=10, ls_iterations=10, edge_rules="native_faces")
"""The grasp trials' (``grasps.trials.run_mjx``): Newton 10 / 10 (above) and the ``native_faces``
edge rule: the contact normal and face patch native MuJoCo's multi-contact chooses (the second
geom's face where two faces at the axis of least penetration meet within ~5 deg; a pad flat on a
face gets the face's patch, as with ``faces``). At identical native states of the trials the
deepest contact's normal is native's within 0.5 deg for 99-100 % of the sugar-box proxy's pad and
table pairs (``faces``: 79-95 %) and 87-100 % of the pudding-box scan's (44-87 %). With each
manifold point once, 446 trials of the 11 scans of at most 8 parts agreed with native on 98.2 %
(``faces`` 96.9 %, MJX's own decisions 96.6 %, neither 95.1 %), the 16 proxies' 617 on 98.1 %
(``faces`` 96.9 %), the settings study's 128 sugar-box proxy trials on 93.0 % (``faces`` 94.5 %);
the step runs at ``faces``' speed
(``benchmarks/results/mjx_agreement_ycb_protocol8_{native_faces,manifold_faces,manifold}.json``,
``mjx_settings_{native_faces,faces_same_hour}.json``; README, "MJX's contact normal, as native
MuJoCo chooses it")."""


EXECUTION = MjxSettings(iterations=100, ls_iterations=50)
"""The whole-robot execution's caps (``bench.execution``, backend ``"mjx"``): MuJoCo's defaults.
Measured on one scene's 5 picks up to the end of the lift (``benchmarks/bench_mjx_execution.py
--until lift``, results/mjx_execution_until_lift*.json): against native MuJoCo on the same MJX
twin, Newton 10 / 10 gave the same verdict on 3 of 5 (it dropped a pudding box and a potted-meat
can the native twin lifts) at 41 env-steps/s, the defaults on 4 of 5 at 24 env-steps/s."""


SETTLE = MjxSettings(edge_rules="segments")
"""The scene settle's (``scenes.settle``, backend ``"mjx"``): the model's own caps (MuJoCo's Newton
100 / 50; Newton 10 / 10 gave the same agreement in the same time, 4 / 4 less) and the
``segments`` edge rule, which settled as native MuJoCo does on as many or more stressed
candidates (single-part set 64 of 64 against 63; cylinders 62 of 64 both) and to closer final
poses (median 0.003 against 0.054 mm; 0.017 against 0.069 mm) than MJX's own decisions (README, "The separating-axis test's edge stage as matrix
products"; ``benchmarks/bench_mjx_settle_agreement.py``). Those runs predate
``common.mjx_manifold_points``; with it the single-part set settled as native on 63 of 64 (one
soup can turned 5.6 deg against the 5 deg limit), final positions median 0.003 mm, p95 0.33 mm
(``results/mjx_settle_agreement_proxy_parts_manifold_segments.json``; the cylinders not re-run). The execution keeps MJX's decisions
(``matmul``); the grasp trials take ``faces``."""
