"""Helpers the benchmark scripts share: a free loopback port, percentiles in milliseconds, the
environment that makes a child process run this checkout's code, and the browser tests'
Chromium flags."""

from __future__ import annotations

import importlib.util
import os
import socket
from collections.abc import Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
"""The checkout the benchmarks run from."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def median_p95_ms(samples_s: Sequence[float]) -> tuple[float, float]:
    """Median and 95th percentile (ms) of durations given in seconds."""
    ms = 1e3 * np.asarray(samples_s, dtype=float)
    return float(np.median(ms)), float(np.percentile(ms, 95))


def checkout_env(**extra: str) -> dict[str, str]:
    """This process's environment with this checkout first on ``PYTHONPATH``, plus ``extra``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def chromium_args() -> list[str]:
    """The browser tests' Chromium launch flags (one list, in ``tests/browser/conftest.py``)."""
    path = ROOT / "tests" / "browser" / "conftest.py"
    spec = importlib.util.spec_from_file_location("browser_conftest", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.CHROMIUM_ARGS)
