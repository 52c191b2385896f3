# The project's one entry point, for people (README) and CI (.ci/run) alike.
#   make run     install everything, then the main job (train QC-SAC, evaluate it)
#   make test    every check: Rust format, clippy, cargo test; Python lint, types, stub, pytest
#   make test-fast  the Python tests without those marked slow, for the edit loop
#   make bench   Rust and Python throughput, side by side
#   make wheel   the env-only wheel (abi3: one file for CPython 3.10+), into dist/
SHELL := bash
.SHELLFLAGS := -euo pipefail -c
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
RUNS := runs
# pyo3's build script must find the same interpreter the extension is built for.
export PYO3_PYTHON := $(abspath $(BIN)/python)

INSTALLED := $(VENV)/.qcsac-installed
RUST_SOURCES := Cargo.toml Cargo.lock $(shell find crates -name '*.rs' -o -name Cargo.toml)

.PHONY: install run test test-fast lint test-rust test-python bench wheel clean

install: $(INSTALLED)

# The venv is reused when present; torch (the train extra) is a plain PyPI install first
# (CUDA build, runs on CPU), then the dev extra brings every other extra and the test tools.
$(INSTALLED): pyproject.toml $(RUST_SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip 'maturin>=1.7,<2'
	$(BIN)/pip install 'torch>=2.2,<3'
	$(BIN)/maturin develop --release --extras dev
	touch $@

# The main job: QC-SAC on benchmark v3 with the built-in demonstrations, then its test score.
# Run it again to continue from the last checkpoint.
MAIN_RUN := $(RUNS)/qcsac-full-0
# The settings of the v3 study's QC-SAC seed 0 (results/study-v3/README.md), so that its score
# can be set beside the study's runs (results/study-v3/runs/).
MAIN_SETTINGS := --method qcsac --ablation full --seed 0 --benchmark v3 --hidden 128 --precision fp32 \
	--update-path fused --eval-every 50 --eval-episodes 100 --episodes 3000
run: install
	if [ -f $(MAIN_RUN)/checkpoint.pt ]; then \
		$(BIN)/python -m qcsac.train --resume $(MAIN_RUN) --threads 1 --json $(MAIN_RUN).json; \
	else \
		$(BIN)/python -m qcsac.train $(MAIN_SETTINGS) --threads 1 --out $(MAIN_RUN) --json $(MAIN_RUN).json; \
	fi
	$(BIN)/python -m qcsac.evaluate $(MAIN_RUN) --episodes 500 --seed 0 --json $(MAIN_RUN)-eval.json

lint: install
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(BIN)/ruff check python tests tools
	$(BIN)/ruff format --check python tests tools
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy
	$(BIN)/python -m mypy.stubtest qcsac._sim

test-rust:
	cargo test

test-python: install
	$(BIN)/python -m pytest

test: lint test-rust test-python

# The edit loop: the Python tests without the slow ones (make test runs everything).
test-fast: install
	$(BIN)/python -m pytest -m "not slow" -x -q

bench: install
	mkdir -p $(RUNS)
	cargo bench -p vehicle_sim --bench throughput -- --json $(abspath $(RUNS))/bench_rust.json
	$(BIN)/python -m qcsac.bench --json $(RUNS)/bench_python.json --compare $(RUNS)/bench_rust.json
	$(BIN)/python -m qcsac.bench --learner --json $(RUNS)/bench_learner.json

# The benchmark alone, for users who want `gym.make("qcsac/OversteerAvoidance-v3")` without a
# Rust toolchain or torch: `pip install dist/qcsac-*.whl` needs numpy, gymnasium, pillow, tqdm.
wheel: install
	$(BIN)/maturin build --release --out dist

clean:
	rm -rf $(VENV) $(RUNS) target dist
