# The two commands of the README:
#   make run    build, create the pinned Python environment if missing, run the quick paper suite
#               (nets, datasets, every method x split x seed; tables and plots in results/paper-quick/)
#   make test   build and run every test (real netconvert, real SUMO, real training)
VENV := .venv
PY := $(VENV)/bin/python
export PYO3_PYTHON := $(abspath $(PY))
BIN := target/release/ctsdg-sim
CARGO_NEXTEST := $(shell cargo nextest --version >/dev/null 2>&1 && echo yes)

.PHONY: run test venv build
run: build
	$(BIN) bench scenarios/paper.toml --out results/paper-quick

test: venv
ifneq ($(CARGO_NEXTEST),yes)
	cargo install cargo-nextest --locked
endif
	cargo nextest run --release --no-fail-fast

build: venv
	cargo build --release

venv: $(VENV)/.ready
$(VENV)/.ready: requirements.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(PY) -c "import libsumo, sumolib, sumo; print('libsumo', libsumo.getVersion() if hasattr(libsumo, 'getVersion') else 'ok')"
	touch $@
