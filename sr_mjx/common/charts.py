"""matplotlib for the project's charts: the headless backend, and figures written atomically."""
from __future__ import annotations

import io
from pathlib import Path

from .files import atomic_write_bytes


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, fmt: str = "png", close: bool = True, **savefig) -> Path:
    """Write ``fig`` to ``path`` as ``fmt`` atomically (temporary file, fsync, rename); closes it
    unless ``close`` is False."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **savefig)
    if close:
        pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())
