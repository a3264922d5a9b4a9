"""Stage 3, motion planning: OMPL over the arm's joints with native MuJoCo as the collision
checker, straight-line Cartesian moves, trajectory timing, SceneReplica's pick sequence
(standoff, approach, close, lift, drop-off, open, retreat) and a worker pool for many queries.
Reads a composed world (or a picklable description of one) and grasps; writes trajectories and
pick plans as JSON."""
