"""CSV export helpers shared by the job kinds: one header for per-target and per-step IK rows."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any


def csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue()


def solve_header(index_name: str, n_modules: int) -> list[str]:
    """CSV columns of per-target (or per-step) IK results: errors, timing, tip, tendons."""
    return [
        index_name,
        "status",
        "position_error",
        "orientation_error",
        "iterations",
        "solve_time",
        "tip_x",
        "tip_y",
        "tip_z",
        *tendon_columns(n_modules),
    ]


def tendon_columns(n_modules: int) -> list[str]:
    return [f"l{i + 1}_{j + 1}" for i in range(n_modules) for j in range(3)]
