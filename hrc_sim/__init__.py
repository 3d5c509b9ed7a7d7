"""hrc_sim: a physics-grounded benchmark for proactive human-robot collaboration."""

from hrc_sim.util.gl import choose_backend as _choose_gl_backend

_choose_gl_backend()  # before any hrc_sim module imports mujoco: EGL by default, else OSMesa

__version__ = "0.1.0"
