"""Lock-step stepping: a blocking robot program in a worker thread, handing back at every control
step, and the robot executor whose physics step is the closed-loop world's substep.

Exactly one thread touches MuJoCo at any time, so the results are deterministic.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import mujoco

from hrc_sim.assets.yumi import GRIPPER_MAX_SPEED
from hrc_sim.robot.executor import SPEED_ROWS, Executor


class Abort(BaseException):
    """Raised inside a robot program to end it (the world is rewound or closed)."""


class RobotThread:
    """A robot program in a worker thread, run in lock-step with the main thread."""

    def __init__(self, program: Callable[[], None]) -> None:
        self._go = threading.Semaphore(0)
        self._back = threading.Semaphore(0)
        self.done = False
        self.abort = False
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, args=(program,), daemon=True)
        self.thread.start()

    def _main(self, program: Callable[[], None]) -> None:
        self._go.acquire()
        try:
            if not self.abort:
                program()
        except Abort:
            pass
        except BaseException as exc:  # re-raised in the main thread by resume()
            self.error = exc
        finally:
            self.done = True
            self._back.release()

    def resume(self) -> None:
        """Main thread: let the program run until it hands back or ends."""
        self._go.release()
        self._back.acquire()
        if self.error is not None:
            err, self.error = self.error, None
            raise err

    def hand_back(self) -> None:
        """Worker thread: pause here until the main thread resumes us."""
        self._back.release()
        self._go.acquire()
        if self.abort:
            raise Abort

    def close(self) -> None:
        if not self.done:
            self.abort = True
            self._go.release()
            self._back.acquire()
        self.thread.join()


class SceneExecutor(Executor):
    """The robot executor whose physics step is the closed-loop world's substep."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData,
                 substep: Callable[[], None]) -> None:
        super().__init__(model, data)
        self._substep = substep
        self._grip_rate = GRIPPER_MAX_SPEED * self.dt
        self._grips = list(self.grip_act.items())

    def step(self, n: int = 1) -> None:
        """As :meth:`Executor.step`, with the person and the scanner in every substep."""
        rate, ctrl, targets = self._grip_rate, self.data.ctrl, self.grip_target
        substep, speeds, arm_qvel = self._substep, self._speeds, self._arm_qvel
        for _ in range(n):
            for s, a in self._grips:
                c, target = ctrl[a], targets[s]
                if c != target:
                    ctrl[a] = c + min(max(target - c, -rate), rate)
            substep()
            speeds[self._noted] = arm_qvel  # Executor._note_speed, inline
            self._noted += 1
            if self._noted == SPEED_ROWS:
                self._reduce_speeds()
