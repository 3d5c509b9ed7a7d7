"""hrc_sim: a physics-grounded benchmark for proactive human-robot collaboration."""

from hrc_sim.util.numpy_dispatch import pin as _pin_numpy_dispatch

_pin_numpy_dispatch()  # before anything imports numpy: the same data set on every x86-64 CPU

from hrc_sim.util.gl import choose_backend as _choose_gl_backend  # noqa: E402

_choose_gl_backend()  # before any hrc_sim module imports mujoco: EGL by default, else OSMesa

__version__ = "0.1.0"
