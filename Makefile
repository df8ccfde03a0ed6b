# layered-depth — the two quick-start commands are `make demo` and `make test`.
# Both set up what they need: a Python virtual environment in .venv (base packages for the
# demo; test packages, torch included, for the tests) and a release build of ld-cli.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
CLI := target/release/ld-cli
# The native module ldcore._ldcore, built in place by maturin so that PYTHONPATH=py/python finds it.
NATIVE := py/python/ldcore/_ldcore.abi3.so
DEMO := out/demo
# The demo's two arms: a 300 mm square canvas with the bases at opposite corners (the built-in
# 160x200 mm cell leaves the arms no room to draw at the same time), each depth frame drawn colour
# by colour to keep pen changes few.
DEMO_RUN := --cell crates/ld-sched/cells/wide.toml --group-colors
export LD_PYTHON := $(abspath $(PY))

.PHONY: all demo test build native venv venv-test rust-test rust-lint py-test py-lint bench clean

all: build

$(PY):
	$(PYTHON) -m venv $(VENV)

# Base environment: what the demo needs (no torch).
$(VENV)/.base-installed: py/requirements-base.txt | $(PY)
	$(PIP) install -r py/requirements-base.txt
	touch $@

# Test environment: pytest, ruff, mcap and the model extra (torch, transformers) for the tests
# that run the real model code on tiny random models.
$(VENV)/.test-installed: py/requirements-test.txt $(VENV)/.base-installed
	$(PIP) install -r py/requirements-test.txt
	touch $@

$(NATIVE): $(VENV)/.test-installed py/Cargo.toml py/pyproject.toml Cargo.lock $(wildcard py/src/*.rs) $(wildcard crates/ld-core/src/*.rs) $(wildcard crates/ld-core/src/*/*.rs)
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --release --locked -m py/Cargo.toml
	touch $@

native: $(NATIVE)

venv: $(VENV)/.base-installed
venv-test: $(VENV)/.test-installed

build:
	cargo build --release --locked -p ld-cli

demo: venv build
	@mkdir -p $(DEMO)
	$(PY) py/scripts/demo_photo.py $(DEMO)/astronaut.png
	@# The person model (250 KB, from PyPI) improves portraits; without it the classic backend runs.
	-PYTHONPATH=py/python $(PY) -m ldcore.perception models fetch person
	$(CLI) run $(DEMO)/astronaut.png -n 2000 -k 4 $(DEMO_RUN) -o $(DEMO)
	@echo
	@echo "scene:     $(DEMO)/scene.npz  (photo -> segments + depth, by the perception sidecar)"
	@echo "painting:  $(DEMO)/painting.png"
	@echo "progress:  $(DEMO)/progress/  (after 50, 250, 500, 1000 and 2000 strokes)"
	@echo "animation: $(DEMO)/order.gif"
	@echo "plan:      $(DEMO)/plan.mcap and $(DEMO)/plan.json; plotters: $(DEMO)/plan.svg"
	@echo "robots:    $(DEMO)/run.mcap  (Foxglove + foxglove/layout.json, or: rerun $(DEMO)/run.mcap)"
	@echo "           $(DEMO)/left.script, $(DEMO)/right.script (URScript), $(DEMO)/run_summary.json"

test: venv-test build rust-lint rust-test py-lint py-test

rust-lint:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --locked -- -D warnings

rust-test:
	cargo test --workspace --locked

py-lint: venv-test
	$(VENV)/bin/ruff check py
	$(VENV)/bin/ruff check --config py/pyproject.toml examples
	$(VENV)/bin/ruff format --check py

py-test: venv-test build $(NATIVE)
	cd py && LD_STRICT_TESTS=1 LD_CLI=$(abspath $(CLI)) PYTHONPATH=python HF_HUB_OFFLINE=1 ../$(PY) -m pytest -q -rs tests

bench: build
	cargo bench -p ld-core --bench plan_2000
	cargo bench -p ld-core --bench eval_2000

clean:
	rm -rf target out $(VENV)
	rm -f py/python/ldcore/*.so
