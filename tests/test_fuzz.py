"""libFuzzer with a contract oracle over init, reset, law and step of both builds (ASan +
UBSan), from the committed corpus: a bounded run finds nothing, the corpus covers the
runtime, and each of the nine planted defects of issue 14 (verify/mutants.py) and the halved
domain threshold is found, from the corpus and by the fuzzer on its own within 60 s."""

from __future__ import annotations

import os
import shutil

import pytest

from conftest import GENERATED, IN_CI, REPO, require_tool
from verify import fuzz, mutants
from verify.cross import BUILDS, firmware_build

pytestmark = [pytest.mark.slow, pytest.mark.clang]

# about 40 s in CI over both builds; a short smoke run locally
SECONDS = float(os.environ.get("EHS_FUZZ_SECONDS", 20 if IN_CI else 5))
# A planted defect must be found within this: from the committed corpus, replaying it finds
# each in well under a second (the oracle trips on the first call that shows the defect).
DEFECT_SECONDS = 30
# issue 14's bar: the fuzz target on its own (an empty corpus) finds each defect within 60 s.
# Asserted by default for libFuzzer's seed 1 (measured: 0.3-2.3 s each; the 20 cases of both
# builds, with their builds and the corpus runs, in about 135 s on the 2-core development
# machine); EHS_FUZZ_TIME_TO_FIND=1 measures seeds 1, 2 and 3.
EMPTY_SECONDS = 60
ROLES = {name: role for name, (role, _) in BUILDS.items()}
DEFECTS = [m.name for m in mutants.catalogue(GENERATED) if m.kind == mutants.DEFECT]
# and the domain check's threshold halved, which the oracle's own domain condition catches
FOUND = [*DEFECTS, "domain-threshold-halved"]


@pytest.fixture(scope="module")
def tools():
    require_tool("clang")


@pytest.fixture(scope="module")
def llvm_cov(tools):
    for name in ("llvm-profdata", "llvm-cov"):
        require_tool(name)


def test_the_nine_planted_defects_are_catalogued():
    assert len(DEFECTS) == 9, DEFECTS


@pytest.mark.parametrize("build", list(BUILDS))
def test_a_bounded_fuzzing_run_finds_nothing(tools, cfg, build, tmp_path):
    exe = fuzz.build(GENERATED, tmp_path / "fuzz", build, cfg)
    r = fuzz.run(exe, build, SECONDS, tmp_path)  # raises FuzzFailure on any finding
    assert r.corpus_in == len(list((fuzz.CORPUS / build).iterdir())) > 50
    assert r.executions > 200 * SECONDS  # inputs of hundreds of calls each
    assert r.corpus_out >= r.corpus_in


@pytest.mark.llvm_cov
@pytest.mark.parametrize("build", list(BUILDS))
def test_the_committed_corpus_covers_the_runtime(llvm_cov, cfg, build, tmp_path):
    cov = fuzz.coverage(GENERATED, build, cfg, fuzz.CORPUS / build, tmp_path)
    # the corpus reaches every function, NULL guard and status of the runtime; what stays
    # uncovered are branches no input can take (e.g. an overflowing kernel constant of a
    # parameter set init already refuses by its rules)
    assert cov["functions"] == 100.0
    assert cov["lines"] > 99.0 and cov["branches"] > 97.5, cov  # measured: 100 and 98.7-99.3


def _defect(build: str, name: str) -> mutants.Mutant:
    """The planted defect ``name`` of ``build``'s source, or a skip when GENERATED is a
    (mutated) copy that no longer holds its anchor."""
    return mutants.by_name(GENERATED, name, (ROLES[build],))


def _mutated_target(build: str, name: str, cfg, tmp_path):
    try:
        folder = mutants.apply(GENERATED, _defect(build, name), tmp_path / "generated")
    except mutants.AnchorError as e:  # only on a mutated $EHS_TEST_GENERATED
        pytest.skip(f"{name}: {e}")
    return fuzz.build(folder, tmp_path / "fuzz", build, cfg)


@pytest.mark.parametrize("name", FOUND)
@pytest.mark.parametrize("build", list(BUILDS))
def test_the_fuzzer_finds_each_planted_defect(tools, cfg, build, name, tmp_path):
    """From the committed corpus within DEFECT_SECONDS, and on its own (an empty corpus,
    libFuzzer's seed 1) within issue 14's 60 s."""
    exe = _mutated_target(build, name, cfg, tmp_path)
    found = fuzz.time_to_find(exe, DEFECT_SECONDS, tmp_path, fuzz.CORPUS / build)
    assert found is not None, f"{build}: {name} not found within {DEFECT_SECONDS} s"
    alone = fuzz.time_to_find(exe, EMPTY_SECONDS, tmp_path, None, seed=1)
    print(f"{build} {name}: found from the corpus after {found:.1f} s, on its own after {alone} s")
    assert alone is not None, f"{build}: {name} not found from an empty corpus within 60 s"


def test_the_oracles_domain_condition_is_the_configs(cfg, tmp_path):
    """The oracle's domain check comes from the config's chain (not the generated source),
    in the build's real type; a chain without one has none; a header that disagrees with the
    config is refused."""
    from codegen import scenario

    double = fuzz.domain_oracle(cfg, GENERATED, "double")
    assert "#define FUZZ_DOMAIN_FAULT ERR_PRESSURE" in double
    assert "(fabs(x[2]) * k_J_by_Dm) < k_Ps" in double and "k_J_by_Dm = p->J / p->Dm" in double
    assert "fabsf(x[2])" in fuzz.domain_oracle(cfg, GENERATED, "float")
    for name in ("dc_motor", "flexible_joint"):
        chain_cfg = scenario.load(REPO / "configs" / f"{name}.toml")
        assert fuzz.domain_oracle(chain_cfg, GENERATED / name, "double") is None
        with pytest.raises(ValueError, match="no domain condition"):
            fuzz.domain_oracle(chain_cfg, GENERATED, "double")


@pytest.mark.skipif(
    not os.environ.get("EHS_FUZZ_TIME_TO_FIND"),
    reason="three seeds from an empty corpus with EHS_FUZZ_TIME_TO_FIND=1 (seed 1: by default)",
)
@pytest.mark.parametrize("name", FOUND)
@pytest.mark.parametrize("build", list(BUILDS))
def test_time_to_find_each_planted_defect_from_an_empty_corpus(tools, cfg, build, name, tmp_path):
    exe = _mutated_target(build, name, cfg, tmp_path)
    times = [fuzz.time_to_find(exe, EMPTY_SECONDS, tmp_path, None, seed) for seed in (1, 2, 3)]
    print(f"{build} {name}: found after {times} s (seeds 1, 2, 3)")
    assert None not in times and max(times) < EMPTY_SECONDS, times


def test_the_corpus_catches_a_planted_defect(tools, cfg, tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    src = gen / firmware_build(gen, "double")[0].source
    safe = "    out->u = 0.0;  /* the safe value, until a valid u replaces it */\n"
    assert safe in src.read_text()
    src.write_text(src.read_text().replace(safe, ""))  # errors now leave u unset
    exe = fuzz.build(gen, tmp_path / "fuzz", "double", cfg)
    proc = fuzz.replay(exe, fuzz.CORPUS / "double")
    assert proc.returncode != 0
    assert "fuzz_ctrl: contract broken" in proc.stderr
    intact = fuzz.build(GENERATED, tmp_path / "intact", "double", cfg)
    assert fuzz.replay(intact, fuzz.CORPUS / "double").returncode == 0


@pytest.mark.parametrize("name", ["dc_motor", "flexible_joint"])
def test_a_chain_configs_target_builds_and_a_short_run_finds_nothing(tools, name, tmp_path):
    """The target takes its sizes, networks and parameter rules from ehs_binding.h: it builds
    for n = 2 and n = 4 with one and two networks and no domain check, and starts from the
    chain's own corpus (none committed: empty)."""
    from codegen import scenario

    chain_cfg = scenario.load(REPO / "configs" / f"{name}.toml")
    exe = fuzz.build(GENERATED / name, tmp_path / "fuzz", "double", chain_cfg)
    corpus = fuzz.corpus_of(chain_cfg, "double")
    assert corpus.parent.parent == fuzz.CORPUS  # never the EHS's corpus
    r = fuzz.run(exe, "double", 2, tmp_path, corpus)  # raises FuzzFailure on any finding
    assert r.executions > 1000 and r.corpus_out > r.corpus_in
