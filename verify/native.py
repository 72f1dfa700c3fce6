"""The test images of ``verify/csrc/firmware`` built for this host (stdio in place of
semihosting): the host's double reference for the target's replay, and instructions per step
under valgrind's callgrind, which counts exactly and so is stable on a noisy machine.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

from verify.build import BuildError, compiler
from verify.cross import FIRMWARE_SRC, SIM_SRC, STRICT, tool


def build_replay(generated: Path, out: Path, build: str, extra: tuple[str, ...] = ()) -> Path:
    """Compile the replay image for the host; ``build`` is "double" or "float"."""
    from verify.cross import BUILDS

    stem, _, defines = BUILDS[build]
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [
        compiler(), *STRICT, *defines, *extra, "-g",
        "-I", str(generated), "-I", str(FIRMWARE_SRC), "-I", str(SIM_SRC),
        str(FIRMWARE_SRC / "replay.c"), str(FIRMWARE_SRC / "host_io.c"),
        str(generated / f"{stem}.c"), "-lm", "-o", str(out),
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"host replay image ({build}) failed ({' '.join(cmd)}):\n{proc.stderr}")
    return out


def run_replay(exe: Path, replay_in: bytes, valgrind: list[str] | None = None) -> bytes:
    """Run a host replay image on ``replay_in``; returns the bytes of its replay.out."""
    with tempfile.TemporaryDirectory(prefix="ehs-replay-") as work:
        (Path(work) / "replay.in").write_bytes(replay_in)
        proc = subprocess.run(
            [*(valgrind or []), str(exe.resolve())], cwd=work, capture_output=True, text=True
        )
        if proc.returncode != 0:
            raise RuntimeError(f"{exe.name} exited {proc.returncode}:\n{proc.stderr}")
        return (Path(work) / "replay.out").read_bytes()


def callgrind_per_step(exe: Path, replay_in: bytes, steps: int, function: str) -> float:
    """Instructions executed inside ``function`` (callees included) per call, by callgrind."""
    valgrind = tool("valgrind", "valgrind")
    with tempfile.TemporaryDirectory(prefix="ehs-callgrind-") as work:
        out = Path(work) / "callgrind.out"
        run_replay(
            exe,
            replay_in,
            [valgrind, "--tool=callgrind", f"--toggle-collect={function}",
             f"--callgrind-out-file={out}"],
        )  # fmt: skip
        for line in out.read_text().splitlines():
            if line.startswith(("summary:", "totals:")):
                return int(line.split()[1]) / steps
    raise RuntimeError(f"callgrind wrote no totals for {function}")
