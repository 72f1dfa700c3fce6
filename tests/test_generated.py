"""generated/ is reproducible, compiles warning-free under gcc and clang, exports only ehs_*."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from codegen import emit
from codegen.__main__ import main as codegen_main
from conftest import REPO, require_tool

GENERATED = REPO / "generated"
SOURCES = sorted(p.name for p in GENERATED.glob("*.c"))
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion"]
# libm functions a float build may call: the single-precision ones.
FLOAT_MATH = {"expf", "sqrtf", "tanhf", "sinf", "cosf", "fabsf", "logf", "powf"}


def run(cmd: list[str]) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return proc


def test_generated_matches_the_generator_byte_for_byte(cfg):
    files = emit.render(cfg)
    assert sorted(files) == sorted(p.name for p in GENERATED.iterdir() if p.is_file())
    for name, text in files.items():
        assert (GENERATED / name).read_bytes() == text.encode(), f"{name} is stale"


def test_rendering_twice_is_identical(cfg):
    assert emit.render(cfg) == emit.render(cfg)


def test_check_command_fails_on_drift(tmp_path, capsys):
    copy = tmp_path / "generated"
    shutil.copytree(GENERATED, copy)
    config = str(REPO / "configs" / "paper.toml")
    assert codegen_main(["check", "--config", config, "--out", str(copy)]) == 0
    with (copy / "ehs_ctrl.c").open("a") as fh:
        fh.write("/* hand edit */\n")
    assert codegen_main(["check", "--config", config, "--out", str(copy)]) == 1
    assert "ehs_ctrl.c" in capsys.readouterr().err


def test_generate_rejects_a_bad_config_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (REPO / "configs" / "paper.toml").read_text().replace("Ts = 5.0e-5", "Ts = -1.0")
    )
    out = tmp_path / "out"
    assert codegen_main(["generate", "--config", str(bad), "--out", str(out)]) == 2
    assert "controller.Ts = -1.0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("cc", ["gcc", "clang"])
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


def test_only_ehs_symbols_are_exported(tmp_path):
    require_tool("nm")
    for obj in _objects(tmp_path):
        names = run(["nm", "-g", "--defined-only", str(obj)]).stdout.split()[2::3]
        assert names, obj.name
        assert all(n.startswith("ehs_") for n in names), (obj.name, names)


def test_float_build_calls_only_float_math(tmp_path):
    require_tool("nm")
    obj = tmp_path / "f32.o"
    run(["gcc", *STRICT, "-O0", "-c", str(GENERATED / "ehs_ctrl_f32.c"), "-o", str(obj)])
    undefined = set(run(["nm", "-u", str(obj)]).stdout.split()[1::2])
    assert undefined, "expected libm calls"
    assert undefined <= FLOAT_MATH, undefined - FLOAT_MATH


def test_all_builds_link_into_one_program(tmp_path):
    main = tmp_path / "main.c"
    main.write_text(
        '#include "ehs_ctrl.h"\n#include "ehs_ctrl_f32.h"\n#include "ehs_ctrl_quad.h"\n'
        '#include "ehs_plant.h"\n'
        "int main(void) {\n"
        "  ehs_ctrl_params_t p; ehs_ctrl_t c; ehs_ctrl_f32_params_t pf; ehs_ctrl_f32_t cf;\n"
        "  ehs_ctrl_quad_params_t pq; ehs_ctrl_quad_t cq;\n"
        "  ehs_ctrl_params_default(&p); ehs_ctrl_f32_params_default(&pf);\n"
        "  ehs_ctrl_quad_params_default(&pq);\n"
        "  return ehs_ctrl_init(&c, &p) | ehs_ctrl_f32_init(&cf, &pf)\n"
        "         | ehs_ctrl_quad_init(&cq, &pq);\n"
        "}\n"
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
