"""Headless OpenGL for MuJoCo: EGL by default, OSMesa as the fallback, a clear error otherwise.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, so :func:`choose_backend` runs from
``hrc_sim/__init__.py`` before any of our modules imports mujoco. It never overrides a value the
user set. :func:`check_rendering` turns a context that cannot be created into one line.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}


class GLUnavailable(RuntimeError):
    """No headless OpenGL backend works on this machine."""


def choose_backend() -> str | None:
    """Set ``MUJOCO_GL`` to the first backend whose library is present (EGL, then OSMesa)."""
    if os.environ.get("MUJOCO_GL") or "mujoco" in sys.modules:
        return os.environ.get("MUJOCO_GL")
    for backend, lib in LIBRARIES.items():
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None


def check_rendering() -> str:
    """Create and free a tiny offscreen context; raise :class:`GLUnavailable` when none works.

    Also when ``import mujoco`` itself fails on its GL backend (it raises whatever its GL
    module's import raised).
    """
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    try:
        import mujoco
    except Exception as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise GLUnavailable(f"no headless OpenGL (MUJOCO_GL={backend}): mujoco cannot load it "
                            f"({type(exc).__name__}: {reason}); install Mesa's EGL (libegl1) or "
                            "OSMesa (libosmesa6), or set MUJOCO_GL") from None
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        with mujoco.Renderer(model, 8, 8):
            pass
    except Exception as exc:
        raise GLUnavailable(
            f"no headless OpenGL (MUJOCO_GL={backend}): {str(exc).splitlines()[0]}; "
            "install Mesa's EGL (libegl1) or OSMesa (libosmesa6), or set MUJOCO_GL") from None
    return backend
