"""generate writes all or nothing, and one writer at a time (codegen.output): a failure at any
step leaves the folder exactly as it was, with no staging or backup folder left; a folder or
link where a file goes is refused; two generates into one folder serialise."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from codegen import emit, output, scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.toml"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    """Two renders that differ in every file and in their file names (another prefix)."""
    cfg = scenario.load(PAPER)
    return emit.render(cfg), emit.render(cfg, prefix="pump_ctl")


def _counted(name: str, args) -> bool:
    """The calls a step makes: os.open only where it creates a file (rmtree opens folders)."""
    return name != "open" or bool(args[1] & os.O_CREAT)


def _calls(monkeypatch, module, name: str, fail_at: int | None) -> list[int]:
    """Count calls of module.name; raise OSError at call ``fail_at`` (1-based)."""
    real, calls = getattr(module, name), []

    def wrapped(*args, **kwargs):
        if not _counted(name, args):
            return real(*args, **kwargs)
        calls.append(1)
        if len(calls) == fail_at:
            raise OSError(5, f"injected failure of {name} call {fail_at}")
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapped)
    return calls


def _steps(tmp_path, renders, monkeypatch) -> dict[str, int]:
    """How many calls of each step a successful write of the second render makes."""
    first, second = renders
    out = tmp_path / "count" / "generated"
    output.write(first, out)
    counts = {}
    with monkeypatch.context() as m:
        for name, module in (
            ("replace", output.os),
            ("open", output.os),
            ("mkdtemp", output.tempfile),
        ):
            counts[name] = _calls(m, module, name, None)
        output.write(second, out)
    return {k: len(v) for k, v in counts.items()}


def test_a_failure_at_any_step_leaves_the_folder_as_it_was(tmp_path, renders, monkeypatch):
    first, second = renders
    steps = _steps(tmp_path, renders, monkeypatch)
    assert steps["replace"] == len(first) + len(second)  # back up (or remove) each, place
    modules = {"replace": output.os, "open": output.os, "mkdtemp": output.tempfile}
    for name, count in steps.items():
        for k in range(1, count + 1):
            parent = tmp_path / f"{name}-{k}"
            out = parent / "generated"
            output.write(first, out)
            before = _snapshot(out)
            with monkeypatch.context() as m:
                _calls(m, modules[name], name, k)
                with pytest.raises(ValueError, match=f"injected failure of {name} call {k}"):
                    output.write(second, out)
            assert _snapshot(out) == before, (name, k)
            assert [p.name for p in parent.iterdir()] == ["generated"], (name, k)  # no leftovers


def test_a_write_replaces_the_previous_files_and_removes_what_it_no_longer_writes(
    tmp_path, renders
):
    first, second = renders
    out = tmp_path / "generated"
    output.write(first, out)
    written, removed = output.write(second, out)
    assert {p.name for p in written} == set(second)
    assert {p.name for p in removed} == set(first) - set(second)
    assert set(_snapshot(out)) == {*second, output.LOCK}
    assert all((out / n).read_text() == t for n, t in second.items())


@pytest.mark.parametrize("kind", ["folder", "link"])
def test_a_folder_or_link_where_a_file_goes_is_refused_and_nothing_changes(tmp_path, renders, kind):
    first, _ = renders
    out = tmp_path / "generated"
    output.write(first, out)
    name = next(iter(first))
    (out / name).unlink()
    if kind == "folder":
        (out / name).mkdir()
        (out / name / "mine.txt").write_text("keep me")
    else:
        (out / name).symlink_to(tmp_path / "elsewhere")
    before = _snapshot(out)
    with pytest.raises(ValueError, match=f"{name} is not a regular file"):
        output.write(first, out)
    assert _snapshot(out) == before
    if kind == "folder":
        assert (out / name / "mine.txt").read_text() == "keep me"


def test_a_write_waits_for_the_lock_and_says_so(tmp_path):
    """A process holding the folder's lock keeps a write out until it lets go: after 2 s the
    writer has written nothing and said it is waiting; once released, it writes. Without the
    lock the writer (no rendering, just the write) is done in well under 2 s."""
    out = tmp_path / "generated"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from pathlib import Path; from codegen import output\n"
         "with output.locked(Path(sys.argv[1])):\n"
         "    print('held', flush=True); sys.stdin.readline()", str(out)],
        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert holder.stdout.readline().strip() == "held"
    writer = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from pathlib import Path; from codegen import output\n"
         "output.write({'a.c': 'new'}, Path(sys.argv[1])); print('done', flush=True)", str(out)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            writer.wait(timeout=2)
        assert not (out / "a.c").exists()
    finally:
        holder.communicate("go\n", timeout=30)
    stdout, stderr = writer.communicate(timeout=30)
    assert writer.returncode == 0 and stdout.strip() == "done", stderr
    assert (out / "a.c").read_text() == "new"
    assert f"waiting for another generate into {out}" in stderr


def test_an_interrupt_while_renaming_puts_every_file_back(tmp_path, monkeypatch):
    """Ctrl-C (KeyboardInterrupt) at the 5th rename: the folder holds its old files, no
    staging or backup folder is left, and the interrupt goes on."""
    out = tmp_path / "generated"
    out.mkdir()
    old = {"a.c": "old a", "b.c": "old b", output.MANIFEST: '{"files": ["a.c", "b.c"]}'}
    for name, text in old.items():
        (out / name).write_text(text)
    real_replace, calls = os.replace, []

    def interrupted(src, dst):
        calls.append(dst)
        if len(calls) == 5:
            raise KeyboardInterrupt
        real_replace(src, dst)

    monkeypatch.setattr(output.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        output.write({"a.c": "new a", "c.c": "new c", output.MANIFEST: '{"files": []}'}, out)
    monkeypatch.setattr(output.os, "replace", real_replace)
    assert len(calls) > 5  # the undo renamed too
    assert {p.name: p.read_text() for p in out.iterdir() if p.name != output.LOCK} == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated"]


@pytest.mark.slow  # three rounds of two whole generates: ~100 s
def test_two_generates_at_once_leave_one_configs_folder(tmp_path):
    """Two generates from two configs racing into one folder: one config's whole folder."""
    out = tmp_path / "generated"
    out.mkdir()
    other = tmp_path / "other.toml"
    other.write_text(PAPER.read_text().replace("Ts = 5.0e-5", "Ts = 2.5e-5"))
    for _ in range(3):
        procs = [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "codegen",
                    "generate",
                    "--config",
                    str(c),
                    "--out",
                    str(out),
                ],
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
            )
            for c in (PAPER, other)
        ]
        assert [p.wait() for p in procs] == [0, 0]
        clean = [emit.differences(scenario.load(c), out) == ([], []) for c in (PAPER, other)]
        assert clean.count(True) == 1, clean
