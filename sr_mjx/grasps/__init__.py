"""Stage 2, grasps: offline 6-DoF grasp sets per object and gripper (antipodal sampling, FPS),
SceneReplica's PCA top-down grasps and obstacle boxes, batched grasp trials in physics (native
and MJX), the scored grasp database and its pictures. Reads object models; writes grasp-set JSON
files (``assets/grasps`` for the built-in database) and PNGs."""
