"""Load an IK method's compiled kernels off the control-loop thread before switching to it.

The first solve with a method loads its kernels: milliseconds from the kernel cache, one to
three seconds when they must be compiled. :func:`switch_when_loaded` does that first solve on a
background thread and only then calls the switch, so the control loop keeps solving with the
old method meanwhile and never waits for a compiler. A method already loaded in this process
switches at once. When several switches are asked for in a row, the last one wins.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from app.process.threads import StoppableThread
from core.ik import IKMethod, IKOptions, solve_ik
from core.robot import Robot
from core.targets import Target

_log = logging.getLogger(__name__)

_lock = threading.Lock()
_loaded: set[tuple[Robot, IKMethod, str]] = set()
"""(robot, method, target kind) whose kernels this process has loaded."""
_latest: dict[int, int] = {}
"""Per owner (``id``), the number of the latest switch asked for."""


def _mark_loaded(robot: Robot, method: IKMethod, kind: str) -> None:
    with _lock:
        _loaded.add((robot, method, kind))


def switch_when_loaded(
    *,
    owner: object,
    robot: Robot,
    method: IKMethod,
    target: Target,
    options: IKOptions,
    switch: Callable[[], None],
) -> None:
    """Call ``switch()`` once ``solve_ik(robot, target, method=method)`` has its kernels.

    Args:
        owner: Whose switch this is (e.g. the control loop); a later call with the same owner
            supersedes a pending one, whose ``switch`` is then never called.
        robot: The robot.
        method: The IK method to switch to.
        target: A target of the kind the loop solves (the loading solve's result is dropped).
        options: The loop's IK options (the loading solve uses the same code path).
        switch: Applies the switch; called on this thread when the kernels are already loaded,
            else on a background thread.
    """
    key = (robot, method, target.kind)
    with _lock:
        number = _latest.get(id(owner), 0) + 1
        _latest[id(owner)] = number
        ready = key in _loaded
    if ready:
        switch()
        return

    def load(stop: threading.Event) -> None:
        del stop  # a load cannot be cut short; it ends by itself
        try:
            solve_ik(robot, target, method=method, options=options)
            _mark_loaded(robot, method, target.kind)
        except Exception:  # the loop's own solve will report it
            _log.exception("loading the %s IK kernels failed", method)
        with _lock:
            current = _latest.get(id(owner)) == number
        if current:
            switch()

    StoppableThread(load, name=f"ik-kernels-{method}").start()


def is_loaded(robot: Robot, method: IKMethod, kind: str) -> bool:
    """Whether this process has loaded ``method``'s kernels for targets of ``kind``."""
    with _lock:
        return (robot, method, kind) in _loaded


PreloadProgress = Callable[[int, int, "IKMethod | None"], None]
"""``progress(done, total, loading)``: ``done`` of ``total`` methods are loaded, ``loading`` is
the one being loaded now (None once all are)."""


def preload_methods(
    *,
    robot: Robot,
    methods: tuple[IKMethod, ...],
    target: Target,
    options: IKOptions,
    progress: PreloadProgress | None = None,
    pause: float = 0.05,
) -> StoppableThread:
    """Load every method's kernels on a background thread, one after the other.

    Afterwards a switch to any of them is immediate (:func:`switch_when_loaded` finds it
    loaded). Between two methods the thread sleeps ``pause`` s, so the control loop gets the
    interpreter between the stretches of kernel loading.

    Args:
        robot: The robot.
        methods: The methods to load, in order (the current one first: it is usually loaded).
        target: A target of the kind the loop solves.
        options: The loop's IK options.
        progress: Called on the background thread before each method and once at the end.
        pause: Sleep between two methods (s).

    Returns:
        The started thread (stop it to skip the methods not loaded yet).
    """

    def load(stop: threading.Event) -> None:
        total = len(methods)
        for done, method in enumerate(methods):
            if stop.is_set():
                return
            if is_loaded(robot, method, target.kind):
                continue
            if progress is not None:
                progress(done, total, method)
            try:
                solve_ik(robot, target, method=method, options=options)
                _mark_loaded(robot, method, target.kind)
            except Exception:  # the loop's own solve will report it
                _log.exception("preloading the %s IK kernels failed", method)
            stop.wait(pause)
        if progress is not None:
            progress(total, total, None)

    thread = StoppableThread(load, name="ik-kernels-preload")
    thread.start()
    return thread
