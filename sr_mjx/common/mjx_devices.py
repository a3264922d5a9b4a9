"""An MJX batch spread over JAX's local devices: its rows split between them.

A batched MJX step is one ``jit(vmap(step))``. On a machine with several devices of JAX's
default backend (several GPUs, or a CPU whose process started with
``XLA_FLAGS=--xla_force_host_platform_device_count=N``: one device per core) ``sharded_jit``
wraps the vmapped function in ``shard_map``, so each device steps its own rows with its own
solver loop and no collective. (A ``jit`` with the batch axis sharded instead makes XLA
all-reduce the solver's stopping test in every iteration of its loop; on this CPU that run died
in XLA's all-reduce rendezvous, README "MJX on this CPU".) The rows are independent, so the split
changes a row's result only by float32 rounding (XLA vectorises a smaller batch differently),
which contact can amplify: settled candidates differed from one device's by up to 0.11 mm on 2
devices and 1.2 mm on 4 (``benchmarks/study_mjx_devices.py``).

``SR_MJX_MJX_DEVICES`` caps how many devices are used (default: all local ones; ``1`` keeps one
device). The batch size must be a multiple of the device count (``world.sim.mjx_padded_batch``
pads to one). ``request_cpu_devices`` asks XLA for one host device per core; the ``sr-mjx``
command does so when its physics backend is MJX (``cli.entry``; measured in
``benchmarks/study_mjx_devices.py``).
"""
from __future__ import annotations

import os
from functools import lru_cache

from .errors import SrMjxError

ENV = "SR_MJX_MJX_DEVICES"
AXIS = "rows"
HOST_DEVICES_FLAG = "--xla_force_host_platform_device_count"


def device_count() -> int:
    """How many local devices an MJX batch is split over (module docstring)."""
    import jax

    local = jax.local_device_count()
    value = os.environ.get(ENV, "").strip()
    if not value:
        return local
    try:
        n = int(value)
    except ValueError:
        raise SrMjxError(f"{ENV}={value!r} is not a whole number of devices") from None
    if not 1 <= n <= local:
        hint = (f"; start the process with XLA_FLAGS={HOST_DEVICES_FLAG}={max(n, 2)} for more host devices"
                if jax.default_backend() == "cpu" else "")
        raise SrMjxError(f"{ENV}={n}, but JAX has {local} local {jax.default_backend()} device(s){hint}")
    return n


def rows_for_devices(n_rows: int, n_devices: int) -> int:
    """The smallest batch of at least ``n_rows`` rows that splits evenly over ``n_devices``."""
    return -(-n_rows // n_devices) * n_devices


@lru_cache(maxsize=8)
def _mesh(n_devices: int):
    import jax
    import numpy as np
    from jax.sharding import Mesh

    return Mesh(np.array(jax.local_devices()[:n_devices]), (AXIS,))


def sharded_jit(fn, n_devices: int, n_whole: int, n_rows: int):
    """``jax.jit(fn)`` where ``fn(*whole, *rows)`` takes ``n_whole`` arguments every device needs
    whole (the ``mjx.Model``) and then ``n_rows`` batched ones split by their leading axis, and
    returns batched results; with more than one device, each runs ``fn`` on its own rows."""
    import jax

    if n_devices == 1:
        return jax.jit(fn)
    from jax import shard_map
    from jax.sharding import PartitionSpec as P

    specs = (P(),) * n_whole + (P(AXIS),) * n_rows
    return jax.jit(shard_map(fn, mesh=_mesh(n_devices), in_specs=specs, out_specs=P(AXIS), check_vma=False))


def put_rows(tree, n_devices: int):
    """A batched pytree on the devices, split by its leading axis (unchanged for one device).
    Empty leaves (an ``mjx.Data``'s fields of size zero) go whole, as ``sharded_jit``'s step
    returns them, so the second step does not compile again."""
    if n_devices == 1:
        return tree
    import jax
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P

    rows, whole = NamedSharding(_mesh(n_devices), P(AXIS)), NamedSharding(_mesh(n_devices), P())
    return jax.device_put(tree, jax.tree_util.tree_map(lambda x: whole if x.size == 0 else rows, tree))


def put_whole(tree, n_devices: int):
    """A pytree copied whole to each device (unchanged for one device)."""
    if n_devices == 1:
        return tree
    import jax
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P

    return jax.device_put(tree, NamedSharding(_mesh(n_devices), P()))


def _jax_backends_started() -> bool:
    import sys

    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):  # another jax: cannot tell, so leave XLA alone
        return True


def request_cpu_devices(n: int | None = None) -> bool:
    """Ask XLA for ``n`` host devices (default: one per core this process may use), so that MJX
    batches on the CPU are split over its cores, by adding ``HOST_DEVICES_FLAG`` to ``XLA_FLAGS``.
    XLA reads its flags when JAX starts its backends, so this does nothing (and returns False) once
    they have started, when ``XLA_FLAGS`` already sets a count, or for one core; True when it set
    the flag."""
    flags = os.environ.get("XLA_FLAGS", "")
    if n is None:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if HOST_DEVICES_FLAG in flags or n <= 1 or _jax_backends_started():
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {HOST_DEVICES_FLAG}={int(n)}".strip()
    return True
