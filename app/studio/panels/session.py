"""The "Session" folder: save the studio's work as a file, load one back, and what the kept
work had to say at start (a damaged or newer file set aside, a plan that now collides).

**Save session…** downloads the work document (:mod:`app.schemas.studio_work`) at once;
**Load session…** takes such a file and shows its work in place of the current one (refused,
naming the field, if it is not one). The work is also kept beside the server's database by
itself (:class:`~app.studio.work.StudioWorkKeeper`), so a restart shows it again.
"""

from __future__ import annotations

import datetime
from typing import TYPE_CHECKING

import viser

from app.schemas.studio_work import work_to_json
from app.studio.context import StudioContext
from app.studio.downloads import send_download
from core.errors import InvalidInput

if TYPE_CHECKING:  # the keeper is handed in: it reads the panels, this panel only uses it
    from app.studio.work import StudioWorkKeeper

KEPT = "Your work (scene, strokes, plans, waypoints, trail) is kept across restarts."
NOT_KEPT = "This studio keeps no work across restarts: save a session to keep it."


class SessionPanel:
    """The "Session" GUI folder.

    Args:
        context: The studio's shared state.
        keeper: Gathers and restores the work.
    """

    def __init__(self, context: StudioContext, keeper: StudioWorkKeeper) -> None:
        self.server = context.server
        self.keeper = keeper
        gui = self.server.gui
        # Open when the kept work had something to say at start (restored before this).
        with gui.add_folder("Session", expand_by_default=bool(keeper.notice)):
            self.save_button = gui.add_button("Save session…", icon=viser.Icon.DOWNLOAD)
            self.load_button = gui.add_upload_button(
                "Load session…", icon=viser.Icon.UPLOAD, mime_type=".json,application/json"
            )
            self.readout = gui.add_markdown("")
        self._show_notice(keeper.notice)

        @self.save_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.save(event.client)

        self.load_button.on_upload(lambda event: self._on_upload(event.client))
        keeper.add_notice_listener(self._show_notice)

    def _show_notice(self, notice: str) -> None:
        kept = KEPT if self.keeper.store is not None else NOT_KEPT
        self.readout.content = f"**Notice**: {notice}\n\n{kept}" if notice else kept

    def save(self, client: viser.ClientHandle | None) -> bytes:
        """The work document as a file's bytes, downloaded by ``client`` at once."""
        data = work_to_json(self.keeper.capture())
        if client is not None:
            stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
            send_download(client, f"origami-session-{stamp}.json", data)
        return data

    def load(self, data: bytes, *, client: viser.ClientHandle | None = None) -> bool:
        """Show the work of session file ``data``; False (and why, naming the field) if it
        is not one."""
        try:
            notes = self.keeper.load(data)
        except InvalidInput as exc:
            message = f"{exc.field}: {exc.message}"
            self.readout.content = f"**Session not loaded**: {message}"
            self._notify(client, "Session not loaded", message, error=True)
            return False
        self._notify(client, "Session loaded", " ".join(notes) or "Your work is back.")
        return True

    def _on_upload(self, client: viser.ClientHandle | None) -> None:
        self.load(self.load_button.value.content, client=client)

    def _notify(
        self, client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False
    ) -> None:
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            c.add_notification(title, body, color="red" if error else None, auto_close_seconds=8.0)


def add_session_panel(context: StudioContext, keeper: StudioWorkKeeper) -> SessionPanel:
    """Add the "Session" folder to the studio."""
    return SessionPanel(context, keeper)
