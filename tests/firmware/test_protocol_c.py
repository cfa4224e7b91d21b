"""The firmware's C protocol code, compiled on the host, reproduces the shared vectors."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from app.protocol.vectors import VECTOR_FILE

FIRMWARE_DIR = Path(__file__).resolve().parents[2] / "firmware"
PROTOCOL_DIR = FIRMWARE_DIR / "protocol"
GCC = shutil.which("gcc")
GXX = shutil.which("g++")
pytestmark = [
    pytest.mark.processes,
    pytest.mark.skipif(GCC is None, reason="gcc is not installed: cannot build firmware"),
]


@pytest.fixture(scope="module")
def host_check(tmp_path_factory: pytest.TempPathFactory) -> Path:
    exe = tmp_path_factory.mktemp("firmware") / "host_check"
    sources = [str(PROTOCOL_DIR / name) for name in ("origami_protocol.c", "module_bus.c")]
    sources.append(str(PROTOCOL_DIR / "host_check.c"))
    flags = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O1"]
    sanitize = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    build = subprocess.run(
        [str(GCC), *flags, *sanitize, *sources, "-o", str(exe)], capture_output=True, text=True
    )
    if build.returncode != 0:  # no sanitizer runtime: build plain, still warnings-as-errors
        build = subprocess.run(
            [str(GCC), *flags, *sources, "-o", str(exe)], capture_output=True, text=True
        )
    assert build.returncode == 0, build.stderr
    return exe


def _run(exe: Path, lines: list[str]) -> list[str]:
    done = subprocess.run(
        [str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def test_c_crc_matches_vectors(host_check: Path) -> None:
    vectors = json.loads(VECTOR_FILE.read_text())
    out = _run(host_check, [f"C {c['input']}" for c in vectors["crc"]])
    assert out == [f"crc={c['crc']}" for c in vectors["crc"]]


def test_c_decoder_and_encoder_match_every_vector(host_check: Path) -> None:
    frames = json.loads(VECTOR_FILE.read_text())["frames"]
    out = _run(host_check, [f"S {f['wire']}" for f in frames])
    assert len(out) == len(frames)
    for case, line in zip(frames, out, strict=True):
        assert line == case["expect"], case["name"]


def test_c_decoder_survives_random_garbage(host_check: Path) -> None:
    import random

    rng = random.Random(7)
    lines = [f"S {rng.randbytes(rng.randint(1, 600)).hex()}" for _ in range(300)]
    out = _run(host_check, lines)
    assert len(out) == 300
    assert not any("|" in line for line in out), "garbage decoded as a message"


@pytest.mark.skipif(GXX is None, reason="g++ is not installed: cannot syntax-check the sketches")
@pytest.mark.parametrize("sketch", ["bridge", "module"])
def test_sketches_compile_against_arduino_api_stubs(sketch: str, tmp_path: Path) -> None:
    """The .ino sketches are valid C++ against the Arduino API they use (declarations only)."""
    src = tmp_path / sketch / "src"
    src.mkdir(parents=True)
    for header in PROTOCOL_DIR.glob("*.h"):
        shutil.copy(header, src)
    code = tmp_path / sketch / f"{sketch}.cpp"
    code.write_text(
        "#include <Arduino.h>\n" + (FIRMWARE_DIR / sketch / f"{sketch}.ino").read_text()
    )
    done = subprocess.run(
        [
            str(GXX),
            "-std=c++11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-fsyntax-only",
            f"-I{FIRMWARE_DIR / 'host_stubs'}",
            str(code),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
