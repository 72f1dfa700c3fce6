"""Cross-compile the generated controller and the test images for Cortex-M (arm-none-eabi-gcc).

Two cores: a Cortex-M4F (single-precision FPU, hard-float ABI) and a Cortex-M3 (no FPU),
each with the double and the float build of the controller. Objects are compiled with the
same strict warnings as the host builds plus ``-fstack-usage -fcallgraph-info=su``, so the
stack of every function we compiled and the calls between them are known; the linked images
are read back with ``nm`` and ``size`` (what is in the image, not what we meant to put there).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from codegen import manifest
from codegen.manifest import BuildEntry
from verify import binding

FIRMWARE_SRC = Path(__file__).with_name("csrc") / "firmware"
SIM_SRC = Path(__file__).with_name("csrc")  # ehs_sim_impl.h: the closed loop the host runs too

STRICT = (
    "-std=c99",
    "-pedantic",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wdouble-promotion",
    "-O2",
    "-ffunction-sections",
    "-fdata-sections",
)
# Functions of the test harness (start-up, semihosting, the replay and closed loops): excluded
# when instructions are attributed to the controller. Not memcpy/memset: the runtime calls them.
HARNESS = frozenset(
    {
        "main",
        "reset_handler",
        "fault_handler",
        "strlen",
        "loop_run_model",
        "sim_rk4",
        "sim_steps",
        "sim_measure",
    }
    | {f"sh_{n}" for n in ("open", "read", "write", "close", "puts", "exit", "call")}
)
HEAP = ("malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_sbrk", "_sbrk_r")


class ToolMissing(RuntimeError):
    """A command-line tool is not installed; the message names it and the package."""


class CrossError(RuntimeError):
    """A cross compile or link failed; the message carries the compiler's stderr."""


@dataclass(frozen=True)
class Core:
    """A Cortex-M core: compiler flags and the QEMU board that emulates it."""

    name: str
    cflags: tuple[str, ...]
    machine: str  # qemu-system-arm -machine
    cpu: str  # qemu-system-arm -cpu
    fpu: bool  # single-precision FPU present


CORES = {
    "cortex-m4f": Core(
        "cortex-m4f",
        ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"),
        "mps2-an386",
        "cortex-m4",
        True,
    ),
    "cortex-m3": Core(
        "cortex-m3",
        ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
        "mps2-an385",
        "cortex-m3",
        False,
    ),
}

# The firmware images' builds: name -> (its role in generated/manifest.json, the define that
# selects it in ctrl_build.h).
BUILDS = {"double": ("log", ()), "float": ("f32", ("-DEHS_FW_F32",))}


def firmware_build(generated: Path, name: str) -> tuple[BuildEntry, tuple[str, ...]]:
    """The manifest's entry of firmware build ``name`` and the defines that select it."""
    role, defines = BUILDS[name]
    return manifest.load(generated).build(role), defines


def tool(name: str, package: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise ToolMissing(f"{name} not found on PATH: install Debian's {package} (.ci/run does)")
    return path


@dataclass(frozen=True)
class Toolchain:
    gcc: str
    nm: str
    size: str

    @classmethod
    def find(cls) -> Toolchain:
        pkg = "gcc-arm-none-eabi and libnewlib-arm-none-eabi"
        return cls(
            tool("arm-none-eabi-gcc", pkg),
            tool("arm-none-eabi-nm", "binutils-arm-none-eabi"),
            tool("arm-none-eabi-size", "binutils-arm-none-eabi"),
        )

    def version(self) -> str:
        out = subprocess.run([self.gcc, "--version"], capture_output=True, text=True).stdout
        return out.splitlines()[0]

    def _run(self, cmd: list[str], what: str) -> str:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CrossError(f"{what} failed ({' '.join(cmd)}):\n{proc.stderr}")
        return proc.stdout

    def compile(self, core: Core, src: Path, out_dir: Path, generated: Path, defines=()) -> Path:
        """Compile one source to ``out_dir/<stem>.o`` (and its .su and .ci beside it)."""
        out_dir.mkdir(parents=True, exist_ok=True)
        obj = out_dir / f"{src.stem}.o"
        cmd = [
            self.gcc, *core.cflags, *STRICT, "-fstack-usage", "-fcallgraph-info=su", *defines,
            "-I", str(generated), "-I", str(binding.include_dir(generated, out_dir)),
            "-I", str(FIRMWARE_SRC), "-I", str(SIM_SRC), "-c", str(src), "-o", str(obj),
        ]  # fmt: skip
        self._run(cmd, f"arm-none-eabi-gcc ({core.name}) {src.name}")
        return obj

    def link(self, core: Core, objects: list[Path], elf: Path) -> Path:
        """Link a bare-metal image for QEMU's mps2 board (newlib-nano's libc and libm)."""
        cmd = [
            self.gcc, *core.cflags, "-nostartfiles", "--specs=nano.specs",
            "-T", str(FIRMWARE_SRC / "mps2.ld"), "-Wl,--gc-sections", "-Wl,--fatal-warnings",
            f"-Wl,-Map={elf.with_suffix('.map')}", *map(str, objects), "-lm", "-o", str(elf),
        ]  # fmt: skip
        self._run(cmd, f"linking {elf.name} ({core.name})")
        return elf

    def sections(self, path: Path) -> dict[str, int]:
        """.text (code and read-only data), .data and .bss in bytes, from ``size -A``."""
        sizes = {"text": 0, "data": 0, "bss": 0}
        for line in self._run([self.size, "-A", str(path)], "size").splitlines():
            parts = line.split()
            if len(parts) < 2 or not parts[1].isdigit():
                continue
            name, n = parts[0], int(parts[1])
            if name.startswith((".text", ".rodata", ".ARM.exidx")):
                sizes["text"] += n
            elif name.startswith(".data"):
                sizes["data"] += n
            elif name.startswith(".bss") or name == "COMMON":
                sizes["bss"] += n
        return sizes

    def symbols(self, path: Path) -> dict[str, tuple[int, int, str]]:
        """Symbols defined in an image or object: name -> (address, size, nm type letter)."""
        out = self._run([self.nm, "-S", "--defined-only", str(path)], "nm")
        table = {}
        for line in out.splitlines():
            parts = line.split()
            if len(parts) == 4:
                table[parts[3]] = (int(parts[0], 16), int(parts[1], 16), parts[2])
            elif len(parts) == 3:
                table.setdefault(parts[2], (int(parts[0], 16), 0, parts[1]))
        return table

    def undefined(self, obj: Path) -> list[str]:
        """Symbols an object needs from elsewhere (libm, libgcc, libc)."""
        out = self._run([self.nm, "-u", str(obj)], "nm -u")
        return sorted(line.split()[-1] for line in out.splitlines() if line.strip())

    def libm_symbols(self, core: Core) -> set[str]:
        """Global symbols defined by the libm that this core's link uses."""
        libm = self._run([self.gcc, *core.cflags, "-print-file-name=libm.a"], "libm").strip()
        out = subprocess.run(
            [self.nm, "-g", "--defined-only", libm], capture_output=True, text=True
        ).stdout
        return {p.split()[-1] for p in out.splitlines() if len(p.split()) == 3}


def double_arithmetic(symbols, libm: set[str]) -> list[str]:
    """Symbols of an image that do double-precision work: libgcc's soft-double routines
    (EABI ``__aeabi_d*``, ``__aeabi_f2d``, ``__aeabi_i2d``, ... and their GNU names ``__adddf3``,
    ``__extendsfdf2``, ``__floatsidf``, ...) and double libm functions, i.e. libm symbols whose
    float twin ``<name>f`` is in libm too (``exp`` beside ``expf``)."""
    return sorted(
        s
        for s in symbols
        if s.startswith("__aeabi_d")
        or re.fullmatch(r"__aeabi_u?[fil]2d|__aeabi_ul2d|__\w*df\d?", s)
        or (s in libm and f"{s}f" in libm)
    )


def heap_symbols(symbols) -> list[str]:
    return sorted(s for s in symbols if s in HEAP)


# ---- stack --------------------------------------------------------------------------------

_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_BYTES = re.compile(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)")


@dataclass(frozen=True)
class StackBound:
    """Worst-case stack of a call tree from GCC's call-graph files, over the functions we
    compiled; ``external`` are callees GCC has no figures for (libm, libgcc, libc)."""

    root: str
    bytes: int
    path: tuple[str, ...]
    external: tuple[str, ...]
    bounded: bool  # False if some frame is dynamic (variable-length) or the graph has a cycle


def stack_bound(ci_files: list[Path], root: str) -> StackBound:
    frames: dict[str, int | None] = {}
    calls: dict[str, set[str]] = {}
    static = True
    for ci in ci_files:
        text = ci.read_text()
        for name, label in _NODE.findall(text):
            m = _BYTES.search(label)
            if m:
                frames[name] = int(m.group(1))
                static &= m.group(2) == "static"
            else:
                frames.setdefault(name, None)
        for src, dst in _EDGE.findall(text):
            calls.setdefault(src, set()).add(dst)
    if frames.get(root) is None:
        raise CrossError(f"{root}: not among the compiled functions of {ci_files}")
    external: set[str] = set()
    acyclic = True

    def worst(fn: str, seen: tuple[str, ...]) -> tuple[int, tuple[str, ...]]:
        nonlocal acyclic
        own = frames.get(fn)
        if own is None:
            external.add(fn)
            return 0, ()
        best, best_path = 0, ()
        for callee in sorted(calls.get(fn, ())):
            if callee in seen:
                acyclic = False
                continue
            n, p = worst(callee, (*seen, callee))
            if n > best:
                best, best_path = n, p
        return own + best, (fn, *best_path)

    total, path = worst(root, (root,))
    return StackBound(root, total, path, tuple(sorted(external)), static and acyclic)
