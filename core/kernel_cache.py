"""Persistent cache of compiled casadi kernels: the one place where core touches the file system.

A kernel is a casadi Function generated as C and compiled with gcc into a shared object, loaded
with :func:`casadi.external`. Each one is stored once per user under

    $ORIGAMI_KERNEL_CACHE, else $XDG_CACHE_HOME/origami-studio/kernels,
    else ~/.cache/origami-studio/kernels

(``ORIGAMI_KERNEL_CACHE=off`` disables the cache: kernels are then compiled in a temporary
directory that is removed as soon as the kernel is loaded). A kernel is named by a key that
covers everything that changes its code: the kernel's name and structure parameters (given by
the caller, so no symbolic graph is built when the kernel is cached), the package version, a
digest of core's sources, casadi's version, the compiler's version and flags, and the machine
and the CPU the compiler targets (kernels are built with ``-march=native``).

Next to ``NAME-DIGEST.so`` lies ``NAME-DIGEST.json`` with the full key, the shared object's
sha256, its exported symbol and its input/output sizes. A kernel is only loaded when all of
them match; otherwise it is rebuilt (one :class:`KernelCacheWarning` per file). Writers build
in a private directory inside the cache and move the files in place with :func:`os.replace`,
so concurrent processes never see a half-written kernel. Without gcc, kernels stay casadi
functions evaluated by its virtual machine (same results, slower).

A caller that can swap kernels (``load_kernel(..., when_built=...)``, as
:class:`core._compiled.CompiledFunction` does) gets a miss at once as the casadi Function,
evaluated by the virtual machine (the same bits, slower), while one background thread compiles
it and hands the compiled kernel to ``when_built``: a robot never seen before solves its first
IK in well under a second instead of waiting for gcc. :func:`compiling` names the kernels
being compiled, :func:`wait_for_builds` waits for them. A compiler still running when the
process exits is killed (its build directory is then an orphan for
:func:`remove_orphaned_builds`).
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import functools
import hashlib
import json
import os
import platform
import queue
import re
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any, Literal

import casadi as ca

from core.errors import InvalidInput

CACHE_ENV = "ORIGAMI_KERNEL_CACHE"
"""Environment variable: the cache directory, or "off" to disable the cache."""

FORMAT = 1
"""Version of the cache's file layout (part of every key)."""

COMPILER = "gcc"
FLAGS: tuple[str, ...] = (
    "-O3",
    "-march=native",
    "-ffp-contract=off",
    "-fno-semantic-interposition",
    "-fPIC",
    "-shared",
)
"""Compiler flags of every kernel (part of every key). ``-ffp-contract=off`` keeps every
multiply and add separately rounded (no fused multiply-add); ``-march=native`` ties a kernel to
the CPU the compiler targets, which is therefore part of the key too (:func:`compiler_target`).
The kernels of the paper's arm compute bit for bit what casadi's virtual machine does, but not
those of every robot: for a 2-module arm, gcc's AVX code (``-mno-avx`` removes the difference)
differs from the virtual machine in the last bits of most solves.
``-fno-semantic-interposition`` lets gcc call (and inline) casadi's runtime helpers
(casadi_fmin, casadi_sq, ...) directly instead of through the PLT, which a position IK
iteration calls dozens of times; it changes no arithmetic."""
LIBRARIES: tuple[str, ...] = ("-lm",)

_BUILD_PREFIX = ".build-"
_TEMP_PREFIX = "origami-kernel-"
"""Build directories in the system temp directory (cache off) are ``origami-kernel-<pid>-*``."""


class KernelCacheWarning(RuntimeWarning):
    """A cached kernel was unusable (corrupt, foreign or unloadable) and was rebuilt, or the
    cache directory could not be written."""


@dataclasses.dataclass(frozen=True)
class CachedKernel:
    """One kernel in the cache directory.

    Attributes:
        name: Kernel name given by its builder (e.g. "ik_sqp_solve").
        path: Its shared object.
        size: Size of the shared object (bytes).
        modified: Time it was written (seconds since the epoch).
        spec: The kernel's structure parameters, as stored in its key.
    """

    name: str
    path: Path
    size: int
    modified: float
    spec: Mapping[str, Any]


CacheDirectory = Path | str | Literal["off"] | None
"""A cache directory, "off" (no cache) or None (from the environment, see the module doc)."""


def cache_directory(directory: CacheDirectory = None) -> Path | None:
    """The cache directory in use, or None when the cache is disabled.

    Args:
        directory: An explicit directory or "off"; None reads ``ORIGAMI_KERNEL_CACHE``, then
            ``XDG_CACHE_HOME``, then ``~/.cache``.
    """
    if directory is None:
        directory = os.environ.get(CACHE_ENV) or None
    if directory is None:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        return Path(base) / "origami-studio" / "kernels"
    if str(directory).strip().lower() == "off":
        return None
    return Path(directory).expanduser()


@functools.cache
def compiler_version() -> str | None:
    """First line of ``gcc --version``, or None when there is no usable gcc."""
    if shutil.which(COMPILER) is None:
        return None
    try:
        done = subprocess.run(
            [COMPILER, "--version"], capture_output=True, text=True, timeout=30, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = done.stdout.strip().splitlines()
    return lines[0] if lines else None


@functools.cache
def compiler_target() -> str | None:
    """The CPU ``-march=native`` resolves to (e.g. "skylake-avx512"), or None if unknown."""
    if shutil.which(COMPILER) is None:
        return None
    try:
        done = subprocess.run(
            [COMPILER, "-march=native", "-Q", "--help=target"],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    found = re.search(r"^\s*-march=\s*(\S+)", done.stdout, re.MULTILINE)
    return found.group(1) if found else None


@functools.cache
def _package_version() -> str:
    try:
        return metadata.version("origami-studio")
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def _core_digest() -> str:
    """sha256 of core's Python sources: any edit of the numerics invalidates every kernel."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


def kernel_key(name: str, spec: Mapping[str, Any]) -> dict[str, Any]:
    """The full key of a kernel (JSON-compatible), without building it.

    Args:
        name: Kernel name, a C identifier such as "ik_dls_solve".
        spec: Structure parameters the kernel's code depends on (JSON values only).

    Raises:
        InvalidInput: ``name`` is not an identifier or ``spec`` is not JSON (field ``kernel``).
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise InvalidInput("kernel", f"name must be a C identifier, got {name!r}")
    try:
        canonical_spec = json.loads(json.dumps(dict(spec), sort_keys=True, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise InvalidInput("kernel", f"{name}: spec must be plain JSON ({exc})") from exc
    return {
        "format": FORMAT,
        "kernel": name,
        "spec": canonical_spec,
        "package": _package_version(),
        "core_sources": _core_digest(),
        "casadi": ca.CasadiMeta.version(),
        "compiler": compiler_version(),
        "flags": [*FLAGS, *LIBRARIES],
        "machine": platform.machine(),
        "target": compiler_target(),
    }


def _digest(key: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _sizes(function: ca.Function) -> dict[str, list[int]]:
    return {
        "in": [int(function.nnz_in(i)) for i in range(function.n_in())],
        "out": [int(function.nnz_out(i)) for i in range(function.n_out())],
    }


_built = 0
_built_lock = threading.Lock()


def kernels_built() -> int:
    """How many kernels this process has compiled (cache misses), for progress reports."""
    return _built


_reported: set[str] = set()
_reported_lock = threading.Lock()


def _report(where: Path | str, message: str) -> None:
    """Warn once per file (or directory) and process."""
    with _reported_lock:
        if str(where) in _reported:
            return
        _reported.add(str(where))
    warnings.warn(f"kernel cache: {message}", KernelCacheWarning, stacklevel=4)


def _load_cached(so_path: Path, meta_path: Path, key: Mapping[str, Any]) -> ca.Function | str:
    """The cached kernel, or why it cannot be used."""
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        return f"unreadable {meta_path.name} ({exc})"
    if not isinstance(meta, dict) or meta.get("key") != key:
        return f"{meta_path.name} describes another kernel"
    try:
        if _sha256(so_path) != meta.get("sha256"):
            return f"{so_path.name} does not match its recorded sha256"
    except OSError as exc:
        return f"unreadable {so_path.name} ({exc})"
    try:
        function = ca.external(str(meta["symbol"]), str(so_path))
    except Exception as exc:
        return f"{so_path.name} failed to load ({exc})"
    if _sizes(function) != meta.get("sizes"):
        return f"{so_path.name} has other inputs/outputs than recorded"
    return function


_INLINE_MIN_MAX: dict[str, str] = {
    "  return fmin(x, y);": "  return (x <= y || (y != y && x == x)) ? x : y;",
    "  return fmax(x, y);": "  return (x >= y || (y != y && x == x)) ? x : y;",
}
"""casadi's C runtime computes fmin/fmax by calling libm's, out of line (a call through
the PLT, around which every live floating-point register is spilled; the IK steps clip to
the tendon bounds with dozens of them). These selects return exactly what glibc's
functions do for every input, signed zeros and NaNs included: the first argument on a tie,
the other argument when exactly one is NaN, the second when both are."""


def _inline_min_max(source: str) -> str:
    """``source`` (casadi-generated C) with fmin/fmax as inline selects."""
    for call, select in _INLINE_MIN_MAX.items():
        source = source.replace(call, select)
    return source


BACKGROUND_NICENESS = 10
"""Niceness of a background build's compiler: the server's own work comes first."""


def _compile(function: ca.Function, build_dir: Path, *, niceness: int = 0) -> Path:
    """Generate C for ``function`` and compile it in ``build_dir`` (the compiler at
    ``niceness``); returns the shared object."""
    generator = ca.CodeGenerator("kernel.c", {})
    generator.add(function)
    generator.generate(str(build_dir) + os.sep)
    source = build_dir / "kernel.c"
    source.write_text(_inline_min_max(source.read_text()))
    so_path = build_dir / "kernel.so"
    command = [COMPILER, *FLAGS, str(build_dir / "kernel.c"), "-o", str(so_path), *LIBRARIES]
    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as compiler:
        with _compilers_lock:
            _compilers.add(compiler)
        if niceness:
            with contextlib.suppress(OSError):  # gone already, or not allowed: run as it is
                os.setpriority(os.PRIO_PROCESS, compiler.pid, niceness)
        try:
            out, err = compiler.communicate()
        finally:
            with _compilers_lock:
                _compilers.discard(compiler)
    if compiler.returncode != 0:
        raise subprocess.CalledProcessError(compiler.returncode, command, out, err)
    return so_path


_compilers: set[subprocess.Popen[str]] = set()
_compilers_lock = threading.Lock()


@atexit.register
def _kill_compilers() -> None:
    """Stop the compilers of background builds when the process exits (never wait for them)."""
    with _compilers_lock:
        for compiler in _compilers:
            compiler.kill()


def _write_atomically(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{_BUILD_PREFIX}{os.getpid()}-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _build(
    function: ca.Function,
    key: Mapping[str, Any],
    directory: Path | None,
    stem: str,
    *,
    niceness: int = 0,
) -> ca.Function:
    """Compile ``function`` (the compiler at ``niceness``), load it, and store it under
    ``directory`` (None: do not store)."""
    build_dir: Path | None = None
    if directory is not None:
        try:
            directory.mkdir(parents=True, exist_ok=True)
            build_dir = Path(
                tempfile.mkdtemp(dir=directory, prefix=f"{_BUILD_PREFIX}{os.getpid()}-")
            )
        except OSError as exc:
            _report(directory, f"cannot write {directory} ({exc}); kernels are not cached")
            directory = None
    if build_dir is None:
        build_dir = Path(tempfile.mkdtemp(prefix=f"{_TEMP_PREFIX}{os.getpid()}-"))
        atexit.register(shutil.rmtree, build_dir, True)  # also if a daemon thread is cut off
    try:
        try:
            so_path = _compile(function, build_dir, niceness=niceness)
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = getattr(exc, "stderr", "") or exc
            _report(f"compile:{stem}", f"gcc failed for {stem} ({detail}); using casadi's VM")
            return function
        # Load from the private path: the name is unique, so the dynamic loader cannot hand
        # back another library loaded earlier under the final name.
        loaded = ca.external(function.name(), str(so_path))
        if directory is not None:
            meta = {
                "key": dict(key),
                "sha256": _sha256(so_path),
                "symbol": function.name(),
                "sizes": _sizes(loaded),
                "created": time.time(),
            }
            os.replace(so_path, directory / f"{stem}.so")
            _write_atomically(
                directory / f"{stem}.json", json.dumps(meta, indent=1, sort_keys=True).encode()
            )
            (directory / f"{stem}.json").chmod(0o644)
        return loaded
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)


def load_kernel(
    name: str,
    spec: Mapping[str, Any],
    build: Callable[[], ca.Function],
    *,
    directory: CacheDirectory = None,
    when_built: Callable[[ca.Function], None] | None = None,
) -> ca.Function:
    """A compiled kernel from the cache, built (and stored) on a miss.

    Args:
        name: Kernel name (a C identifier).
        spec: Structure parameters that, with ``name``, determine the function ``build``
            returns (JSON values only).
        build: Returns the casadi Function; only called when the kernel is not cached (or
            there is no compiler).
        directory: Cache directory, "off", or None (from the environment).
        when_built: On a miss, return ``build()`` at once and compile it in the background;
            this receives the compiled kernel (on the builder thread) once it is loaded. Not
            called when the compiler fails (the Function stays on the virtual machine).

    Returns:
        The loaded shared object as a casadi Function, or ``build()`` itself without gcc (and,
        with ``when_built``, until the background build is done).
    """
    key = kernel_key(name, spec)
    if key["compiler"] is None:
        return build()
    where = cache_directory(directory)
    stem = f"{name}-{_digest(key)}"
    if where is not None:
        so_path, meta_path = where / f"{stem}.so", where / f"{stem}.json"
        if meta_path.exists() or so_path.exists():
            cached = _load_cached(so_path, meta_path, key)
            if not isinstance(cached, str):
                return cached
            _report(so_path, f"{cached}; rebuilding it")
    if when_built is not None:
        return _build_in_background(name, build, key, where, stem, when_built)
    _count_build()
    return _build(build(), key, where, stem)


def _count_build() -> None:
    global _built
    with _built_lock:
        _built += 1


@dataclasses.dataclass
class _PendingBuild:
    name: str
    function: ca.Function
    when_built: list[Callable[[ca.Function], None]]


_pending: dict[str, _PendingBuild] = {}
"""Background builds by file stem, in the order they were asked for."""
_pending_changed = threading.Condition()
_queue: queue.SimpleQueue[tuple[ca.Function, Mapping[str, Any], Path | None, str]] = (
    queue.SimpleQueue()
)
_builder: threading.Thread | None = None


def _run_builds() -> None:
    """The builder thread: one compiler at a time, so the other core keeps serving. A daemon:
    exiting never waits for the queue (a compiler still running is killed at exit)."""
    while True:
        _finish_build(*_queue.get())


def _build_in_background(
    name: str,
    build: Callable[[], ca.Function],
    key: Mapping[str, Any],
    where: Path | None,
    stem: str,
    when_built: Callable[[ca.Function], None],
) -> ca.Function:
    """``build()`` now (the virtual machine runs it), compiled on the builder thread; a kernel
    already being compiled is not built twice."""
    global _builder
    with _pending_changed:
        pending = _pending.get(stem)
        if pending is not None:
            pending.when_built.append(when_built)
            return pending.function
    function = build()
    with _pending_changed:
        pending = _pending.get(stem)
        if pending is not None:  # another thread asked for it meanwhile
            pending.when_built.append(when_built)
            return pending.function
        _pending[stem] = _PendingBuild(name, function, [when_built])
        if _builder is None:
            _builder = threading.Thread(target=_run_builds, name="kernel-build", daemon=True)
            _builder.start()
    _count_build()
    _queue.put((function, key, where, stem))
    return function


def _finish_build(
    function: ca.Function, key: Mapping[str, Any], where: Path | None, stem: str
) -> None:
    compiled = function
    try:
        compiled = _build(function, key, where, stem, niceness=BACKGROUND_NICENESS)
    except Exception as exc:  # a full disk, say: the virtual machine goes on
        _report(f"background:{stem}", f"building {stem} failed ({exc}); using casadi's VM")
    with _pending_changed:
        pending = _pending.pop(stem)
        _pending_changed.notify_all()
    if compiled is not function:
        for when_built in pending.when_built:
            try:
                when_built(compiled)
            except Exception as exc:  # that user keeps the virtual machine; the others switch
                _report(f"switch:{stem}", f"switching to the compiled {stem} failed ({exc})")


def compiling() -> tuple[str, ...]:
    """Names of the kernels this process is compiling in the background (oldest first)."""
    with _pending_changed:
        return tuple(p.name for p in _pending.values())


def wait_for_builds(timeout: float | None = None) -> bool:
    """Wait until no background build is left; False if ``timeout`` (s) passed first."""
    with _pending_changed:
        return _pending_changed.wait_for(lambda: not _pending, timeout)


def cached_kernels(directory: CacheDirectory = None) -> list[CachedKernel]:
    """The kernels stored in the cache directory (empty when disabled or missing), by name."""
    where = cache_directory(directory)
    if where is None or not where.is_dir():
        return []
    found = []
    for meta_path in sorted(where.glob("*.json")):
        so_path = meta_path.with_suffix(".so")
        try:
            meta = json.loads(meta_path.read_text())
            stat = so_path.stat()
            key = meta["key"]
            found.append(
                CachedKernel(
                    name=str(key["kernel"]),
                    path=so_path,
                    size=stat.st_size,
                    modified=stat.st_mtime,
                    spec=key.get("spec", {}),
                )
            )
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return found


def clear_cache(directory: CacheDirectory = None) -> int:
    """Remove every cached kernel (and leftover build directories); returns the count removed.

    Only files written here (``*.so``, ``*.json``, ``.build-*``) and the stored reachable
    regions of ``app.paths.regions`` (``*.npz``) are removed.
    """
    where = cache_directory(directory)
    if where is None or not where.is_dir():
        return 0
    removed = 0
    for path in where.iterdir():
        if path.name.startswith(_BUILD_PREFIX):
            if path.is_dir():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
        elif path.suffix == ".npz":
            path.unlink(missing_ok=True)
        elif path.suffix in (".so", ".json"):
            removed += path.suffix == ".so"
            path.unlink(missing_ok=True)
    return removed


def _owner_alive(name: str, prefix: str) -> bool:
    pid = name.removeprefix(prefix).split("-", 1)[0]
    if not pid.isdigit():
        return True  # not one of ours (or an older name): leave it
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_orphaned_builds(directory: CacheDirectory = None) -> int:
    """Remove build directories and files left by processes that were killed mid-build (in the
    system temp directory and the cache directory); returns how many were removed.

    Only ``origami-kernel-<pid>-*`` and ``.build-<pid>-*`` entries whose process is gone are
    touched.
    """
    places = [(Path(tempfile.gettempdir()), _TEMP_PREFIX)]
    where = cache_directory(directory)
    if where is not None:
        places.append((where, _BUILD_PREFIX))
    removed = 0
    for place, prefix in places:
        try:
            entries = [p for p in place.iterdir() if p.name.startswith(prefix)]
        except OSError:
            continue
        for path in entries:
            if _owner_alive(path.name, prefix):
                continue
            if path.is_dir():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
            removed += 1
    return removed
