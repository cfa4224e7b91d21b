"""Where the product's data files live: the one place that knows the project's folders."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
"""The project tree holding ``scenes/``, ``static/``, ``firmware/`` and ``docs/``."""

SCENES_DIR = PROJECT_ROOT / "scenes"
"""Scene files (``scenes/*.json``): obstacles, paths, camera."""

ROBOTS_DIR = SCENES_DIR / "robots"
"""Robot files (``scenes/robots/*.json``)."""

DEFAULT_ROBOT_FILE = ROBOTS_DIR / "origami3.json"
"""The paper's three-module arm (Santoso & Onal, Table 1)."""

STATIC_DIR = PROJECT_ROOT / "static"
"""Browser pages served by the API (the drawing page)."""

FIRMWARE_DIR = PROJECT_ROOT / "firmware"
"""Bridge and module-board firmware, and the protocol test vectors they share with the host."""

DOCS_DIR = PROJECT_ROOT / "docs"
"""The user guide, protocol description and the screenshots the browser tests make."""


def work_file(db_path: Path) -> Path:
    """The file a server keeps its studio work in: beside its job database ``db_path``
    (``data/studio.db`` -> ``data/studio.work.json``), so each server (one database each)
    keeps its own."""
    return db_path.with_name(f"{db_path.stem}.work.json")
