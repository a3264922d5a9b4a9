"""Stage 5a, perception for the benchmark: what a pipeline believes about the scene (estimated
object poses or partial point clouds) given the simulated truth and a camera, and the pose metrics
(ADD, ADD-S) that compare belief and truth. Reads world states and renders; writes nothing."""
