"""Operator control of a running mission: cancel, pause/resume, immediate stop.

The runner hands one of these to each mission's ``run``. The navigator's own
``navcore.navigator.MissionControl`` has the same four verbs; this one is what
the scripted source (and any source without its own) checks between steps.
"""

from __future__ import annotations

import threading


class Control:
    def __init__(self) -> None:
        self._cancel = threading.Event()
        self._stop = threading.Event()
        self._running = threading.Event()  # set = not paused
        self._running.set()

    def cancel(self) -> None:
        self._cancel.set()
        self._running.set()  # a paused mission must wake up to see the cancel

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def stop_now(self) -> None:
        """Emergency stop: the robot halts at once and the mission ends."""
        self._stop.set()
        self._running.set()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel.is_set()

    @property
    def stop_requested(self) -> bool:
        return self._stop.is_set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def wait_if_paused(self, timeout: float | None = None) -> bool:
        """Block while paused; True when the mission may go on."""
        return self._running.wait(timeout)

    # the navigator's MissionControl spells these so; both work everywhere
    canceled = cancel_requested
    stopped = stop_requested

    def wait_while_paused(self, poll_s: float = 0.1) -> None:
        while not self._running.wait(poll_s):
            pass


def make_control() -> Control:
    """The navigator's MissionControl when installed (it checks its own type), else ours."""
    try:
        from navcore.navigator import MissionControl
    except ImportError:
        return Control()
    return MissionControl()  # type: ignore[return-value]


def is_canceled(control: object) -> bool:
    return bool(getattr(control, "canceled", False) or getattr(control, "cancel_requested", False))


def is_stopped(control: object) -> bool:
    return bool(getattr(control, "stopped", False) or getattr(control, "stop_requested", False))


def wait_while_paused(control: object) -> None:
    fn = getattr(control, "wait_while_paused", None) or control.wait_if_paused
    fn()
