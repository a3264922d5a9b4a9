import numpy as np
import pytest

from sr_mjx.assets.catalogue import object_ids
from sr_mjx.assets.objects import (
    MAX_HULL_VERTICES,
    find_ycb_mesh,
    load_mesh,
    load_object,
)
from sr_mjx.common.errors import MeshError, YcbRootError


@pytest.mark.parametrize("object_id", object_ids())
def test_proxy_loads_centred_with_bounded_hulls(object_id):
    """Every built-in proxy loads centred on its bounding box, with small convex parts and poses."""
    m = load_object(object_id, "proxy")
    assert m.source == "proxy"
    np.testing.assert_allclose(m.visual.bounds.mean(axis=0), 0.0, atol=1e-9)
    assert all(n <= MAX_HULL_VERTICES for n in m.hull_vertex_counts)
    assert len(m.stable_poses) >= 1
    assert np.isclose(m.stable_poses.probabilities.sum(), 1.0)


def test_ycb_object_loads_centred(ycb_root):
    """A real scan is centred (it is not as scanned) and keeps its measured size."""
    m = load_object("003_cracker_box", "ycb", ycb_root)
    assert m.source == "ycb" and m.mesh_path.endswith("google_16k/textured.obj")
    np.testing.assert_allclose(m.visual.bounds.mean(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(m.extents, [0.0718, 0.164, 0.2134], atol=1e-3)
    assert m.hull_vertex_counts[0] <= MAX_HULL_VERTICES


def test_proxy_matches_ycb_size(ycb_root):
    """Proxies are built in the scan's axes: their extents match the real object within 1.5 cm."""
    for oid in ("003_cracker_box", "005_tomato_soup_can", "025_mug"):
        real = load_object(oid, "ycb", ycb_root).extents
        proxy = load_object(oid, "proxy").extents
        np.testing.assert_allclose(proxy, real, atol=0.015)


def test_auto_source_uses_environment(monkeypatch, ycb_root):
    """With SR_MJX_YCB_ROOT set, the 'auto' source reads the real meshes."""
    monkeypatch.setenv("SR_MJX_YCB_ROOT", str(ycb_root))
    assert load_object("007_tuna_fish_can").source == "ycb"
    monkeypatch.delenv("SR_MJX_YCB_ROOT")
    assert load_object("007_tuna_fish_can").source == "proxy"


def test_missing_ycb_directory_is_named(tmp_path):
    """A YCB root that does not exist raises YcbRootError naming the path."""
    with pytest.raises(YcbRootError, match="does-not-exist"):
        load_object("003_cracker_box", "ycb", tmp_path / "does-not-exist")


def test_missing_object_in_ycb_directory(tmp_path):
    """A YCB root without the object's folder names the object and the layout looked for."""
    with pytest.raises(YcbRootError, match="004_sugar_box.*google_16k"):
        find_ycb_mesh("004_sugar_box", tmp_path)


def test_malformed_mesh_gives_mesh_error(tmp_path):
    """A mesh file with garbage or NaN vertices raises MeshError naming the file."""
    bad = tmp_path / "003_cracker_box" / "google_16k"
    bad.mkdir(parents=True)
    (bad / "textured.obj").write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MeshError, match="textured.obj"):
        load_object("003_cracker_box", "ycb", tmp_path)
    (bad / "textured.obj").write_text("this is not an obj file\n")
    with pytest.raises(MeshError, match="textured.obj"):
        load_mesh(bad / "textured.obj")


def test_a_scan_with_a_nan_vertex_normal_loads_without_a_warning(tmp_path):
    """The YCB tuna can's OBJ carries one "vn nan nan nan": the mesh loads with its geometry intact
    and without trimesh's NaN-cast warning (the file's normals are not used)."""
    import warnings

    import trimesh

    box = trimesh.creation.box([0.05, 0.05, 0.05])
    lines = [f"v {x} {y} {z}" for x, y, z in box.vertices] + ["vn nan nan nan"] + ["vn 0 0 1"] * 7
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in box.faces]
    path = tmp_path / "nan_normal.obj"
    path.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mesh = load_mesh(path)
    assert len(mesh.vertices) == 8 and np.isclose(mesh.volume, 0.05 ** 3)


def test_geometry_cache_is_reused(tmp_path, monkeypatch):
    """Collision parts and stable poses are written to the cache once and read back identically."""
    from sr_mjx.assets import objects

    monkeypatch.setenv("SR_MJX_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(objects, "BUILTIN_GEOMETRY_DIR", tmp_path / "no_shipped_entries")
    objects._load_cached.cache_clear()
    first = load_object("009_gelatin_box", "proxy")
    files = list((tmp_path / "geometry").glob("009_gelatin_box-proxy-*.npz"))
    assert len(files) == 1
    objects._load_cached.cache_clear()
    second = load_object("009_gelatin_box", "proxy")
    np.testing.assert_array_equal(first.stable_poses.transforms, second.stable_poses.transforms)
    objects._load_cached.cache_clear()


def test_shipped_geometry_wins_over_a_user_cache_entry_of_the_same_key(tmp_path, monkeypatch):
    """A proxy's shipped geometry is read even where the user's cache holds an entry under the
    same key (its stable poses an equivalent tie-break, say): the shipped grasp sets are scored
    in the shipped poses."""
    import shutil

    from sr_mjx.assets import objects

    monkeypatch.setenv("SR_MJX_CACHE_DIR", str(tmp_path))
    objects._load_cached.cache_clear()
    try:
        shipped = objects.load_object("009_gelatin_box", "proxy")
        name = objects.geometry_entry_name("009_gelatin_box", "proxy", objects.PROXY_DIR / "009_gelatin_box.obj")
        user = tmp_path / "geometry" / name
        user.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(objects.BUILTIN_GEOMETRY_DIR / name, user)
        with np.load(user) as z:
            arrays = dict(z)
        arrays["pose_T"] = arrays["pose_T"].copy()
        arrays["pose_T"][:, :3, :3] = arrays["pose_T"][:, :3, :3] @ np.diag([-1.0, -1.0, 1.0])  # each pose turned 180 deg
        np.savez(user, **arrays)
        objects._load_cached.cache_clear()
        again = objects.load_object("009_gelatin_box", "proxy")
        np.testing.assert_array_equal(again.stable_poses.transforms, shipped.stable_poses.transforms)
    finally:
        objects._load_cached.cache_clear()


MAX_DEVIATION_MM = 6.0


@pytest.mark.parametrize("object_id", object_ids())
def test_proxy_collision_geometry_lies_on_its_mesh(object_id):
    """95 % of points on the proxies' collision parts lie within 6 mm of the mesh (they are it)."""
    m = load_object(object_id, "proxy")
    assert m.fidelity["p95_mm"] <= MAX_DEVIATION_MM, m.fidelity


@pytest.mark.parametrize("object_id", object_ids())
def test_ycb_collision_geometry_lies_on_the_scan(object_id, ycb_root):
    """95 % of points sampled on the collision parts' outer surface lie within 6 mm of the scan's
    surface (one-sided, measured independently here from the cached figure); before: 21 mm for
    the banana, 14 mm for the bowl, 11 mm for the mug."""
    from sr_mjx.assets.convex import surface_deviation

    m = load_object(object_id, "ycb", ycb_root)
    fresh = surface_deviation(m.visual, list(m.collision_parts), n_points=4000, seed=7)
    assert fresh["p95_mm"] <= MAX_DEVIATION_MM and m.fidelity["p95_mm"] <= MAX_DEVIATION_MM, (fresh, m.fidelity)


@pytest.mark.parametrize("object_id", ["024_bowl", "025_mug", "052_extra_large_clamp"])
def test_cavities_stay_open(object_id, ycb_root):
    """The bowl's and mug's insides, the mug's handle and the clamp's jaws are not filled by the
    collision parts (under 1 % of the points in those cavities covered; before: 15 %, 16 %, 4 %)."""
    from sr_mjx.assets.convex import closed_cavity_fraction

    m = load_object(object_id, "ycb", ycb_root)
    closed, probes = closed_cavity_fraction(m.visual, m.collision_parts)
    assert probes > 500 and closed < 0.01, (closed, probes)


def test_shipped_proxy_geometry_matches_the_current_proxies_and_parameters(tmp_path, monkeypatch):
    """Every proxy's derived geometry ships under the key of today's mesh and parameters (else
    a first run recomputes it: rerun scripts/make_builtin_caches.py): loading every proxy with an
    empty user cache computes nothing. (Not checked: that a recomputation would store the same
    stable-pose transforms; for the boxes it may store an equivalent one turned 180 deg about the
    vertical, which is why the shipped entry wins over the user cache, ``assets.objects``.)"""
    import sr_mjx.assets.objects as objects
    from sr_mjx.assets.catalogue import object_ids

    monkeypatch.setenv("SR_MJX_CACHE_DIR", str(tmp_path))  # an empty user cache
    objects._load_cached.cache_clear()
    try:
        for oid in object_ids():
            model = objects.load_object(oid, "proxy")
            assert len(model.stable_poses) >= 1
        assert not list((tmp_path / "geometry").glob("*.npz")), "a proxy's geometry was recomputed: its shipped entry is stale"
    finally:
        objects._load_cached.cache_clear()
