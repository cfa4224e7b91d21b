"""Files the studio hands to the browser: the download starts at once (no link to click)."""

from __future__ import annotations

import viser


def send_download(client: viser.ClientHandle, filename: str, content: bytes) -> None:
    """Send ``content`` to ``client``'s browser, which saves it as ``filename`` straight away
    (viser would otherwise show a notification with a link to click)."""
    client.send_file_download(filename, content, save_immediately=True)
