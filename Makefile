# layered-depth — the two quick-start commands are `make demo` and `make test`.
# Both set up what they need: a Python virtual environment in .venv (base packages and the
# perception sidecar for the demo; test packages, torch included, and the bindings for the
# tests) and a release build of ld-cli.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
# Cargo's output folder: $CARGO_TARGET_DIR when it is set (as cargo does), else target/.
TARGET_DIR := $(or $(CARGO_TARGET_DIR),target)
CLI := $(TARGET_DIR)/release/ld-cli
# The native module ldcore._ldcore: maturin builds it into py/python/ldcore and installs the
# package `ldcore` into the venv in editable mode. It embeds every crate, so it is rebuilt when
# any of their sources (and the files they include: URDF, profiles, default cell) changes.
NATIVE := py/python/ldcore/_ldcore.abi3.so
NATIVE_SOURCES := Cargo.toml Cargo.lock py/Cargo.toml py/pyproject.toml \
	$(shell find crates py/src -type f -not -path '*/tests/*' -not -path '*/benches/*')
DEMO := out/demo
# The demo's two arms: the built-in cell, the paper's setup (a 160 x 200 mm sheet between two
# facing UR5e, pens tilted 25 degrees); each depth frame drawn colour by colour to keep pen
# changes few. crates/ld-sched/cells/wide.toml is the 560 mm alternative. --sim: the physics
# dry-run of the whole run (about a minute here), sim_drawing.png.
DEMO_RUN := --group-colors --sim
# `make demo PENS=pens/example.toml`: the demo with the pens of a pen file (4 of them chosen for
# the photo, their colours and widths on their paper), as many strokes as cover the picture.
PENS :=
DEMO_PENS := $(if $(PENS),--pens $(PENS) -n auto,-n 2000)
export LD_PYTHON := $(abspath $(PY))

.PHONY: all demo test build native venv venv-test rust-test rust-lint py-test py-lint bench clean

all: build

$(PY):
	$(PYTHON) -m venv $(VENV)

# Base environment: what the demo needs (no torch), and the perception sidecar
# (ldcore-perception, pure Python) installed editable, so that `.venv/bin/python -m
# ldcore.perception` works from anywhere.
# A .venv made before the sidecar moved to OpenCV's contrib build still has the plain one;
# both install the module cv2, so it goes first.
$(VENV)/.base-installed: py/requirements-base.txt py/perception/pyproject.toml | $(PY)
	$(PIP) uninstall -y opencv-python-headless 2>/dev/null || true
	$(PIP) install -r py/requirements-base.txt
	$(PIP) install --no-build-isolation -e py/perception
	touch $@

# Test environment: pytest, ruff, mcap and the models extra (torch, transformers) for the tests
# that run the real model code on tiny random models.
$(VENV)/.test-installed: py/requirements-test.txt $(VENV)/.base-installed
	$(PIP) install -r py/requirements-test.txt
	touch $@

$(NATIVE): $(VENV)/.base-installed $(NATIVE_SOURCES)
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
	-$(PY) -m ldcore.perception models fetch person
	$(CLI) run $(DEMO)/astronaut.png $(DEMO_PENS) -k 4 $(DEMO_RUN) -o $(DEMO)
	@echo
	@echo "scene:     $(DEMO)/scene.npz  (photo -> segments + depth, by the perception sidecar)"
	@echo "painting:  $(DEMO)/painting.png"
	@echo "overdraw:  $(DEMO)/overdraw.png  (how many times the pen passes over each point)"
	@echo "simulated: $(DEMO)/sim_drawing.png  (the marks of the simulated pens, rapier dry-run)"
	@echo "progress:  $(DEMO)/progress/  (after 50, 250, 500, 1000 and 2000 strokes)"
	@echo "animation: $(DEMO)/order.gif"
	@echo "plan:      $(DEMO)/plan.mcap and $(DEMO)/plan.json; plotters: $(DEMO)/plan.svg"
	@echo "robots:    $(DEMO)/run.mcap  (Foxglove + foxglove/layout.json, or: rerun $(DEMO)/run.mcap)"
	@echo "           $(DEMO)/scripts/ (URScript parts, scripts.json), $(DEMO)/run_summary.json"

test: venv-test build rust-lint rust-test py-lint py-test

rust-lint:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --locked -- -D warnings

rust-test:
	cargo test --workspace --locked

# mypy --strict on the code that drives real arms (the executor and the handshake
# coordinator); its cache goes into Cargo's target folder.
py-lint: venv-test
	$(VENV)/bin/ruff check py
	$(VENV)/bin/ruff check --config py/pyproject.toml examples
	$(VENV)/bin/ruff format --check py
	$(PY) -m mypy --strict --cache-dir $(TARGET_DIR)/mypy py/python/ldcore/cell py/python/ldcore/sync.py

py-test: venv-test build $(NATIVE)
	cd py && LD_STRICT_TESTS=1 LD_CLI=$(abspath $(CLI)) HF_HUB_OFFLINE=1 ../$(PY) -m pytest -q -rs tests

# Every benchmark docs/performance.md quotes (medians; on a shared machine run them once, not in
# loops). The end-to-end photo benchmark plans the demo photo, written as `make demo` writes it.
bench: venv-test build $(NATIVE) $(DEMO)/astronaut.png
	cargo bench --locked -p ld-core --bench plan_2000
	cargo bench --locked -p ld-core --bench eval_2000
	cargo bench --locked -p ld-kin --bench ik
	cargo bench --locked -p ld-sched
	LD_CLI=$(abspath $(CLI)) $(PY) py/scripts/bench_api.py
	$(PY) py/scripts/bench_perception.py
	LD_PYTHON=$(abspath $(PY)) crates/ld-cli/benches/plan_photo.sh $(DEMO)/astronaut.png $(CLI)

# The demo photo (scikit-image's astronaut) for the benchmarks.
$(DEMO)/astronaut.png: py/scripts/demo_photo.py | $(VENV)/.base-installed
	$(PY) py/scripts/demo_photo.py $@

clean:
	cargo clean
	rm -rf out $(VENV)
	rm -f py/python/ldcore/*.so
