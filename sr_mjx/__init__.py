"""sr_mjx: batched, GPU-free simulation evaluator for SceneReplica-style tabletop benchmarks."""
import os as _os

# mujoco.mjx probes for the optional Warp backend at import and logs when it is absent.
_os.environ.setdefault("MUJOCO_MJX_NO_WARP_WARNING", "1")

__version__ = "0.1.0"

from .errors import SrMjxError  # noqa: E402

__all__ = ["SrMjxError", "__version__"]
