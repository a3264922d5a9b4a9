"""How composed worlds look in renders: a neutral background, a table that reads like a real
(light wood) table, a grey floor and even light from above. Appearance only: nothing here
touches collision, mass or contact, so physics is the same with or without it.

The robots' own models bring their scene dressing (the gymnasium-robotics Fetch carries a mint
green gradient skybox); ``apply_neutral_look`` replaces it.
"""
from __future__ import annotations

import mujoco
import numpy as np

BACKGROUND_TOP = (0.86, 0.86, 0.87)  # sky gradient, RGB 0..1: light neutral grey above ...


BACKGROUND_BOTTOM = (0.62, 0.62, 0.64)  # ... darker below the horizon


TABLE_TOP_RGBA = (0.74, 0.6, 0.44, 1.0)  # light oak


TABLE_LEG_RGBA = (0.42, 0.42, 0.44, 1.0)  # grey metal


FLOOR_RGBA = (0.5, 0.5, 0.52, 1.0)


def apply_neutral_look(spec: mujoco.MjSpec) -> None:
    """Replace any skybox by a neutral grey gradient and light the scene evenly: a soft
    headlight plus one directional light straight down onto the table."""
    for tex in list(spec.textures):
        if tex.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX:
            spec.delete(tex)
    sky = spec.add_texture()
    sky.name = "sr_mjx:background"
    sky.type = mujoco.mjtTexture.mjTEXTURE_SKYBOX
    sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
    sky.rgb1 = np.array(BACKGROUND_TOP)
    sky.rgb2 = np.array(BACKGROUND_BOTTOM)
    sky.width = 64
    sky.height = 384
    spec.visual.headlight.ambient = np.array([0.35, 0.35, 0.35])
    spec.visual.headlight.diffuse = np.array([0.45, 0.45, 0.45])
    spec.visual.headlight.specular = np.array([0.05, 0.05, 0.05])
    light = spec.worldbody.add_light()
    light.name = "sr_mjx:overhead"
    light.pos = np.array([0.8, 0.0, 3.0])
    light.dir = np.array([0.0, 0.0, -1.0])
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.diffuse = np.array([0.35, 0.35, 0.35])
    light.specular = np.array([0.05, 0.05, 0.05])
    light.castshadow = False
