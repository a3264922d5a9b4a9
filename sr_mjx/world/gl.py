"""Offscreen OpenGL for the renders: EGL or OSMesa, chosen once per process.

Machine requirements: headless OpenGL through EGL (``MUJOCO_GL=egl``; Mesa's
``libegl1``/``libegl-mesa0``/``libgl1-mesa-dri`` render on the CPU with llvmpipe, a GPU driver's
EGL on a GPU) or OSMesa (``MUJOCO_GL=osmesa``, Debian ``libosmesa6``). The backend is chosen here
(``$MUJOCO_GL`` if it names egl, osmesa or glfw, then egl, then osmesa), independently of the one
``mujoco.Renderer`` picked when ``mujoco`` was first imported (GLFW when ``MUJOCO_GL`` was unset,
which fails without a display). PyOpenGL binds one platform per process, so the first backend that
works is kept. Render calls are serialised by ``GL_LOCK``.
"""
from __future__ import annotations

import importlib
import os
import sys
import threading
import warnings

import mujoco

from ..common.errors import RenderBackendError

GL_LOCK = threading.RLock()


_GL_CLASS = None


GL_BACKEND: str | None = None  # "egl" or "osmesa" once a context was made


def _backend_order() -> list[str]:
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    order = [wanted] if wanted in ("egl", "osmesa", "glfw") else []
    return order + [b for b in ("egl", "osmesa") if b not in order]


def _try_backend(cls, model: mujoco.MjModel, width: int, height: int):
    """A GL context of ``cls`` made current and a MuJoCo render context in it, or an exception."""
    gl = cls(width, height)
    try:
        if not getattr(gl, "_context", True):  # e.g. GLFW without a display: no window, no context
            raise RuntimeError("no OpenGL context was created (no display?)")
        gl.make_current()
        ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
    except BaseException:
        try:
            gl.free()
        except Exception:  # noqa: BLE001
            pass
        raise
    return gl, ctx


_SHARED: dict[tuple[int, int], object] = {}  # one GL context per image size, reused by every model


def is_shared(gl) -> bool:
    """Whether ``gl`` is a process-wide shared context (freed at exit, not by its users)."""
    return any(gl is g for g in _SHARED.values())


def new_contexts(model: mujoco.MjModel, width: int, height: int):
    """(GL context, MjrContext) for ``model``. The GL context of an image size is made once and
    shared (only the MjrContext is per model: making the GL context cost ~0.17 s a render on
    llvmpipe); the first backend that works is kept for the process (PyOpenGL binds one platform
    per process)."""
    global _GL_CLASS, GL_BACKEND
    if _GL_CLASS is not None:
        gl = _SHARED.get((width, height))
        if gl is not None:
            gl.make_current()
            return gl, mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        try:
            gl, ctx = _try_backend(_GL_CLASS, model, width, height)
            _SHARED[(width, height)] = gl
            return gl, ctx
        except Exception as exc:  # noqa: BLE001
            raise RenderBackendError(f"MuJoCo could not create a {width}x{height} offscreen render context with {GL_BACKEND}: {exc}") from exc
    errors = []
    for name in _backend_order():
        saved = os.environ.get("PYOPENGL_PLATFORM")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cls = importlib.import_module(f"mujoco.{name}").GLContext
                out = _try_backend(cls, model, width, height)
        except Exception as exc:  # noqa: BLE001 - each backend fails in its own way
            errors.append(f"{name}: {type(exc).__name__}: {exc}".strip())
            if "OpenGL.platform" not in sys.modules:  # let the next backend choose PyOpenGL's platform
                if saved is None:
                    os.environ.pop("PYOPENGL_PLATFORM", None)
                else:
                    os.environ["PYOPENGL_PLATFORM"] = saved
            continue
        _GL_CLASS, GL_BACKEND = cls, name
        _SHARED[(width, height)] = out[0]
        return out
    raise RenderBackendError(
        "no offscreen OpenGL backend works on this machine; rendering needs EGL (Mesa: Debian packages libegl1 "
        "libegl-mesa0 libgl1-mesa-dri, or a GPU driver's EGL; MUJOCO_GL=egl) or OSMesa (Debian libosmesa6; "
        "MUJOCO_GL=osmesa). Tried " + "; ".join(errors))




def free_shared() -> None:
    """Free the shared GL contexts (at exit, after every MjrContext in them)."""
    while _SHARED:
        _, gl = _SHARED.popitem()
        try:
            gl.free()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass
