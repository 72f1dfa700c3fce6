"""Run a test image on QEMU's emulated Cortex-M boards and count what it executed.

The image talks to the host only through semihosting (``verify/csrc/firmware/semihost.c``):
it reads its input file and writes its output file in QEMU's working folder and stops QEMU
with its status. Instruction counts come from QEMU's own trace (``-d in_asm,exec,nochain``):
every translated block's instructions, times the number of times the block ran. That is an
exact count of the instructions the emulator executed, by mnemonic; QEMU does not model the
pipeline, so cycles are an estimate from the Cortex-M4 Technical Reference Manual's timings
for that mix (:func:`m4_cycles`), stated as such.
"""

from __future__ import annotations

import collections
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from verify.cross import HARNESS, Core, tool

TIMEOUT = 600.0  # s; a test image that runs longer is hung


class EmulatorError(RuntimeError):
    """QEMU failed, timed out or the image stopped with a failure status."""


def qemu() -> str:
    return tool("qemu-system-arm", "qemu-system-arm")


def run(
    core: Core,
    elf: Path,
    inputs: dict[str, bytes],
    outputs: tuple[str, ...],
    trace: Path | None = None,
) -> dict[str, bytes]:
    """Run ``elf`` on the core's board with ``inputs`` (file name -> bytes) in its working
    folder; return the named output files. ``trace`` writes QEMU's execution trace there."""
    with tempfile.TemporaryDirectory(prefix="ehs-qemu-") as work:
        for name, data in inputs.items():
            (Path(work) / name).write_bytes(data)
        cmd = [
            qemu(), "-machine", core.machine, "-cpu", core.cpu, "-nographic",
            "-monitor", "none", "-serial", "none",
            "-semihosting-config", "enable=on,target=native", "-kernel", str(elf.resolve()),
        ]  # fmt: skip
        if trace is not None:
            cmd += ["-d", "in_asm,exec,nochain", "-D", str(trace.resolve())]
        try:
            proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired as e:
            raise EmulatorError(
                f"{elf.name} on {core.machine}: no exit within {TIMEOUT:g} s"
            ) from e
        if proc.returncode != 0:
            raise EmulatorError(
                f"{elf.name} on {core.machine} exited {proc.returncode}:\n"
                f"{proc.stdout}{proc.stderr}"
            )
        missing = [n for n in outputs if not (Path(work) / n).is_file()]
        if missing:
            raise EmulatorError(f"{elf.name} wrote no {', '.join(missing)}")
        return {n: (Path(work) / n).read_bytes() for n in outputs}


_INSN = re.compile(r"^0x([0-9a-f]+):\s+[0-9a-f]{4}(?: [0-9a-f]{4})?\s+(\S+)\s*(.*)$")
_MULTI = re.compile(r"^v?(push|pop|ldm|stm)")  # multiple-register loads and stores


def _key(mnemonic: str, operands: str) -> str:
    """The mnemonic, with the register count appended for push/pop/ldm/stm: ``push{3}``."""
    if not _MULTI.match(mnemonic) or "{" not in operands:
        return mnemonic
    regs = 0
    for item in operands.split("{", 1)[1].split("}", 1)[0].split(","):
        lo, _, hi = item.strip().partition("-")
        regs += int(hi[1:]) - int(lo[1:]) + 1 if hi and lo[1:].isdigit() else 1
    return f"{mnemonic}{{{regs}}}"


def executed(trace: Path, symbols: dict[str, tuple[int, int, str]]) -> collections.Counter:
    """Instructions executed outside the test harness (``cross.HARNESS``), by :func:`_key`,
    from a QEMU trace. A translated block never spans a call, so each block is attributed to
    the function that holds its first instruction."""
    ranges = sorted((a & ~1, (a & ~1) + n, name) for name, (a, n, _) in symbols.items() if n > 0)

    def harness(pc: int) -> bool:
        return any(lo <= pc < hi and name in HARNESS for lo, hi, name in ranges)

    blocks: dict[int, list[str]] = {}
    counts: collections.Counter = collections.Counter()
    current: list[str] | None = None
    start = 0
    with trace.open() as f:
        for line in f:
            if line.startswith("IN:"):
                current = []
                continue
            if current is not None:
                m = _INSN.match(line)
                if m:
                    if not current:
                        start = int(m.group(1), 16)
                    current.append(_key(m.group(2), m.group(3)))
                    continue
                if current:
                    blocks[start] = [] if harness(start) else current
                current = None
            if line.startswith("Trace "):
                pc = int(line.split("[", 1)[1].split("/")[1], 16)
                counts.update(blocks.get(pc, ()))
    return counts


# Cortex-M4 cycles by mnemonic (ARM DDI 0439B, Table 3-1; FPU: Table 7-1). Stated choices
# where the manual gives a range: every branch 1 + P with P = 2 (taken or not, 3 cycles);
# loads and stores 2 (1 when pipelined behind another: errs high); SDIV/UDIV 12 (2..12).
_CC = "eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le"
_M4_CYCLES = (
    (re.compile(r"^v(div|sqrt)$"), 14),
    (re.compile(r"^v(fma|fms|fnma|fnms|mla|mls|nmla|nmls)$"), 3),
    (re.compile(r"^v(ldr|str)$"), 2),
    (re.compile(r"^(ldr|str)"), 2),
    (re.compile(rf"^(b|bl|blx|bx|cbz|cbnz|tbb|tbh|b({_CC}))$"), 3),
    (re.compile(r"^[su]div$"), 12),
)


def m4_cycles(mix: collections.Counter) -> float:
    """Estimated Cortex-M4 cycles of an instruction mix (:func:`executed`'s keys). Multiple
    loads and stores take 1 + N; everything not in the table takes 1."""
    total = 0.0
    for key, n in mix.items():
        stem = key.split(".")[0].split("{")[0]
        if "{" in key:
            cycles = 1 + int(key.split("{")[1].rstrip("}"))
        else:
            cycles = next((c for rx, c in _M4_CYCLES if rx.search(stem)), 1)
        total += cycles * n
    return total


@dataclass(frozen=True)
class StepCost:
    """Instructions (and the M4 cycle estimate) per controller step on the emulator."""

    instructions: float
    cycles_estimate: float
    mix: dict[str, float]  # mnemonic -> executions per step
    steps: int  # steps over which it was averaged
