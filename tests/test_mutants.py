"""Mutation testing (verify/mutants.py, `make mutants`): the catalogue has at least 25 mutants
of every committed config's double and float build, each applies and compiles; the suite,
pointed at a mutated copy through EHS_TEST_GENERATED, fails where the intact copy passes; and
the runner's subset (CI's: a few mutants of every class against the fastest killing test
files) is killed, the intact copy is not, and a mutant nothing kills fails the run unless it is
justified as equivalent."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib

import pytest

from codegen import manifest, scenario
from conftest import GENERATED, REPO, require_tool
from verify import mutants

CONFIGS = {
    "paper": GENERATED,
    "dc_motor": REPO / "generated" / "dc_motor",
    "flexible_joint": REPO / "generated" / "flexible_joint",
}
ROLES = ["log", "f32"]  # the double and the float build of the barrier controller


@pytest.mark.parametrize("role", ROLES)
@pytest.mark.parametrize("name", list(CONFIGS))
def test_the_catalogue_has_25_mutants_of_every_class(name, role):
    cat = mutants.catalogue(CONFIGS[name], (role,))
    assert len(cat) >= 25, len(cat)
    assert len({m.name for m in cat}) == len(cat)
    kinds = [m.kind for m in cat]
    # a kernel without a comparison (the chains' gains do not read sign_u) has no such mutant
    compares = re.search(r"= \(w\d+ [<>=!]=? ", _kernel(CONFIGS[name], role)) is not None
    assert set(kinds) == set(mutants.CLASSES) - ({mutants.COMPARISON} if not compares else set())
    assert kinds.count(mutants.DEFECT) == 9  # the nine planted defects of issue 14
    assert kinds.count(mutants.OPERATOR) >= 5 and kinds.count(mutants.CONSTANT) >= 4
    assert all(m.role == role for m in cat)
    names = {m.name for m in cat}
    if name == "paper":  # the EHS: its sign(u) comparisons and its pressure check
        assert kinds.count(mutants.COMPARISON) >= 4
        assert {"domain-threshold-halved", "domain-check-inclusive"} <= names
        assert [m.name for m in cat if m.equivalent] == [
            m.name for m in cat if m.kind == mutants.COMPARISON and "-lt-for-le" in m.name
        ]
    else:
        assert not any(n.startswith("domain-") for n in names) and not any(
            m.equivalent for m in cat
        )


def _kernel(folder, role: str) -> str:
    text = (folder / manifest.load(folder).build(role).source).read_text()
    start, end = mutants._kernel_span(text)
    return text[start:end]


@pytest.mark.slow
@pytest.mark.parametrize("role", ROLES)
@pytest.mark.parametrize("name", list(CONFIGS))
def test_every_mutant_applies_changes_its_source_only_and_compiles(name, role, tmp_path):
    folder = CONFIGS[name]
    source = manifest.load(folder).build(role).source
    original = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}

    def check(m: mutants.Mutant) -> str | None:
        out = mutants.apply(folder, m, tmp_path / m.name)
        files = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
        changed = sorted(n for n in files if files[n] != original[n])
        if changed != [source]:
            return f"{m.name} changed {changed}"
        return mutants.compile_check(out, source, tmp_path / f"{m.name}.o")

    with cf.ThreadPoolExecutor(os.cpu_count()) as ex:
        problems = [p for p in ex.map(check, mutants.catalogue(folder, (role,))) if p]
    assert not problems, "\n".join(problems)


def test_a_mutant_refuses_a_source_without_its_anchor():
    m = mutants.by_name(GENERATED, "nan-as-domain")
    text = (GENERATED / manifest.load(GENERATED).build("log").source).read_text()
    assert m.change(text) != text
    with pytest.raises(mutants.AnchorError, match="occurs 0 times"):
        m.change(text.replace("ERR_NONFINITE;", "ERR_NONFINITE ;"))


def test_the_mutation_run_deselects_what_make_test_fast_does_and_the_drift_checks():
    make = (REPO / "Makefile").read_text()
    fast = re.search(r"^FAST := (.*?[^\\])$", make, re.M | re.S).group(1)
    fast = " ".join(fast.replace("\\\n", " ").split())
    assert mutants.MARKERS == fast.replace("not slow and", "not slow and not drift and", 1)
    registered = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["pytest"]
    names = {m.split(":")[0] for m in registered["ini_options"]["markers"]}
    assert set(re.findall(r"not (\w+)", mutants.MARKERS)) == names


def test_the_suite_puts_the_killing_files_first_and_leaves_this_file_out():
    files = mutants.suite_files()
    assert [f.name for f in files[:2]] == list(mutants.FIRST_TESTS)
    assert "test_mutants.py" not in {f.name for f in files}
    assert len(files) == len(set(files)) == len(list((REPO / "tests").glob("test_*.py"))) - 1
    assert [f.name for f in mutants.suite_files(quick=True)] == list(mutants.QUICK_TESTS)
    first, rest = mutants.suite_stages()
    assert [*first, *rest] == files and len(first) == len(mutants.FIRST_TESTS)
    assert mutants.suite_stages(quick=True) == [mutants.suite_files(quick=True)]


def test_the_quick_subset_covers_every_class():
    chosen = mutants.select(mutants.catalogue(GENERATED), None, quick=True)
    assert {m.kind for m in chosen} == set(mutants.CLASSES)
    assert 4 <= len(chosen) <= 8
    with pytest.raises(ValueError, match="no mutant nope"):
        mutants.select(mutants.catalogue(GENERATED), ["nope"], quick=False)


@pytest.mark.slow
def test_the_suite_pointed_at_a_mutated_copy_fails_where_the_intact_copy_passes(tmp_path):
    """EHS_TEST_GENERATED (tests/conftest.py) takes the suite to another folder, past the
    byte-for-byte guard: tests/test_faults.py passes on an intact copy and fails on one whose
    barrier violation is returned as OK."""
    intact = tmp_path / "intact"
    mutants.apply(GENERATED, mutants.by_name(GENERATED, "barrier-as-ok"), tmp_path / "mutant")
    shutil.copytree(GENERATED, intact)
    files = [[REPO / "tests" / "test_faults.py"]]
    passed = mutants.run_tests(intact, files, tmp_path / "run-intact")
    assert passed.killed is False and passed.error is None, passed.log
    failed = mutants.run_tests(tmp_path / "mutant", files, tmp_path / "run-mutant")
    assert failed.killed is True and failed.error is None, failed.log
    assert failed.detail.startswith("tests/test_faults.py::"), failed.detail
    # a copy whose manifest cannot be read stops the session: an error of the run, no kill
    (intact / manifest.NAME).write_text("{")
    broken = mutants.run_tests(intact, files, tmp_path / "run-broken")
    assert broken.killed is None and broken.error.startswith("pytest exited"), broken.log


def comment_only(role: str) -> mutants.Mutant:
    """A mutant no test can kill: it changes a comment of the runtime."""

    def change(text: str) -> str:
        return text.replace("/* ---- runtime ----", "/* ---- runtime  ----")

    return mutants.Mutant("comment-only", mutants.RUNTIME, "a comment of the runtime changed",
                          role, change)  # fmt: skip


SCENARIO = ["--config", str(REPO / "configs" / "paper.toml"), "--generated", str(GENERATED)]


@pytest.mark.slow
def test_the_runner_kills_a_subset_of_every_class_and_fails_on_an_unjustified_survivor(
    tmp_path, monkeypatch, capsys
):
    """CI's subset of `make mutants`: one mutant of each class against tests/test_faults.py
    and tests/test_kernel.py (the intact copy passes them: the check can fail), and a mutant
    that changes only a comment, which survives and fails the run until it is justified."""
    cat = mutants.catalogue(GENERATED)
    pick = [next(m for m in cat if m.kind == k and not m.equivalent).name for k in mutants.CLASSES]
    real = mutants.catalogue
    monkeypatch.setattr(mutants, "catalogue", lambda g, roles=("log",): [*real(g, roles),
                        comment_only(roles[0])])  # fmt: skip
    out = tmp_path / "out"
    args = [*SCENARIO, "--quick", "--no-fuzz", "--out", str(out), "--data", str(out),
            "--only", *pick, "comment-only"]  # fmt: skip
    assert mutants.main(args) == 1
    err = capsys.readouterr().err
    assert "FAILED: comment-only: SURVIVED" in err and err.count("FAILED:") == 1, err
    data = json.loads((out / "mutants.json").read_text())
    assert data["baseline"]["verdict"] == "passed"  # the intact copy: nothing failed
    assert data["baseline"]["tests"]["killed"] is False
    verdicts = {m["name"]: m["verdict"] for m in data["mutants"]}
    assert verdicts == {**dict.fromkeys(pick, "killed"), "comment-only": "SURVIVED"}
    assert all(m["tests"]["detail"].startswith("tests/test_") for m in data["mutants"][:-1])
    text = (out / "mutants.md").read_text()
    assert "`comment-only` (runtime: a comment of the runtime changed): **SURVIVED**" in text
    assert "| all | 6 | 5/6 (83 %) | - | 5/6 (83 %) | 0 | 1 | 0 |" in text

    justified = dataclasses.replace(comment_only("log"), equivalent="it changes a comment")
    monkeypatch.setattr(mutants, "catalogue", lambda g, roles=("log",): [justified])
    args = [*SCENARIO, "--quick", "--no-fuzz", "--out", str(out), "--data", str(out),
            "--only", "comment-only"]  # fmt: skip
    assert mutants.main(args) == 0
    text = (out / "mutants.md").read_text()
    assert "**equivalent**. it changes a comment" in text


@pytest.mark.slow
@pytest.mark.clang
def test_the_fuzz_target_kills_a_planted_defect_and_spares_the_intact_copy(tmp_path):
    require_tool("clang")
    cfg = scenario.load(REPO / "configs" / "paper.toml")
    m = mutants.by_name(GENERATED, "barrier-as-ok")
    folder = mutants.apply(GENERATED, m, tmp_path / "mutant")
    killed = mutants.run_fuzz(folder, "log", cfg, 20, tmp_path / "fuzz-mutant")
    assert killed.killed is True and killed.error is None, killed
    intact = mutants.run_fuzz(GENERATED, "log", cfg, 2, tmp_path / "fuzz-intact")
    assert intact.killed is False and intact.error is None, intact


def outcome(tests: bool | None, fuzz: bool | None, equivalent: str | None = None, kind="runtime"):
    verdict = {None: mutants.NOT_RUN, True: mutants.Verdict(True, 1.0, "t"),
               False: mutants.Verdict(False, 1.0, "t")}  # fmt: skip
    return mutants.Outcome("m", kind, "w", "log", equivalent, verdict[tests], verdict[fuzz])


def test_verdicts_and_rates():
    assert outcome(True, False).verdict == outcome(None, True).verdict == "killed"
    assert outcome(False, False).verdict == "SURVIVED"
    assert outcome(False, None, "same code").verdict == "equivalent"
    assert outcome(True, None, "wrongly").verdict.startswith("killed (listed as equivalent")
    assert outcome(False, False, kind="baseline").verdict == "passed"
    assert outcome(False, True, kind="baseline").verdict == "killed"
    erred = dataclasses.replace(outcome(False, None), error="does not compile: ...")
    assert erred.verdict == "error"
    rows = mutants.rates([outcome(True, False), outcome(False, True), outcome(False, False),
                          outcome(False, None, "same code")])  # fmt: skip
    (row,) = [r for r in rows if r["class"] == "all"]
    assert row == {"class": "all", "mutants": 4, "tests": 1, "tests_run": 4, "fuzz": 1,
                   "fuzz_run": 3, "either": 2, "equivalent": 1, "survived": 1,
                   "error": 0}  # fmt: skip


def test_a_kill_the_intact_copy_shares_does_not_count():
    """The baseline fails the suite's second run and passes the first: a kill in the first
    counts, one in the second becomes an error; a fuzz target that finds something in the
    intact copy voids every fuzz kill."""
    killed = {s: mutants.Verdict(True, 1.0, f"t{s}", stage=s) for s in (0, 1)}
    base = dataclasses.replace(outcome(None, False, kind="baseline"), tests=killed[1])
    first, second = (dataclasses.replace(outcome(None, False), name=f"m{s}", tests=killed[s])
                     for s in (0, 1))  # fmt: skip
    judged = mutants.against_baseline([base, first, second])
    assert [o.verdict for o in judged] == ["killed", "killed", "error"]
    assert "fails this run of the suite too (t1)" in judged[2].tests.error
    fuzz_found = dataclasses.replace(base, tests=mutants.Verdict(False, 1.0, "passed"),
                                     fuzz=mutants.Verdict(True, 1.0, "finding"))  # fmt: skip
    judged = mutants.against_baseline([fuzz_found, outcome(False, True)])
    assert judged[1].verdict == "error" and judged[1].fuzz.killed is None


def test_the_command_lists_the_catalogue_and_refuses_an_unknown_mutant(capsys):
    assert mutants.main([*SCENARIO, "--list"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert len(listed) == len(mutants.catalogue(GENERATED)) and listed[0].startswith("nan-as")
    with pytest.raises(SystemExit) as stop:
        mutants.main([*SCENARIO, "--only", "nope"])
    assert stop.value.code == 2
    assert "no mutant nope" in capsys.readouterr().err


def test_the_command_runs_from_the_command_line():
    proc = subprocess.run([sys.executable, "-m", "verify.mutants", "--help"], cwd=REPO,
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0 and "--quick" in proc.stdout
