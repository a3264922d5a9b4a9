"""On-disk caches: derived geometry (hulls, decompositions, stable poses) and JAX compilations.

The cache root is ``$SR_MJX_CACHE_DIR`` or ``~/.cache/sr_mjx``. Entries are keyed by a hash of
their inputs (mesh bytes + parameters + a format version), so a changed mesh or parameter never
reads a stale entry.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

CACHE_FORMAT = 1


def cache_root() -> Path:
    """Directory for every sr_mjx cache (created on demand)."""
    root = Path(os.environ.get("SR_MJX_CACHE_DIR", Path.home() / ".cache" / "sr_mjx"))
    root.mkdir(parents=True, exist_ok=True)
    return root


def cache_key(*parts: bytes | str) -> str:
    """A short stable hash of the given parts (bytes or text)."""
    h = hashlib.sha256(str(CACHE_FORMAT).encode())
    for p in parts:
        h.update(p if isinstance(p, bytes) else p.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def geometry_cache_dir() -> Path:
    d = cache_root() / "geometry"
    d.mkdir(parents=True, exist_ok=True)
    return d


_JAX_CACHE_ENABLED = False


def enable_jax_compilation_cache() -> Path:
    """Turn on JAX's persistent compilation cache so a second process skips recompiling.

    Idempotent; returns the cache directory. Called by every module that jit-compiles.
    """
    global _JAX_CACHE_ENABLED
    d = cache_root() / "jax"
    if not _JAX_CACHE_ENABLED:
        import jax

        d.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(d))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        _JAX_CACHE_ENABLED = True
    return d
