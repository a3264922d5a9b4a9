"""Stage 5b, the benchmark: SceneReplica's pick-and-place protocol over a scene set in physics
(perceive, choose grasps, plan, execute, judge), the failure taxonomy of the supplement's Table 1,
results streamed per pick and the report tables. Reads scene sets, grasp sets and perception;
writes a run directory (``run.json``, ``picks.jsonl``, reports)."""
