"""Stage 2, reachability: pure-JAX kinematics and damped-least-squares IK, a capsule model of the
arm, and the ``ReachMap`` of the table top (batched IK + collision over a grid of cells, heights
and yaws). Reads a robot and a table; writes ``<stem>.npz`` + ``<stem>.json`` (and a PNG)."""
