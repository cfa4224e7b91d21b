"""``python -m app kernels``: list and clear the cache, refuse to build into a disabled one."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import pytest

from app.__main__ import main as app_main
from app.kernels.cli import main
from core.kernel_cache import CACHE_ENV, compiler_version, load_kernel
from core.kernel_catalog import default_kernels
from core.robot import Robot


def _tiny() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("tiny", [x], [ca.sin(x) * x[0]])


@pytest.mark.skipif(compiler_version() is None, reason="needs gcc")
def test_list_then_clear(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(CACHE_ENV, "off")  # restored after the test; the CLI overrides it
    load_kernel("tiny", {"size": 2}, _tiny, directory=tmp_path)
    assert app_main(["kernels", "list", "--kernel-cache", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "tiny" in out and "size=2" in out and "1 kernels" in out
    assert main(["clear", "--kernel-cache", str(tmp_path)]) == 0
    assert "removed 1 kernels" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_build_refuses_a_disabled_cache(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(CACHE_ENV, "off")
    assert main(["build"]) == 2
    assert "disabled" in capsys.readouterr().err


def test_catalog_covers_every_method_and_kind(robot: Robot) -> None:
    labels = [entry.label for entry in default_kernels(robot)]
    assert len(labels) == len(set(labels)) == 47
    for method in ("dls", "dls_fixed", "cost1", "cost2", "cost3"):
        for kind in ("pose", "position_axis", "position"):
            assert f"ik {method} solve {kind}" in labels
            assert f"ik batch {method} solve {kind}" in labels
    for bounds in ("physical", "path_arcs", "free"):
        assert any(label.startswith("grow step") and bounds in label for label in labels)
    assert any(label.startswith("arc backbone") for label in labels)
    assert "workspace tip batch" in labels
