"""The cffi build: cached by content, loud on compiler errors; `make verify` can fail."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from codegen import emit, manifest
from conftest import GENERATED, MANIFEST, REPO
from verify import build
from verify.__main__ import main as verify_main

CONFIG = REPO / "configs" / "paper.toml"


@pytest.mark.slow
def test_build_is_cached_by_content(tmp_path):
    _, lib1 = build.build(GENERATED, tmp_path)
    built = sorted(p.name for p in tmp_path.iterdir())
    _, lib2 = build.build(GENERATED, tmp_path)
    assert lib2 is lib1  # same content hash: same module, nothing rebuilt
    assert sorted(p.name for p in tmp_path.iterdir()) == built


@pytest.mark.slow
def test_changed_source_gets_a_new_module(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    _, lib_a = build.build(gen, tmp_path / "cache")
    with (gen / MANIFEST.build("log").source).open("a") as fh:
        fh.write("\n/* changed */\n")
    _, lib_b = build.build(gen, tmp_path / "cache")
    assert lib_a is not lib_b
    assert len(list((tmp_path / "cache").glob("_ehs_*"))) == 2


def test_compile_error_carries_the_compilers_stderr(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    with (gen / "ehs_plant.c").open("a") as fh:
        fh.write("\nint broken(void) { return undeclared_symbol; }\n")
    with pytest.raises(build.BuildError, match="undeclared_symbol"):
        build.build(gen, tmp_path / "cache")


def test_a_folder_without_a_manifest_is_refused(tmp_path):
    with pytest.raises(build.BuildError, match=r"no manifest\.json"):
        build.build(tmp_path, tmp_path / "cache")


def test_missing_generated_files_are_named(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    source = manifest.load(gen).build("f32").source
    (gen / source).unlink()
    with pytest.raises(build.BuildError, match=source.replace(".", r"\.")):
        build.build(gen, tmp_path / "cache")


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
        "--out",
        str(tmp_path / "docs"),
        "--data",
        str(tmp_path / "out"),
        "--quick",
    ]


@pytest.mark.slow
@pytest.mark.drift  # the command's guard refuses any byte change of generated/
def test_verify_writes_the_report_and_passes(tmp_path, capsys, cffi_cache):
    assert verify_main(report_args(tmp_path, GENERATED, cffi_cache)) == 0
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


@pytest.mark.slow
@pytest.mark.drift  # the command's guard refuses any byte change of generated/
def test_verify_fails_when_the_c_disagrees(tmp_path, capsys, cffi_cache, monkeypatch):
    """A gain wrong in the C, as a generator bug would print it: the manifest agrees with the
    file, and rendering again would print the same bug, so the guard's re-rendering is
    replaced by its manifest check alone. The back-to-back checks must catch it."""
    monkeypatch.setattr(emit, "require_current", manifest.require)
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    m = manifest.load(gen)
    product = m.build("log")
    src = (gen / product.source).read_text()
    line = f"k[{product.macro}K_C1] = p->c[0];"
    edited = src.replace(line, line.replace("p->c[0]", "p->c[0] * 1.001"))
    assert edited != src
    (gen / product.source).write_text(edited)
    data = json.loads((gen / manifest.NAME).read_text())
    data["files"][product.source] = hashlib.sha256(edited.encode()).hexdigest()
    (gen / manifest.NAME).write_text(json.dumps(data))
    assert verify_main(report_args(tmp_path, gen, cffi_cache)) == 1
    checks = json.loads((tmp_path / "out" / "verification.json").read_text())["checks"]
    failed = {c["quantity"] for c in checks if c["result"] == "FAIL"}
    assert f"{product.prefix} vs SymPy reference, normwise error" in failed, failed


def test_verify_refuses_a_build_from_another_config(tmp_path, capsys, cffi_cache):
    """generated/ from paper.toml verified under a config with another Ts: refused (exit 2)
    before anything runs, naming both digests."""
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.read_text().replace("Ts = 5.0e-5", "Ts = 2.5e-5"))
    args = report_args(tmp_path, GENERATED, cffi_cache)
    args[args.index("--config") + 1] = str(other)
    with pytest.raises(SystemExit) as stop:
        verify_main(args)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "holds the C of paper.toml, not of" in err and "other.toml" in err
    # other.toml's own folder is generated/other/: the fix names the folder given
    assert f"python -m codegen generate --config {other} --out {GENERATED}" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "docs" / "verification.md").exists()
