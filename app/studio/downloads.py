"""Files the studio hands to the browser: the download starts at once (no link to click)."""

from __future__ import annotations

import viser


def send_export(
    client: viser.ClientHandle | None, filename: str, text: str | None, *, missing: str
) -> None:
    """Send ``text`` as ``filename`` to ``client``; without it (nothing made yet), tell the
    client "Nothing to export" and ``missing`` (what to do first) instead."""
    if client is None:
        return
    if text is None:
        client.add_notification("Nothing to export", missing, color="red", auto_close_seconds=8.0)
        return
    send_download(client, filename, text.encode())


def send_download(client: viser.ClientHandle, filename: str, content: bytes) -> None:
    """Send ``content`` to ``client``'s browser, which saves it as ``filename`` straight away
    (viser would otherwise show a notification with a link to click)."""
    client.send_file_download(filename, content, save_immediately=True)
