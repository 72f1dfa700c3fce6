# One entry point for every task. Each target creates .venv and installs pinned deps if missing.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
CONFIG  ?= configs/paper.toml

.PHONY: help generate check-generated test verify map firmware fuzz campaign bench inspect lint clean

help:
	@echo "make generate         write generated/ from $(CONFIG)"
	@echo "make test             run the test suite (pytest)"
	@echo "make verify           every check of the compiled C: references, closed loop with delay,"
	@echo "                      Lyapunov constants, proven bounds, sample-time map, ablations (~3 min)"
	@echo "                      (VERIFY_FLAGS=--quick: a smoke run; python -m verify --help)"
	@echo "make map              the sample-time map over all four plants (python -m verify.sampling)"
	@echo "make check-generated  fail if generated/ differs from what the generator writes"
	@echo "make firmware         cross-compile for Cortex-M4F/M3, run on QEMU, write docs/firmware.md"
	@echo "make fuzz             libFuzzer over init/step of both builds (FUZZ_SECONDS=60 each)"
	@echo "make campaign         Monte Carlo robustness (CAMPAIGN_RUNS=1000), writes docs/campaign.md"
	@echo "make bench            benchmarks against CasADi, SymPy C, numpy, scipy: docs/benchmarks.md"
	@echo "make inspect          print alpha2 and Xi (NAMES=... FORMAT=text|latex|c), write"
	@echo "                      docs/derivation.md and docs/paper-check.md"
	@echo "make lint             ruff"

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@touch $(STAMP)

generate: $(STAMP)
	$(VPY) -m codegen generate --config $(CONFIG) --out generated

check-generated: $(STAMP)
	$(VPY) -m codegen check --config $(CONFIG) --out generated

test: $(STAMP)
	$(VPY) -m pytest -q

VERIFY_FLAGS ?=
verify: $(STAMP)
	$(VPY) -m verify --config $(CONFIG) $(VERIFY_FLAGS)

map: $(STAMP)
	$(VPY) -m verify.sampling --config $(CONFIG)

firmware: $(STAMP)
	$(VPY) -m verify.firmware --config $(CONFIG)

FUZZ_SECONDS ?= 60
fuzz: $(STAMP)
	$(VPY) -m verify.fuzz --seconds $(FUZZ_SECONDS)

CAMPAIGN_RUNS ?= 1000
campaign: $(STAMP)
	$(VPY) -m verify.campaign --config $(CONFIG) --runs $(CAMPAIGN_RUNS)

bench: $(STAMP)
	$(VPY) -m verify.bench --config $(CONFIG)

NAMES  ?= alpha2 Xi
FORMAT ?= text
inspect: $(STAMP)
	$(VPY) -m codegen inspect $(NAMES) --format $(FORMAT) --config $(CONFIG) --docs docs/derivation.md
	$(VPY) -m verify.paper_check --config $(CONFIG) --out docs/paper-check.md

lint: $(STAMP)
	$(VPY) -m ruff check codegen verify tests

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
