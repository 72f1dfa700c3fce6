"""Build generated/ (plus the C simulator) into a cffi extension outside the source tree.

What to build comes from generated/manifest.json (its files, and the binding header that
names the builds by role for verify's C). The extension is cached by a hash of everything
that goes into it (sources, declarations, flags, cffi and Python versions); its module name
carries the hash, so two different builds can be loaded into one process. A failed compile
raises :class:`BuildError` with the compiler's stderr.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import cffi

from codegen import manifest as manifest_mod
from codegen.manifest import Manifest
from verify import binding

CSRC = Path(__file__).with_name("csrc")
OWN = ("ehs_sim", "ehs_lyap_batch", "ehs_bench")  # verify/csrc: simulator, certificate, timing loop
CFLAGS = ("-std=c99", "-O2")
# EHS_SANITIZE=address,undefined builds the extension under those sanitizers (tests/
# test_sanitizers.py runs the C-heavy tests so, with the runtime preloaded into Python).
SANITIZE_ENV = "EHS_SANITIZE"


def sanitize_flags() -> tuple[str, ...]:
    kinds = os.environ.get(SANITIZE_ENV, "").strip()
    if not kinds:
        return ()
    return (f"-fsanitize={kinds}", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")


class BuildError(RuntimeError):
    """The C did not compile; the message carries the compiler's stderr."""


def default_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ehs-blf-codegen"


def compiler() -> str:
    cc = os.environ.get("CC") or (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found (set CC)")
    return cc


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{what} failed ({' '.join(cmd)}):\n{proc.stderr}")


def declarations(generated: Path, m: Manifest, include: Path) -> str:
    """cffi cdef text: the public headers run through the preprocessor (no #-lines left)."""
    umbrella = "".join(f'#include "{n}"\n' for n in (*m.headers, *(f"{o}.h" for o in OWN)))
    proc = subprocess.run(
        [compiler(), "-E", "-P", "-I", str(generated), "-I", str(include), "-I", str(CSRC), "-"],
        input=umbrella,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise BuildError(f"preprocessing the headers failed:\n{proc.stderr}")
    return proc.stdout


def _fingerprint(generated: Path, m: Manifest, include: Path, cdef: str) -> str:
    h = hashlib.sha256()
    files = [*(generated / n for n in (*m.headers, *m.sources)), *CSRC.glob("*.[ch]")]
    for path in sorted([*files, include / binding.NAME]):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(cdef.encode())
    version = subprocess.run([compiler(), "--version"], capture_output=True, text=True).stdout
    h.update(
        repr(
            (CFLAGS, sanitize_flags(), cffi.__version__, sys.version, compiler(), version)
        ).encode()
    )
    return h.hexdigest()[:16]


def build(generated: str | Path = "generated", cache: str | Path | None = None):
    """Compile and load the extension; returns ``(ffi, lib)``.

    Parameters
    ----------
    generated : path
        Folder holding the generated C (default ``generated/``).
    cache : path, optional
        Folder for build products (default ``$XDG_CACHE_HOME/ehs-blf-codegen``). Tests pass a
        pytest temporary folder.
    """
    generated = Path(generated).resolve()
    try:
        m = manifest_mod.load(generated)
    except manifest_mod.StaleError as e:
        raise BuildError(str(e)) from None
    missing = [n for n in (*m.headers, *m.sources) if not (generated / n).is_file()]
    if missing:
        raise BuildError(f"{generated}: missing {', '.join(missing)}; run `make generate`")
    cache = Path(cache or default_cache())
    include = binding.write(m, cache)
    cdef = declarations(generated, m, include)
    tag = _fingerprint(generated, m, include, cdef)
    name = f"_ehs_{tag}"
    out = cache / name
    so = next(out.glob(f"{name}*.so"), None) if out.is_dir() else None
    if so is None:
        out.mkdir(parents=True, exist_ok=True)
        sources = [*(generated / n for n in m.sources), *(CSRC / f"{o}.c" for o in OWN)]
        for src in sources:  # compile once on our own to report the compiler's own words
            _run(
                [
                    compiler(),
                    *CFLAGS,
                    *sanitize_flags(),
                    "-Wall",
                    "-I",
                    str(generated),
                    "-I",
                    str(include),
                    "-I",
                    str(CSRC),
                    "-c",
                    str(src),
                    "-o",
                    os.devnull,
                ],
                f"compiling {src.name}",
            )
        ffi = cffi.FFI()
        ffi.cdef(cdef)
        ffi.set_source(
            name,
            "".join(f'#include "{n}"\n' for n in (*m.headers, *(f"{o}.h" for o in OWN))),
            sources=[str(s) for s in sources],
            include_dirs=[str(generated), str(include), str(CSRC)],
            extra_compile_args=[*CFLAGS, *sanitize_flags()],
            extra_link_args=list(sanitize_flags()),
            libraries=["m"],
        )
        try:
            so = Path(ffi.compile(tmpdir=str(out), verbose=False))
        except Exception as e:  # cffi wraps distutils' errors in its own types
            raise BuildError(f"cffi build of {name} failed: {e}") from e
    spec = importlib.util.spec_from_file_location(
        name, so, loader=importlib.machinery.ExtensionFileLoader(name, str(so))
    )
    module = sys.modules.get(name)
    if module is None:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    _MANIFESTS[id(module.lib)] = (module.lib, m)
    return module.ffi, module.lib


_MANIFESTS: dict[int, tuple[object, Manifest]] = {}


def manifest_of(lib) -> Manifest:
    """The manifest of the generated/ a loaded extension was built from."""
    try:
        return _MANIFESTS[id(lib)][1]
    except KeyError:
        raise ValueError("not an extension loaded by verify.build.build") from None


@functools.cache
def shared(generated: str, cache: str):
    """:func:`build`, once per process: what a worker of an executor calls for each run (the
    parent builds first, so that the workers only load)."""
    return build(generated, cache)
