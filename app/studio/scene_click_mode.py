"""A panel's "clicks in the scene add points" mode, shared by every panel that has one.

While a mode is on, viser sends scene clicks to its callback (orbiting is off meanwhile) and
the drag gizmos are hidden: the teleop gizmo and the panel's own handles are drawn over
everything and would catch the clicks meant for the scene. The teleop gizmo comes back only
when no panel's mode is on any more.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable, Iterable

import viser

TELEOP_GIZMO = "/target"
"""Scene node of the teleop gizmo."""

_lock = threading.Lock()
_active: weakref.WeakKeyDictionary[viser.ViserServer, set[int]] = weakref.WeakKeyDictionary()
"""Per server, the ids of the modes that are on."""


class SceneClickMode:
    """One panel's click mode.

    Args:
        server: The viser server.
        on_click: Called with every scene click while the mode is on.
        hidden_handles: The panel's own handles to hide while on (called each time: the
            panel may have added some since).
        checkbox: The panel's checkbox that shows the mode; kept in step with it.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        *,
        on_click: Callable[[viser.SceneClickEvent], None],
        hidden_handles: Callable[[], Iterable[viser.SceneNodeHandle]] = tuple,
        checkbox: viser.GuiCheckboxHandle | None = None,
    ) -> None:
        self.server = server
        self._on_click = on_click
        self._hidden_handles = hidden_handles
        self._checkbox = checkbox
        self._lock = threading.Lock()
        self._on = False
        if checkbox is not None:
            checkbox.on_update(lambda _: self.set(bool(checkbox.value)))

    @property
    def on(self) -> bool:
        """Whether scene clicks go to this mode now."""
        return self._on

    def set(self, on: bool) -> None:
        """Switch the mode on or off (does nothing if it already is)."""
        with self._lock:
            if on == self._on:
                return
            self._on = on
            scene = self.server.scene
            if on:
                scene.on_click()(self._on_click)
            else:
                scene.remove_click_callback(self._on_click)
            for handle in self._hidden_handles():
                handle.visible = not on
            with _lock:
                active = _active.setdefault(self.server, set())
                (active.add if on else active.discard)(id(self))
                any_on = bool(active)
            gizmo = scene.get_handle_by_name(TELEOP_GIZMO)
            if gizmo is not None:
                gizmo.visible = not any_on
        if self._checkbox is not None and self._checkbox.value != on:
            self._checkbox.value = on  # echoes into set(), which returns at once
