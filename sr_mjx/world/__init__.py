"""Stage 1, worlds: table + robot + objects composed into one MuJoCo model (``native``: mesh robot,
for planning and rendering; ``mjx``: capsule robot and hull objects, MJX-ready), batched rollouts
behind one interface (native ``mujoco.rollout`` threads, MJX ``jit(vmap)``), cameras and offscreen
RGB / depth / segmentation renders. Reads assets; writes nothing but the images asked for."""
