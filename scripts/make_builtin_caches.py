#!/usr/bin/env python
"""Refresh the derived data that ships with the package so a first run on a new machine skips
recomputing it: the built-in proxies' collision parts and stable poses (``assets/geometry/``,
the geometry cache's entries) and the Fetch and Panda reach maps of the default table at 1 cm
(``assets/reach/``). Each file is named by the key of what it was computed from, so stale ones
are never read (they are recomputed) and ``tests/assets/test_objects.py`` /
``tests/scenes/test_job.py`` fail until this script is rerun.

    python scripts/make_builtin_caches.py
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["SR_MJX_CACHE_DIR"] = tmp  # compute from scratch, not from an older cache
        from sr_mjx.assets.catalogue import object_ids
        from sr_mjx.assets.objects import BUILTIN_GEOMETRY_DIR, PROXY_DIR, geometry_entry_name, load_object
        from sr_mjx.scenes.job import BUILTIN_REACH_DIR, load_or_compute_reach
        from sr_mjx.world.table import TableSpec

        # A proxy's shipped geometry is kept while its key (mesh and parameters) is current:
        # recomputing it may pick another of a symmetric proxy's equivalent stable poses (a
        # tie-break in the last bits of trimesh's probabilities), which would orphan the shipped
        # grasp sets scored in the shipped ones. Stale entries are removed and recomputed.
        current = {geometry_entry_name(oid, "proxy", PROXY_DIR / f"{oid}.obj") for oid in object_ids()}
        BUILTIN_GEOMETRY_DIR.mkdir(parents=True, exist_ok=True)
        for f in BUILTIN_GEOMETRY_DIR.glob("*.npz"):
            if f.name not in current:
                f.unlink()
        shutil.rmtree(BUILTIN_REACH_DIR, ignore_errors=True)
        BUILTIN_REACH_DIR.mkdir(parents=True)
        for oid in object_ids():
            load_object(oid, "proxy")  # computed into the temporary cache unless shipped
        for f in sorted((Path(tmp) / "geometry").glob("*-proxy-*.npz")):
            shutil.copy(f, BUILTIN_GEOMETRY_DIR / f.name)
        for robot in ("fetch", "panda"):
            load_or_compute_reach(Path(tmp) / "job", robot, TableSpec(), 0.01)
        for f in sorted((Path(tmp) / "reach").iterdir()):
            shutil.copy(f, BUILTIN_REACH_DIR / f.name)
        print(f"{len(list(BUILTIN_GEOMETRY_DIR.iterdir()))} geometry entries, {len(list(BUILTIN_REACH_DIR.iterdir()))} reach files")


if __name__ == "__main__":
    main()
