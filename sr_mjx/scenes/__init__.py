"""Stage 4, scenes: the scene-generation job. Footprints and the batched JAX candidate sampler,
settle in physics, the OMPL filter, the 20-scene selection by stable-pose entropy, the
SceneReplica-20 replica, scene files and reference images. Reads assets, the reach map, the grasp
database and the planner; writes one job directory (``job.json``, ``progress.jsonl``,
``survivors.jsonl``, ``planned.jsonl``, ``scenes_selected.json``, ``images/``)."""
