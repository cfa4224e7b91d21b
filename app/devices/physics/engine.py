"""The MuJoCo module, typed loosely: its compiled bindings ship no type stubs for pyright."""

from __future__ import annotations

import importlib
from typing import Any

mujoco: Any = importlib.import_module("mujoco")
"""``import mujoco``, seen by the type checker as ``Any``."""

MUJOCO_VERSION: str = mujoco.__version__
