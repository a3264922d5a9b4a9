"""No offscreen OpenGL backend is a clear error naming what the machine needs."""
from __future__ import annotations

import pytest

from sr_mjx.common.errors import RenderBackendError
from sr_mjx.world.render import render

from .helpers import down_camera


def test_missing_gl_backend_is_a_clear_error(scene, monkeypatch):
    """When no OpenGL backend can be started, the error says what the machine needs."""
    import sr_mjx.world.gl as gl_module

    world, data, _ = scene
    monkeypatch.setattr(gl_module, "_GL_CLASS", None)
    monkeypatch.setattr(gl_module, "_backend_order", lambda: ["no_such_backend"])
    with pytest.raises(RenderBackendError, match="libosmesa6") as info:
        render(world, data, down_camera(width=33, height=21))
    assert "EGL" in str(info.value) and "no_such_backend" in str(info.value)
