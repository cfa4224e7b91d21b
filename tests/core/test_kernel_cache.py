"""The persistent kernel cache: cached kernels are bit-identical to fresh builds, a hit does not
build the graph, corrupt or foreign files are rebuilt with a warning, "off" stores nothing; a
miss runs on casadi's virtual machine at once and switches to the compiled kernel when the
background build is done."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from core._compiled import CompiledBatchFunction, CompiledFunction
from core.errors import InvalidInput
from core.kernel_cache import (
    CACHE_ENV,
    KernelCacheWarning,
    cache_directory,
    cached_kernels,
    clear_cache,
    compiler_target,
    compiler_version,
    compiling,
    kernel_key,
    load_kernel,
    remove_orphaned_builds,
    wait_for_builds,
)
from core.kinematics.arc_backbone import backbone_of_bending_sx

pytestmark = [
    pytest.mark.processes,
    pytest.mark.skipif(compiler_version() is None, reason="needs gcc"),
]

N_MODULES, POINTS = 2, 4
SPEC = {"n_modules": N_MODULES, "points_per_module": POINTS}


class _Builder:
    """A real core graph (the arc backbone), counting how often it is built."""

    def __init__(self) -> None:
        self.calls = 0
        self.last: ca.Function | None = None

    def __call__(self) -> ca.Function:
        self.calls += 1
        y = ca.SX.sym("y", 3 * N_MODULES)
        points = backbone_of_bending_sx(y, POINTS)
        self.last = ca.Function("test_backbone", [y], [ca.vec(points)], {"cse": True})
        return self.last


BUILD_TIMEOUT = 600.0
"""Longest wait for a background build (s): gcc shares two loaded cores."""


def _inputs(count: int = 40) -> np.ndarray:
    rng = np.random.default_rng(7)
    rows = rng.uniform(-1.0, 1.0, (count, 3 * N_MODULES))
    rows[:, 0::3] = rng.uniform(0.08, 0.18, (count, N_MODULES))  # lengths S (m)
    rows[:3, 1::3] = rows[:3, 2::3] = 0.0  # straight modules: the series branch
    return rows


def _outputs(kernel: CompiledFunction) -> np.ndarray:
    return np.stack([kernel(row) for row in _inputs()])


def _files(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_cache_hit_is_bit_identical_and_does_not_build(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    build = _Builder()
    first = tmp_path / "first"
    monkeypatch.setenv(CACHE_ENV, str(first))
    fresh = CompiledFunction.cached("test_backbone", SPEC, build)
    assert wait_for_builds(BUILD_TIMEOUT)
    assert build.calls == 1
    assert [p.suffix for p in map(Path, _files(first))] == [".json", ".so"]
    # A copy under another path: the dynamic loader really opens the stored file again.
    second = tmp_path / "second"
    shutil.copytree(first, second)
    monkeypatch.setenv(CACHE_ENV, str(second))
    cached = CompiledFunction.cached("test_backbone", SPEC, build)
    assert build.calls == 1
    expected, got = _outputs(fresh), _outputs(cached)
    assert got.tobytes() == expected.tobytes()
    vm = CompiledFunction(_Builder()(), jit=False)
    np.testing.assert_allclose(got, _outputs(vm), rtol=0, atol=1e-15)


def test_compiled_min_max_match_the_virtual_machine_bit_for_bit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Kernels compute fmin/fmax inline; ties of signed zeros and NaNs of either sign must
    come out as libm's (what casadi's virtual machine calls), bit for bit."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    pairs = ca.Function("test_min_max", [x, y], [ca.vertcat(ca.fmin(x, y), ca.fmax(x, y))])
    kernel = CompiledFunction.cached("test_min_max", {}, lambda: pairs)
    assert wait_for_builds(BUILD_TIMEOUT) and kernel.function is not pairs  # compiled now
    vm = CompiledFunction(pairs, jit=False)
    nan = float("nan")
    values = [0.0, -0.0, 1.0, -2.5, nan, -nan, np.inf, -np.inf, 5e-324, -1e-310]
    for a in values:
        for b in values:
            assert kernel(a, b).tobytes() == vm(a, b).tobytes(), (a, b)


def test_batch_function_cached_round_trip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    build = _Builder()
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "a"))
    fresh = CompiledBatchFunction.cached("test_backbone_map", SPEC, build, chunk=4)
    assert wait_for_builds(BUILD_TIMEOUT)
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "b"))
    cached = CompiledBatchFunction.cached("test_backbone_map", SPEC, build, chunk=4)
    assert build.calls == 1
    rows = _inputs(10)
    assert cached(rows).tobytes() == fresh(rows).tobytes()
    assert np.array_equal(cached(rows)[3], CompiledFunction(_Builder()(), jit=False)(rows[3]))


@pytest.mark.parametrize(
    "damage", ["garbage_so", "truncated_so", "unloadable_so", "foreign_json", "bad_json"]
)
def test_corrupt_or_foreign_file_is_rebuilt_with_one_warning(tmp_path: Path, damage: str) -> None:
    build = _Builder()
    source, damaged = tmp_path / "source", tmp_path / "damaged"
    reference = _outputs(
        CompiledFunction(load_kernel("test_backbone", SPEC, build, directory=source), jit=False)
    )
    shutil.copytree(source, damaged)
    so_path = next(damaged.glob("*.so"))
    meta_path = so_path.with_suffix(".json")
    if damage == "garbage_so":
        so_path.write_bytes(b"\x7fELF not really a shared object")
    elif damage == "truncated_so":
        so_path.write_bytes(so_path.read_bytes()[:4096])
    elif damage == "unloadable_so":  # the sidecar vouches for it, yet it does not load
        so_path.write_bytes(b"\x7fELF not really a shared object")
        meta = json.loads(meta_path.read_text())
        meta["sha256"] = hashlib.sha256(so_path.read_bytes()).hexdigest()
        meta_path.write_text(json.dumps(meta))
    elif damage == "foreign_json":
        meta = json.loads(meta_path.read_text())
        meta["key"]["spec"]["points_per_module"] = 99
        meta_path.write_text(json.dumps(meta))
    else:
        meta_path.write_text("{not json")
    with pytest.warns(KernelCacheWarning, match="rebuilding"):
        rebuilt = load_kernel("test_backbone", SPEC, build, directory=damaged)
    assert build.calls == 2
    kernel = CompiledFunction(rebuilt, jit=False)
    assert _outputs(kernel).tobytes() == reference.tobytes()
    # The damaged files were replaced: the next load is a clean hit.
    assert _files(damaged) == _files(source)
    load_kernel("test_backbone", SPEC, build, directory=damaged)
    assert build.calls == 2


def test_disabled_cache_builds_every_time_and_leaves_no_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_ENV, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_directory() is None
    before = {p.name for p in Path(tempfile.gettempdir()).glob("origami-kernel-*")}
    build = _Builder()
    a = CompiledFunction.cached("test_backbone", SPEC, build)
    assert wait_for_builds(BUILD_TIMEOUT)
    b = CompiledFunction.cached("test_backbone", SPEC, build)
    assert wait_for_builds(BUILD_TIMEOUT)
    assert build.calls == 2
    assert _outputs(a).tobytes() == _outputs(b).tobytes()
    after = {p.name for p in Path(tempfile.gettempdir()).glob("origami-kernel-*")}
    assert after <= before
    assert not (tmp_path / "xdg").exists()
    assert cached_kernels() == []


def test_default_directory_follows_xdg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_directory() == tmp_path / "origami-studio" / "kernels"
    assert cache_directory(tmp_path / "x") == tmp_path / "x"
    assert cache_directory("off") is None


def test_key_covers_spec_and_toolchain_without_building() -> None:
    key = kernel_key("k", {"b": 1, "a": [0.08, 0.18]})
    assert key == kernel_key("k", {"a": [0.08, 0.18], "b": 1})
    assert key != kernel_key("k", {"b": 2, "a": [0.08, 0.18]})
    assert key["compiler"] == compiler_version()
    assert {"casadi", "package", "core_sources", "flags", "machine", "target"} <= key.keys()
    # Kernels are built for the CPU the compiler targets, without fused multiply-adds.
    assert key["target"] == compiler_target()
    assert {"-march=native", "-ffp-contract=off"} <= set(key["flags"])
    with pytest.raises(InvalidInput):
        kernel_key("not an identifier", {})
    with pytest.raises(InvalidInput):
        kernel_key("k", {"x": object()})


def test_list_and_clear(tmp_path: Path) -> None:
    load_kernel("test_backbone", SPEC, _Builder(), directory=tmp_path)
    (tmp_path / "unrelated.txt").write_text("kept")
    listed = cached_kernels(tmp_path)
    assert [(k.name, dict(k.spec)) for k in listed] == [("test_backbone", SPEC)]
    assert listed[0].size == listed[0].path.stat().st_size > 0
    assert clear_cache(tmp_path) == 1
    assert _files(tmp_path) == ["unrelated.txt"]


def test_build_directories_of_killed_processes_are_removed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    (tmp_path / "cache").mkdir()
    ended = subprocess.Popen(["true"])
    ended.wait()  # a process that is gone, like a worker killed mid-build
    orphan = Path(tempfile.mkdtemp(prefix=f"origami-kernel-{ended.pid}-"))
    (orphan / "kernel.c").write_text("int x;")
    in_cache = tmp_path / "cache" / f".build-{ended.pid}-abc"
    in_cache.mkdir()
    mine = Path(tempfile.mkdtemp(prefix=f"origami-kernel-{os.getpid()}-"))
    try:
        assert remove_orphaned_builds() >= 2
        assert not orphan.exists() and not in_cache.exists()
        assert mine.exists()  # a live process's build is left alone
    finally:
        shutil.rmtree(mine, ignore_errors=True)
        shutil.rmtree(orphan, ignore_errors=True)


def test_a_miss_answers_on_the_virtual_machine_and_the_build_ends_in_the_cache(
    tmp_path: Path,
) -> None:
    build = _Builder()
    compiled: list[ca.Function] = []
    function = load_kernel(
        "test_backbone", SPEC, build, directory=tmp_path, when_built=compiled.append
    )
    assert function is build.last  # the graph itself, returned without waiting for gcc
    assert wait_for_builds(BUILD_TIMEOUT) and compiling() == ()
    (kernel,) = compiled
    assert kernel is not function
    assert [p.suffix for p in map(Path, _files(tmp_path))] == [".json", ".so"]
    vm, native = CompiledFunction(function, jit=False), CompiledFunction(kernel, jit=False)
    assert _outputs(native).tobytes() == _outputs(vm).tobytes()
    hit = load_kernel("test_backbone", SPEC, build, directory=tmp_path, when_built=compiled.append)
    assert build.calls == 1 and len(compiled) == 1 and hit is not build.last


def test_a_cached_function_switches_to_the_compiled_kernel_with_the_same_bits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    build = _Builder()
    kernel = CompiledFunction.cached("test_backbone", SPEC, build)
    batch = CompiledBatchFunction.cached("test_backbone_map", SPEC, _Builder(), chunk=4)
    early, early_batch = _outputs(kernel), batch(_inputs(10))  # on the VM or compiled by now
    assert wait_for_builds(BUILD_TIMEOUT)
    assert kernel.function is not build.last  # the compiled kernel took over
    assert _outputs(kernel).tobytes() == early.tobytes()
    assert batch(_inputs(10)).tobytes() == early_batch.tobytes()
    vm = CompiledFunction(_Builder()(), jit=False)
    assert _outputs(kernel).tobytes() == _outputs(vm).tobytes()
