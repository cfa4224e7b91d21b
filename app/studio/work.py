"""The studio's work as one document: gathered from the panels, kept in a file, restored.

:class:`StudioWorkKeeper` reads what the user made in the panels (the chosen scene, the grow
goal and plan, the LED text, strokes, plan and trail, the curve's waypoints and growth) into a
:class:`~app.schemas.studio_work.StudioWork`, and puts such a document back. A thread watches
the panels and saves the document a moment after they change (at most every few seconds while
they keep changing, e.g. a trail being drawn). Restoring never moves the arm; a kept plan is
checked against the scene as it is now before it can be played, and one that collides stays
shown but not playable.
"""

from __future__ import annotations

import dataclasses
import datetime
import logging
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.grow.plan import GrowPlan, plan_from_result
from app.grow.service import scene_collider
from app.live.collision_guard import PENETRATION_TOLERANCE, CollisionGuard, obstacle_label
from app.paths.exports import plan_from_dict, plan_to_dict
from app.paths.text_strokes import TEXT_FONTS
from app.process.threads import PeriodicThread
from app.scenes.scene import scene_names
from app.schemas.studio_work import (
    CurveWork,
    GrowPlanWork,
    GrowWork,
    LedWork,
    StudioWork,
    parse_work,
    revived,
)
from app.studio.panels.centreline import CentrelinePanel
from app.studio.panels.grow import GrowPanel
from app.studio.panels.paths import PathsPanel
from app.studio.scene_obstacles import SceneObstacles
from app.studio.work_store import WorkStore
from core.errors import InvalidInput
from core.paths import LedPathPlan
from core.robot import Robot

_log = logging.getLogger(__name__)

WATCH_PERIOD = 0.25
"""How often the panels are looked at for changes (s)."""
SAVE_QUIET = 1.0
"""A change is saved once the panels have not changed for this long (s)..."""
SAVE_AT_MOST = 5.0
"""...or this long after the first unsaved change, whichever comes first (s)."""


@dataclasses.dataclass(frozen=True, eq=False)
class _Checked:
    """A document whose plans were rebuilt and checked against this robot."""

    work: StudioWork
    scene: str | None
    led_plan: LedPathPlan | None
    grow_plan: GrowPlan | None
    curve_plan: GrowPlan | None
    notes: tuple[str, ...]


def _grow_plan(kept: GrowPlanWork | None, *, field: str, n_modules: int) -> GrowPlan | None:
    if kept is None:
        return None
    try:
        plan = plan_from_result(
            revived(kept.result), scene=kept.scene, method=kept.method, status=kept.status
        )
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InvalidInput(f"{field}.result", f"not a planner's answer ({exc!r})") from None
    if plan.tendons.ndim != 3 or plan.tendons.shape[1:] != (n_modules, 3) or not plan.steps:
        raise InvalidInput(
            f"{field}.result",
            f"tendons of shape {plan.tendons.shape}; this robot takes (K, {n_modules}, 3)",
        )
    if plan.backbones.ndim != 3 or len(plan.backbones) != plan.steps:
        raise InvalidInput(f"{field}.result", "expected a backbone per step")
    return plan


def _polylines(lines: list[list[list[float]]]) -> list[NDArray[np.float64]]:
    return [np.asarray(line, dtype=float).reshape(-1, 3) for line in lines]


class StudioWorkKeeper:
    """Gathers, keeps and restores the studio's work.

    Args:
        robot: The robot the plans are for.
        obstacles: The scene shown.
        grow: The "Grow to shape" panel.
        paths: The "LED paths" panel.
        curve: The "Grow along a curve" panel.
        guard: The collision guard (checks a kept plan's arm against the scene shown).
        store: The file the work is kept in, or None (nothing is kept across restarts).
    """

    def __init__(
        self,
        *,
        robot: Robot,
        obstacles: SceneObstacles,
        grow: GrowPanel,
        paths: PathsPanel,
        curve: CentrelinePanel,
        guard: CollisionGuard,
        store: WorkStore | None,
    ) -> None:
        self.robot = robot
        self.obstacles = obstacles
        self.grow = grow
        self.paths = paths
        self.curve = curve
        self.guard = guard
        self.store = store
        self.notice = ""
        """What the last restore, load or save had to say ("" if all went as kept)."""
        self._notice_listeners: list[Callable[[str], None]] = []
        self._lock = threading.RLock()
        self._seen: tuple[tuple[Any, ...], tuple[object, ...]] | None = None
        self._changed_at: float | None = None  # first unsaved change
        self._last_change = 0.0
        self._watcher = PeriodicThread(
            self._watch,
            period=WATCH_PERIOD,
            name="studio-work",
            skip=(Exception,),
            on_error=lambda exc: _log.error("keeping the studio work failed", exc_info=exc),
        )

    def add_notice_listener(self, listener: Callable[[str], None]) -> None:
        """Call ``listener(notice)`` whenever :attr:`notice` changes."""
        self._notice_listeners.append(listener)

    def _say(self, notice: str) -> None:
        self.notice = notice
        for listener in self._notice_listeners:
            listener(notice)

    # The document.
    def capture(self) -> StudioWork:
        """The work shown now."""
        with self._lock:
            grow, paths, curve = self.grow, self.paths, self.curve
            scene = self.obstacles.scene
            led_plan = paths.plan_result
            goal = None if grow.goal.disabled else (np.asarray(grow.goal.value) * 1e-3).tolist()
            return StudioWork(
                saved_at=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                n_modules=self.robot.n_modules,
                scene=None if scene is None else scene.name,
                grow=GrowWork(
                    method=grow.method_dropdown.value,  # pyright: ignore[reportArgumentType]
                    goal=goal,
                    plan=self._plan_work(grow.plan),
                ),
                led=LedWork(
                    text=paths.text.value,
                    font=paths.font.value,
                    text_height_mm=paths.height.value,
                    tip_speed_mm_s=paths.tip_speed.value,
                    source=paths.source,
                    strokes=[s.tolist() for s in paths.strokes],
                    plan=None if led_plan is None else plan_to_dict(led_plan),
                    trail=[line.tolist() for line in paths.trail.lines()],
                ),
                curve=CurveWork(
                    waypoints=[p.tolist() for p in curve.waypoints],
                    base_stage=curve.base_stage,
                    height_mm=float(curve.height.value),
                    method=curve.method_dropdown.value,  # pyright: ignore[reportArgumentType]
                    bounds=curve.bounds_dropdown.value,  # pyright: ignore[reportArgumentType]
                    fitted=curve.fit_result is not None,
                    plan=self._plan_work(curve.plan),
                ),
            )

    @staticmethod
    def _plan_work(plan: GrowPlan | None) -> GrowPlanWork | None:
        if plan is None or not plan.result:
            return None
        return GrowPlanWork(
            scene=plan.scene,
            method=plan.method,
            status=plan.status,  # pyright: ignore[reportArgumentType]
            result=dict(plan.result),
        )

    def load(self, data: bytes | str | Mapping[str, Any] | StudioWork) -> list[str]:
        """Show the work of a document (a session file's bytes, its JSON, or the document) in
        place of the current one, and keep it; returns what was not taken as it was.

        Raises:
            InvalidInput: the document is not a studio session, is from a newer studio, or a
                field is wrong (named); nothing changes then.
        """
        work = data if isinstance(data, StudioWork) else parse_work(data)
        with self._lock:
            checked = self._check(work)
            notes = self._apply(checked)
        self._say(" ".join(notes))
        return notes

    def restore(self) -> None:
        """Show the kept work at start (none without a store or a file). A file that cannot
        be used is set aside and said once (log and :attr:`notice`); start-up goes on."""
        if self.store is None:
            return
        work, notice = self.store.load()
        if work is not None:
            try:
                with self._lock:
                    notes = self._apply(self._check(work))
            except Exception as exc:  # a file that cannot be shown must not stop the studio
                if not isinstance(exc, InvalidInput):
                    _log.exception("the kept studio work could not be shown")
                notice = self.store.set_aside(f"is damaged ({exc})", kind="damaged")
            else:
                notice = " ".join(notes)
                _log.info("studio work restored from %s", self.store.path)
                if notice:
                    _log.warning("restoring the studio work: %s", notice)
        with self._lock:
            self._seen = self._fingerprint()  # what was just restored is kept already
        self._say(notice)

    def _check(self, work: StudioWork) -> _Checked:
        n = self.robot.n_modules
        notes: list[str] = []
        names = scene_names()
        scene = work.scene
        if scene is not None and scene not in names:
            notes.append(
                f"The scene {scene!r} is gone (scenes: {', '.join(names)}): the scene shown is "
                "kept and the growth planned in it dropped."
            )
            scene = None
        led_plan = None
        if work.led.plan is not None:
            led_plan = plan_from_dict(revived(work.led.plan), field="led.plan")
            if led_plan.tendons.shape[1] != n:
                raise InvalidInput(
                    "led.plan.tendons",
                    f"planned for {led_plan.tendons.shape[1]} modules; this robot has {n}",
                )
        grow_plan = _grow_plan(work.grow.plan, field="grow.plan", n_modules=n)
        if grow_plan is not None and scene is None:
            grow_plan = None
        elif grow_plan is not None and grow_plan.scene != scene:
            raise InvalidInput(
                "grow.plan.scene",
                f"planned in {grow_plan.scene!r}, but the session shows {scene!r}",
            )
        curve_plan = _grow_plan(work.curve.plan, field="curve.plan", n_modules=n)
        if curve_plan is not None and not (work.curve.fitted and work.curve.waypoints):
            raise InvalidInput("curve.plan", "a curve growth needs fitted waypoints (fitted)")
        return _Checked(work, scene, led_plan, grow_plan, curve_plan, tuple(notes))

    def _apply(self, checked: _Checked) -> list[str]:
        notes = list(checked.notes)
        work, grow, paths, curve = checked.work, self.grow, self.paths, self.curve
        shown = self.obstacles.scene
        other = checked.scene is not None and (shown is None or shown.name != checked.scene)
        if other and checked.scene is not None and grow.select_scene(checked.scene) is None:
            notes.append(f"The scene {checked.scene!r} could not be shown.")
        grow.method_dropdown.value = work.grow.method
        if work.grow.goal is not None and not grow.goal.disabled:
            goal_mm = np.round(np.asarray(work.grow.goal) * 1e3, 1)
            try:
                grow.goal.value = grow.goal.coerce(goal_mm)
            except InvalidInput as exc:
                notes.append(f"The goal was not kept: {exc}.")
        if checked.grow_plan is not None:
            plan = self._checked_growth(checked.grow_plan)
            grow.restore_plan(plan)
            if plan.status == "collision" and checked.grow_plan.status != "collision":
                notes.append("The kept growth now collides with the scene: plan it again.")
        if work.led.font in TEXT_FONTS:
            paths.font.value = work.led.font
        paths.height.value = work.led.text_height_mm
        paths.tip_speed.value = work.led.tip_speed_mm_s
        paths.text.value = work.led.text
        refusal = "" if checked.led_plan is None else self._refusal(checked.led_plan.tendons)
        if refusal:
            notes.append(f"The kept LED plan {refusal}: plan it again.")
        paths.restore_drawing(
            _polylines(work.led.strokes),
            source=work.led.source,
            plan=checked.led_plan,
            refusal=refusal,
        )
        paths.trail.set_lines(_polylines(work.led.trail))
        height = curve.height
        height.value = float(np.clip(work.curve.height_mm, height.min, height.max))
        curve.method_dropdown.value = work.curve.method
        curve.bounds_dropdown.value = work.curve.bounds
        curve.set_waypoints(np.asarray(work.curve.waypoints, dtype=float).reshape(-1, 3))
        curve.base_stage = work.curve.base_stage
        if work.curve.fitted and work.curve.waypoints:
            if curve.fit() is None:
                notes.append("The kept curve cannot be fitted any more.")
            elif checked.curve_plan is not None:
                refusal = self._refusal(checked.curve_plan.tendons)
                if refusal:
                    notes.append(f"The kept curve growth {refusal}: grow it again.")
                curve.restore_plan(checked.curve_plan, refusal=refusal)
        return notes

    def _refusal(self, tendons: NDArray[np.float64]) -> str:
        """Why the arm along ``tendons`` (K, N, 3) (m) may not be played in the scene shown
        ("" if it may): the collision guard's rule, every sample."""
        hit: set[str] = set()
        worst = np.inf
        for q in tendons:
            contact = self.guard.contact(q)
            if contact is None:
                return ""
            if contact.check.min_clearance < -PENETRATION_TOLERANCE:
                hit.update(contact.obstacles)
                worst = min(worst, contact.check.min_clearance)
        if not hit:
            return ""
        return f"collides with {', '.join(sorted(hit))} (clearance {worst * 1e3:.1f} mm)"

    def _checked_growth(self, plan: GrowPlan) -> GrowPlan:
        """``plan`` with its body clearance per step checked again in its scene as it is now
        (status "collision", so it cannot be played, if it collides)."""
        collider = scene_collider(plan.scene)
        radius = float(self.robot.radii.max())
        checks = [collider.check_body_base(b, radius) for b in plan.backbones]
        clearance = np.array([c.min_clearance for c in checks], dtype=float)
        collides = np.array([c.collides for c in checks], dtype=bool)
        along = np.asarray(plan.result.get("path_clearance", [np.inf]), dtype=float)
        hit = sorted(
            {obstacle_label(c.nearest_obstacle[i]) for c in checks for i in c.colliding_segments}
        )
        if hit:
            _log.info("the kept growth collides with %s", ", ".join(hit))
        return dataclasses.replace(
            plan,
            clearance=clearance,
            collides=collides,
            min_clearance=float(min(clearance.min(), along.min(initial=np.inf))),
            status="collision" if collides.any() else plan.status,
        )

    # Keeping it.
    def _fingerprint(self) -> tuple[tuple[Any, ...], tuple[object, ...]]:
        """What the work is now, cheaply: values, and the objects compared by identity."""
        grow, paths, curve = self.grow, self.paths, self.curve
        scene = self.obstacles.scene
        values = (
            None if scene is None else scene.name,
            grow.method_dropdown.value,
            grow.goal.value,
            paths.text.value,
            paths.font.value,
            paths.height.value,
            paths.tip_speed.value,
            paths.source,
            paths.trail.segment_count,
            curve.method_dropdown.value,
            curve.bounds_dropdown.value,
            curve.height.value,
            curve.base_stage,
            tuple(tuple(p.tolist()) for p in curve.waypoints),
        )
        objects = (grow.plan, paths.strokes, paths.plan_result, curve.fit_result, curve.plan)
        return values, objects

    def _changed(self, now: tuple[tuple[Any, ...], tuple[object, ...]]) -> bool:
        seen = self._seen
        if seen is None:
            return True
        return now[0] != seen[0] or any(a is not b for a, b in zip(now[1], seen[1], strict=True))

    def _watch(self) -> None:
        with self._lock:
            now = time.monotonic()
            fingerprint = self._fingerprint()
            if self._changed(fingerprint):
                self._seen = fingerprint
                self._last_change = now
                if self._changed_at is None:
                    self._changed_at = now
            first = self._changed_at
            if first is None:
                return
            if now - self._last_change < SAVE_QUIET and now - first < SAVE_AT_MOST:
                return
            self._changed_at = None
            work = self.capture()
        self._write(work)

    def _write(self, work: StudioWork) -> None:
        if self.store is None:
            return
        failure = self.store.write(work)
        if failure != self.notice and (failure or self.notice.startswith("The studio work")):
            self._say(failure)

    def start(self) -> None:
        """Watch the panels and keep their work (nothing without a store)."""
        if self.store is not None:
            self._watcher.start()

    def close(self) -> None:
        """Stop watching; an unsaved change is saved now."""
        self._watcher.stop()
        if self.store is None:
            return
        with self._lock:
            pending = self._changed_at is not None or self._changed(self._fingerprint())
            work = self.capture() if pending else None
        if work is not None:
            self._write(work)
