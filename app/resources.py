"""Where the product's data files live: the one place that knows the project's folders."""

from __future__ import annotations

import os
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

USER_DIRECTORY_NAME = "origami-studio"
"""The product's folder in the user's data directory (and in the cache, for the kernels)."""

JOB_DATABASE_NAME = "studio.db"
"""File name of the default job database."""


def user_data_directory() -> Path:
    """The user's data directory of the product (not created here).

    ``$XDG_DATA_HOME/origami-studio``, else ``~/.local/share/origami-studio``; a relative
    ``XDG_DATA_HOME`` is ignored, as the XDG base directory specification says.
    """
    base = os.environ.get("XDG_DATA_HOME", "")
    if not os.path.isabs(base):
        base = str(Path.home() / ".local" / "share")
    return Path(base) / USER_DIRECTORY_NAME


def default_job_database() -> Path:
    """The job database used when no ``--db`` is given: ``studio.db`` in
    :func:`user_data_directory`, whatever the current directory."""
    return user_data_directory() / JOB_DATABASE_NAME


def work_file(db_path: Path) -> Path:
    """The file a server keeps its studio work in: beside its job database ``db_path``
    (``studio.db`` -> ``studio.work.json``), so each server (one database each)
    keeps its own."""
    return db_path.with_name(f"{db_path.stem}.work.json")
