"""sr_mjx: batched, GPU-free simulation evaluator for SceneReplica-style tabletop benchmarks."""

__version__ = "0.1.0"

from .common.errors import SrMjxError  # noqa: E402

__all__ = ["SrMjxError", "__version__"]
