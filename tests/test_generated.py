"""generated/ is reproducible, compiles warning-free under gcc and clang, and each object
exports only its own prefix (the manifest's)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from codegen import emit, output
from codegen.__main__ import main as codegen_main
from conftest import GENERATED, MANIFEST, REPO, build_params, require_tool

SOURCES = sorted(MANIFEST.sources)
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion"]
# libm functions a float build may call: the single-precision ones.
FLOAT_MATH = {"expf", "sqrtf", "tanhf", "sinf", "cosf", "fabsf", "logf", "powf"}


def run(cmd: list[str]) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return proc


@pytest.mark.drift  # fails on any byte change of generated/
def test_generated_matches_the_generator_byte_for_byte(cfg):
    files = emit.render(cfg)
    present = [p.name for p in GENERATED.iterdir() if p.is_file() and p.name != output.LOCK]
    assert sorted(files) == sorted(present)  # the lock generate leaves is no output
    for name, text in files.items():
        assert (GENERATED / name).read_bytes() == text.encode(), f"{name} is stale"


def test_rendering_twice_is_identical(cfg):
    assert emit.render(cfg) == emit.render(cfg)


@pytest.mark.drift  # fails on any byte change of generated/
def test_check_command_fails_on_drift(tmp_path, capsys):
    copy = tmp_path / "generated"
    shutil.copytree(GENERATED, copy)
    config = str(REPO / "configs" / "paper.toml")
    assert codegen_main(["check", "--config", config, "--out", str(copy)]) == 0
    edited = MANIFEST.build("log").source
    with (copy / edited).open("a") as fh:
        fh.write("/* hand edit */\n")
    assert codegen_main(["check", "--config", config, "--out", str(copy)]) == 1
    assert f"{copy / edited}: differs" in capsys.readouterr().err


def test_generate_rejects_a_bad_config_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (REPO / "configs" / "paper.toml").read_text().replace("Ts = 5.0e-5", "Ts = -1.0")
    )
    out = tmp_path / "out"
    assert codegen_main(["generate", "--config", str(bad), "--out", str(out)]) == 2
    assert "controller.Ts = -1.0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("cc", ["gcc", pytest.param("clang", marks=pytest.mark.clang)])
@pytest.mark.parametrize("source", SOURCES)
def test_strict_compile(cc, source, tmp_path):
    exe = require_tool(cc)
    for opt in ("-O0", "-O2"):
        run([exe, *STRICT, opt, "-c", str(GENERATED / source), "-o", str(tmp_path / "x.o")])


def _objects(tmp_path: Path, opt: str = "-O2") -> list[Path]:
    objs = []
    for source in SOURCES:
        obj = tmp_path / source.replace(".c", ".o")
        run(["gcc", *STRICT, opt, "-c", str(GENERATED / source), "-o", str(obj)])
        objs.append(obj)
    return objs


def _exported(obj: Path) -> list[str]:
    return run(["nm", "-g", "--defined-only", str(obj)]).stdout.split()[2::3]


def test_each_object_exports_only_its_own_prefix(tmp_path):
    """A build's object only <its prefix>*, and none of a longer prefix of another build
    (<p>_f32_ starts with <p>_); the plant's and certificate's objects no controller symbol."""
    require_tool("nm")
    objects = dict(zip(SOURCES, _objects(tmp_path), strict=True))
    prefixes = [b.prefix for b in MANIFEST.builds]
    for b in MANIFEST.builds:
        names = _exported(objects[b.source])
        others = [p for p in prefixes if p != b.prefix and p.startswith(b.prefix)]
        assert names and all(n.startswith(b.prefix) for n in names), (b.source, names)
        assert not [n for n in names if any(n.startswith(p) for p in others)], (b.source, names)
    for source in (MANIFEST.plant["source"], MANIFEST.lyapunov["source"]):
        names = _exported(objects[source])
        assert names and all(n.startswith("ehs_") for n in names), (source, names)
        assert not [n for n in names if any(n.startswith(p) for p in prefixes)], (source, names)


@pytest.mark.parametrize("build", build_params(lambda b: b.real == "float"))
def test_float_build_calls_only_float_math(build, tmp_path):
    require_tool("nm")
    obj = tmp_path / "f32.o"
    run(["gcc", *STRICT, "-O0", "-c", str(GENERATED / build.source), "-o", str(obj)])
    undefined = set(run(["nm", "-u", str(obj)]).stdout.split()[1::2])
    assert undefined, "expected libm calls"
    assert undefined <= FLOAT_MATH, undefined - FLOAT_MATH


@pytest.mark.slow
def test_all_builds_link_into_one_program(tmp_path):
    """Every header of the manifest in one unit, every build initialised from its defaults:
    the program exits 1 if an init does not return its build's OK."""
    main = tmp_path / "main.c"
    builds = MANIFEST.builds
    main.write_text(
        "".join(f'#include "{h}"\n' for h in MANIFEST.headers)
        + "int main(void) {\n  int status = 0;\n"
        + "".join(
            f"  {{ {b.prefix}params_t p; {b.prefix}t c; {b.prefix}params_default(&p);\n"
            f"    status |= {b.prefix}init(&c, &p) != {b.macro}OK; }}\n"
            for b in builds
        )
        + "  return status;\n}\n"
    )
    exe = tmp_path / "main"
    run(
        [
            "gcc",
            *STRICT,
            "-I",
            str(GENERATED),
            str(main),
            *map(str, _objects(tmp_path)),
            "-lm",
            "-o",
            str(exe),
        ]
    )
    assert subprocess.run([str(exe)]).returncode == 0
