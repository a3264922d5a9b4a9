"""The scans' textures: per-vertex texture coordinates in the object's centred frame, none for
proxies."""
from __future__ import annotations

import numpy as np

from sr_mjx.assets.objects import load_object
from sr_mjx.assets.textures import object_texture


def test_scan_texture_mesh_sits_in_the_objects_centred_frame(ycb_root):
    model = load_object("004_sugar_box", "ycb", ycb_root)
    tex = object_texture(model)
    assert tex is not None and tex.image_path.is_file()
    assert tex.texcoords.shape == (len(tex.vertices), 2)
    assert np.all((tex.texcoords >= -1e-6) & (tex.texcoords <= 1 + 1e-6))
    used = tex.vertices[np.unique(tex.faces)]
    np.testing.assert_allclose(used.min(axis=0), model.visual.bounds[0], atol=1e-9)
    np.testing.assert_allclose(used.max(axis=0), model.visual.bounds[1], atol=1e-9)


def test_proxies_have_no_texture():
    assert object_texture(load_object("004_sugar_box", "proxy")) is None
