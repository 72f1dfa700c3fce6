"""Bad input to the toolchain (`python -m codegen generate`): every case exits non-zero with a
message naming the field, value and rule, and leaves the output folder as it was. Nothing from
a config or the command line reaches C source unchecked."""

from __future__ import annotations

import subprocess

import pytest

from codegen import config, emit, manifest, output
from codegen.__main__ import main as codegen_main
from conftest import GENERATED, MANIFEST, REPO, require_tool

PAPER = REPO / "configs" / "paper.toml"
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion"]


def generate(*args: str) -> int:
    return codegen_main(["generate", *args])


def test_good_config_generates(tmp_path):
    out = tmp_path / "out"
    assert generate("--config", str(PAPER), "--out", str(out)) == 0
    names = sorted(p.name for p in out.iterdir() if p.name != output.LOCK)
    assert names == sorted(emit.render(config.load(PAPER)))


BAD_CONFIGS = {
    "malformed TOML": (lambda t: t.replace("[controller]", "[controller"), "malformed TOML"),
    "unknown field": (lambda t: t.replace("[controller]", "[controller]\ngain = 3"), "gain"),
    "missing field": (lambda t: t.replace("Ts = 5.0e-5", ""), "controller.Ts"),
    "wrong type": (lambda t: t.replace("Ts = 5.0e-5", 'Ts = "fast"'), "controller.Ts"),
    "out of range": (lambda t: t.replace("Ts = 5.0e-5", "Ts = -5.0e-5"), "controller.Ts"),
    "non-finite": (lambda t: t.replace("Ts = 5.0e-5", "Ts = nan"), "controller.Ts"),
}


@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_config_is_named_and_writes_nothing(case, tmp_path, capsys):
    edit, named = BAD_CONFIGS[case]
    text = PAPER.read_text()
    assert edit(text) != text, "the edit must apply"
    bad = tmp_path / "bad.toml"
    bad.write_text(edit(text))
    out = tmp_path / "out"
    assert generate("--config", str(bad), "--out", str(out)) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("name", ["bad name", "évil", "x;y", "-flag", "a\nb"])
def test_config_file_name_must_be_safe_in_c(name, tmp_path, capsys):
    bad = tmp_path / f"{name}.toml"
    bad.write_text(PAPER.read_text())
    assert generate("--config", str(bad), "--out", str(tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert f"name = {name!r}" in err and "printed into the generated C" in err


@pytest.mark.parametrize(
    "prefix",
    ["1ctl", "my-ctl", "_ctl", "", "ctl name", "ctl*/", "abcdefghijkl", "ctl\n", "ehs_plant",
     "ehs_lyapunov_x"],
)  # fmt: skip
def test_prefix_must_be_a_short_c_identifier(prefix, tmp_path, capsys):
    out = tmp_path / "out"
    assert generate("--config", str(PAPER), "--out", str(out), "--prefix", prefix) == 2
    err = capsys.readouterr().err
    assert f"prefix = {prefix!r}" in err
    assert any(rule in err for rule in ("C identifier", "31 significant characters",
                                        "plant or certificate"))  # fmt: skip
    assert not out.exists()


@pytest.mark.slow
def test_a_custom_prefix_builds_and_links_beside_the_default(tmp_path):
    gcc = require_tool("gcc")
    nm = require_tool("nm")
    out = tmp_path / "pump"
    assert generate("--config", str(PAPER), "--out", str(out), "--prefix", "pump_ctl") == 0
    pump = manifest.load(out)
    assert [b.role for b in pump.builds] == [b.role for b in MANIFEST.builds]
    assert [b.prefix for b in pump.builds] == ["pump_ctl_", "pump_ctl_f32_", "pump_ctl_quad_"]
    objs = []
    for b in pump.builds:
        obj = tmp_path / b.source.replace(".c", ".o")
        subprocess.run([gcc, *STRICT, "-O2", "-c", str(out / b.source), "-o", str(obj)],
                       check=True)  # fmt: skip
        names = subprocess.run([nm, "-g", "--defined-only", str(obj)], capture_output=True,
                               text=True, check=True).stdout.split()[2::3]  # fmt: skip
        assert names and all(n.startswith(b.prefix) for n in names), names
        objs.append(obj)
    ours, theirs = MANIFEST.build("log"), pump.build("log")
    default = tmp_path / "default.o"
    subprocess.run([gcc, *STRICT, "-c", str(GENERATED / ours.source), "-o", str(default)],
                   check=True)  # fmt: skip
    main = tmp_path / "main.c"
    main.write_text(
        f'#include "{ours.header}"\n#include "{theirs.header}"\n'
        "int main(void) {\n"
        f"  {ours.prefix}params_t p; {ours.prefix}t c; {theirs.prefix}params_t q;"
        f" {theirs.prefix}t d;\n"
        f"  {ours.prefix}params_default(&p); {theirs.prefix}params_default(&q);\n"
        f"  return ({ours.prefix}init(&c, &p) != {ours.macro}OK)"
        f" | ({theirs.prefix}init(&d, &q) != {theirs.macro}OK);\n"
        "}\n"
    )
    exe = tmp_path / "main"
    subprocess.run([gcc, *STRICT, "-I", str(out), "-I", str(GENERATED), str(main),
                    *map(str, objs), str(default), "-lm", "-o", str(exe)], check=True)  # fmt: skip
    assert subprocess.run([str(exe)]).returncode == 0


def test_an_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    blocker = tmp_path / "generated"
    blocker.write_text("not a folder")
    assert generate("--config", str(PAPER), "--out", str(blocker)) == 2
    assert f"output folder {str(blocker)!r}: is a file, not a folder" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder"
    assert generate("--config", str(PAPER), "--out", str(blocker / "sub")) == 2
    assert "cannot create it" in capsys.readouterr().err


def test_a_failed_write_leaves_the_previous_files_intact(tmp_path, monkeypatch, capsys):
    out = tmp_path / "generated"
    assert generate("--config", str(PAPER), "--out", str(out)) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # a different config, so that every file would change; the disk fills at the 4th file
    other = tmp_path / "other.toml"
    other.write_text(PAPER.read_text().replace("Ts = 5.0e-5", "Ts = 2.5e-5"))
    real_fdopen = output.os.fdopen
    calls = []

    class FullDisk:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, text):
            raise OSError(28, "No space left on device")

    def fdopen(fd, *args, **kwargs):  # the disk fills while the 4th file is written
        calls.append(1)
        fh = real_fdopen(fd, *args, **kwargs)
        return FullDisk(fh) if len(calls) == 4 else fh

    monkeypatch.setattr(output.os, "fdopen", fdopen)
    assert generate("--config", str(other), "--out", str(out)) == 2
    assert "No space left on device" in capsys.readouterr().err
    # no temp files either (the lock file, empty, stays)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated", "other.toml"]


def test_help_names_each_default_once(capsys):
    """An option whose help says its default, or whose None default the help explains, gets no
    second "(default: None)"; the others keep argparse's "(default: ...)"."""
    from verify import soak

    with pytest.raises(SystemExit):
        soak.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: None)" not in text and "default: generated/ for" in text
    assert "samples per build (default: 100000000)" in text
