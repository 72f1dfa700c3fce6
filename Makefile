# One entry point for every task. Each target creates .venv and installs pinned deps if missing.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
CONFIG  ?= configs/paper.toml
# The configs whose C is committed: generated/ holds configs/paper.toml's, generated/<name>/ each
# other's. `make generate` and `make check-generated` without CONFIG= do all of them.
CHAIN_PLANTS := configs/dc_motor.toml configs/flexible_joint.toml
PLANTS  := configs/paper.toml $(CHAIN_PLANTS)
ifeq ($(origin CONFIG),file)
GENERATE_CONFIGS := $(PLANTS)
else
GENERATE_CONFIGS := $(CONFIG)
endif
# docs/ describes this scenario, docs/plants/<name>/ each other committed plant: `make docs`
# ignores CONFIG
DOCS_CONFIG := configs/paper.toml

.PHONY: help generate check-generated test test-fast verify map firmware fuzz campaign bench inspect \
	paper-check soak mutants docs docs-measured lint clean

help:
	@echo "Every target reads CONFIG (now $(CONFIG)); for another scenario generate, then verify:"
	@echo "  make generate CONFIG=configs/mine.toml && make verify CONFIG=configs/mine.toml"
	@echo "(every command refuses, with exit 2, a generated/ written from another config)."
	@echo "Ordinary runs write under build/ only; docs/ changes only with make docs / docs-measured."
	@echo ""
	@echo "make generate         write generated/ (configs/paper.toml) and generated/<name>/ for"
	@echo "                      $(PLANTS);"
	@echo "                      with CONFIG=..., only that config's folder"
	@echo "make check-generated  fail if a generated folder differs from what the generator writes"
	@echo "make test             the test suite (pytest); it tests configs/paper.toml whatever CONFIG"
	@echo "                      says, so generated/ must be from it (make generate)"
	@echo "make test-fast        the suite less its slow tests and those needing a tool other than gcc"
	@echo "                      (markers: pyproject.toml); about 3 min of CPU"
	@echo "make verify           every check of the compiled C: references, closed loop with delay,"
	@echo "                      Lyapunov constants, proven bounds, sample-time map, ablations (3-5 min):"
	@echo "                      build/report/ (VERIFY_FLAGS=--quick: a smoke run; python -m verify --help)"
	@echo "                      (a chain config, CONFIG=configs/dc_motor.toml: kernel vs its SymPy"
	@echo "                      reference, closed loop double and float, Lyapunov identity; seconds)"
	@echo "make map              the sample-time map over all four plants (prints; python -m verify.sampling)"
	@echo "make firmware         cross-compile for Cortex-M4F/M3, run on QEMU (~2 min): build/firmware/"
	@echo "make fuzz             libFuzzer with a contract oracle over init/reset/law/step of both builds"
	@echo "                      (FUZZ_SECONDS=60 each): build/fuzz/"
	@echo "make campaign         Monte Carlo robustness (CAMPAIGN_RUNS=1000, ~6 min): build/campaign/"
	@echo "make soak             1e8 closed-loop steps per build with sensor noise (SOAK_STEPS=...):"
	@echo "                      faults, recoveries, weight ranges, non-finite values: build/soak/"
	@echo "make mutants          mutation testing of the generated runtime and kernel against the"
	@echo "                      tests and the fuzz target (MUTANTS_FLAGS=--quick: CI's subset): build/mutants/"
	@echo "make bench            benchmarks against CasADi, SymPy C, numpy, scipy: build/bench/"
	@echo "make inspect          print named expressions of the derivation (NAMES=\"$(NAMES)\""
	@echo "                      FORMAT=text|latex|c; NAMES= lists the names); writes nothing"
	@echo "make paper-check      the paper checked equation by equation: build/paper-check/"
	@echo "make docs             regenerate the deterministic docs from $(DOCS_CONFIG): no timings, the"
	@echo "                      same bytes with CI's tools (CI fails if they differ from the commit):"
	@echo "                      verification.md + figures, derivation.md, paper-check.md, firmware.md"
	@echo "make docs-measured    regenerate the docs CI does not reproduce: benchmarks.md (timings of"
	@echo "                      this machine, a snapshot), campaign.md + figures (1000 runs, ~6 min),"
	@echo "                      soak.md and mutants.md"
	@echo "make lint             ruff check and ruff format --check"

$(STAMP): pyproject.toml
	@echo "setting up .venv: the pinned Python packages of pyproject.toml (first run: 1-3 min)"
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@touch $(STAMP)

generate: $(STAMP)
	@for c in $(GENERATE_CONFIGS); do $(VPY) -m codegen generate --config $$c || exit 1; done

check-generated: $(STAMP)
	@for c in $(GENERATE_CONFIGS); do $(VPY) -m codegen check --config $$c || exit 1; done

test: $(STAMP)
	$(VPY) -m pytest -q

# the markers are registered in pyproject.toml ([tool.pytest.ini_options])
FAST := not slow and not firmware and not qemu and not valgrind and not clang and not llvm_cov \
	and not cppcheck and not clang_tidy and not sanitizers and not dask
test-fast: $(STAMP)
	$(VPY) -m pytest -q -m "$(FAST)"

VERIFY_FLAGS ?=
verify: $(STAMP)
	$(VPY) -m verify --config $(CONFIG) --out build/report $(VERIFY_FLAGS)

map: $(STAMP)
	$(VPY) -m verify.sampling --config $(CONFIG)

firmware: $(STAMP)
	$(VPY) -m verify.firmware --config $(CONFIG) --out build/firmware

FUZZ_SECONDS ?= 60
fuzz: $(STAMP)
	$(VPY) -m verify.fuzz --config $(CONFIG) --seconds $(FUZZ_SECONDS)

CAMPAIGN_RUNS ?= 1000
campaign: $(STAMP)
	$(VPY) -m verify.campaign --config $(CONFIG) --runs $(CAMPAIGN_RUNS) --out build/campaign

bench: $(STAMP)
	$(VPY) -m verify.bench --config $(CONFIG) --out build/bench
	$(VPY) -m verify.chain_cost --out build/bench

SOAK_STEPS ?= 100000000
soak: $(STAMP)
	$(VPY) -m verify.soak --config $(CONFIG) --steps $(SOAK_STEPS) --out build/soak

MUTANTS_FLAGS ?=
mutants: $(STAMP)
	$(VPY) -m verify.mutants --config $(CONFIG) --out build/mutants $(MUTANTS_FLAGS)

NAMES  ?= alpha2 Xi
FORMAT ?= text
inspect: $(STAMP)
	$(VPY) -m codegen inspect $(NAMES) --format $(FORMAT) --config $(CONFIG)

paper-check: $(STAMP)
	$(VPY) -m verify.paper_check --config $(CONFIG) --out build/paper-check

# The same commands with their Markdown pointed at docs/; run times and host-dependent figures
# stay in build/ (verification.json, firmware.json). verify runs first: firmware takes the
# sample-time requirement from its build/report/verification.json.
docs: $(STAMP)
	$(VPY) -m verify --config $(DOCS_CONFIG) --out docs
	$(VPY) -m codegen inspect --config $(DOCS_CONFIG) --out docs
	$(VPY) -m verify.paper_check --config $(DOCS_CONFIG) --out docs
	$(VPY) -m verify.firmware --config $(DOCS_CONFIG) --out docs
	@for c in $(CHAIN_PLANTS); do d=docs/plants/$$(basename $$c .toml); \
	    $(VPY) -m verify --config $$c --out $$d --data build/report/$$(basename $$c .toml) \
	    && $(VPY) -m codegen inspect --config $$c --out $$d \
	    && $(VPY) -m verify.firmware --config $$c --out $$d || exit 1; done

docs-measured: $(STAMP)
	$(VPY) -m verify.bench --config $(DOCS_CONFIG) --out docs
	$(VPY) -m verify.chain_cost --out docs --data build/bench
	$(VPY) -m verify.campaign --config $(DOCS_CONFIG) --runs 1000 --out docs
	$(VPY) -m verify.soak --config $(DOCS_CONFIG) --steps $(SOAK_STEPS) --out docs
	$(VPY) -m verify.mutants --config $(DOCS_CONFIG) --out docs
	@for c in $(CHAIN_PLANTS); do n=$$(basename $$c .toml); \
	    $(VPY) -m verify.campaign --config $$c --runs 240 --out docs/plants/$$n \
	    --data build/campaign/$$n || exit 1; done

lint: $(STAMP)
	$(VPY) -m ruff check codegen verify tests
	$(VPY) -m ruff format --check codegen verify tests

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
