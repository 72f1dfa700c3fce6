"""The cffi build: cached by content, loud on compiler errors; `make verify` can fail."""

from __future__ import annotations

import json
import shutil

import pytest

from conftest import REPO
from verify import build
from verify.__main__ import main as verify_main

GENERATED = REPO / "generated"
CONFIG = REPO / "configs" / "paper.toml"


def test_build_is_cached_by_content(tmp_path):
    _, lib1 = build.build(GENERATED, tmp_path)
    built = sorted(p.name for p in tmp_path.iterdir())
    _, lib2 = build.build(GENERATED, tmp_path)
    assert lib2 is lib1  # same content hash: same module, nothing rebuilt
    assert sorted(p.name for p in tmp_path.iterdir()) == built


def test_changed_source_gets_a_new_module(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    _, lib_a = build.build(gen, tmp_path / "cache")
    with (gen / "ehs_ctrl.c").open("a") as fh:
        fh.write("\n/* changed */\n")
    _, lib_b = build.build(gen, tmp_path / "cache")
    assert lib_a is not lib_b
    assert len(list((tmp_path / "cache").iterdir())) == 2


def test_compile_error_carries_the_compilers_stderr(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    with (gen / "ehs_plant.c").open("a") as fh:
        fh.write("\nint broken(void) { return undeclared_symbol; }\n")
    with pytest.raises(build.BuildError, match="undeclared_symbol"):
        build.build(gen, tmp_path / "cache")


def test_missing_generated_files_are_named(tmp_path):
    with pytest.raises(build.BuildError, match=r"ehs_ctrl\.c"):
        build.build(tmp_path, tmp_path / "cache")


def report_args(tmp_path, generated, cache):
    return [
        "--points",
        "300",
        "--generated",
        str(generated),
        "--cache",
        str(cache),
        "--config",
        str(CONFIG),
        "--docs",
        str(tmp_path / "docs"),
        "--out",
        str(tmp_path / "out"),
        "--quick",
    ]


def test_verify_writes_the_report_and_passes(tmp_path, capsys, cffi_cache):
    assert verify_main(report_args(tmp_path, GENERATED, cffi_cache)) == 0
    assert "0 failed" in capsys.readouterr().out
    md = (tmp_path / "docs" / "verification.md").read_text()
    assert "| quantity | value | bound | margin | result | note |" in md
    data = json.loads((tmp_path / "out" / "verification.json").read_text())
    assert all(c["result"] in ("pass", "info") for c in data["checks"])
    assert data["lyapunov"]["a"] > 0
    assert data["ts_map"]["largest_ts"]["1"] >= data["ts_map"]["points"][0]["Ts"]
    assert data["proven_bounds"]["bounds"] and data["ablation"]
    pngs = sorted((tmp_path / "docs" / "figures").glob("*.png"))
    assert len(pngs) >= 9 and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    page = (tmp_path / "out" / "verification.html").read_text()
    assert page.count("data:image/png;base64,") == len(pngs)


def test_verify_fails_when_the_c_disagrees(tmp_path, capsys, cffi_cache):
    """A gain changed in the C by hand: the back-to-back checks must catch it."""
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = (gen / "ehs_ctrl.c").read_text()
    edited = src.replace("k[i] = p->c[i];", "k[i] = p->c[i] * 1.001;")
    assert edited != src
    (gen / "ehs_ctrl.c").write_text(edited)
    assert verify_main(report_args(tmp_path, gen, cffi_cache)) == 1
    assert "FAIL" in capsys.readouterr().out


def test_verify_refuses_a_build_from_another_config(tmp_path, capsys, cffi_cache):
    """generated/ from paper.toml verified under a config with another Ts: refused (exit 2)
    before anything runs, naming both digests."""
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.read_text().replace("Ts = 5.0e-5", "Ts = 2.5e-5"))
    args = report_args(tmp_path, GENERATED, cffi_cache)
    args[args.index("--config") + 1] = str(other)
    assert verify_main(args) == 2
    err = capsys.readouterr().err
    assert "written from another config" in err and "other.toml" in err
    assert not (tmp_path / "docs" / "verification.md").exists()
