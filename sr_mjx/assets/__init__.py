"""Stage 0, assets: what the simulation is made of.

Reads the YCB scans (a user's directory) or the built-in proxies (``assets/objects``), and the
Fetch and Panda MJCF shipped by ``gymnasium-robotics``. Gives ``ObjectModel`` (centred visual mesh,
convex collision parts, verified stable poses; cached on disk), ``RobotSpec`` and ``GripperSpec``,
capsule fits of the robot links and MjSpec building blocks (collision bits, object bodies).
Writes only the geometry cache (``$SR_MJX_CACHE_DIR/geometry``)."""
