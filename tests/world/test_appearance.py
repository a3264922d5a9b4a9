"""Render appearance: the robot model's own skybox is replaced by a neutral grey one."""
from __future__ import annotations

import mujoco
import numpy as np

from sr_mjx.assets.robots import FETCH
from sr_mjx.world.appearance import BACKGROUND_BOTTOM, BACKGROUND_TOP
from sr_mjx.world.compose import compose_world


def test_fetch_world_has_one_neutral_grey_skybox(table):
    spec = compose_world(FETCH, [], table).spec
    skies = [t for t in spec.textures if t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX]
    assert len(skies) == 1  # gymnasium-robotics' mint-green gradient is gone
    for colour in (skies[0].rgb1, skies[0].rgb2):
        assert np.ptp(colour) < 0.03  # grey: no hue
    np.testing.assert_allclose(skies[0].rgb1, BACKGROUND_TOP)
    np.testing.assert_allclose(skies[0].rgb2, BACKGROUND_BOTTOM)
