# The two commands of the README:
#   make run    build, create the pinned Python environment if missing, run the quick paper suite
#               (nets, datasets, every method x split x seed; tables and plots in results/paper-quick/)
#   make test   build and run every test (real netconvert, real SUMO, real training), then
#               the one-node Slurm cluster test (scripts/slurm_cluster_test.sh), which runs
#               as root with Slurm installed and otherwise prints one loud line
#               "Slurm cluster test skipped: <why>; run as root or install slurm" and passes;
#               CTSDG_REQUIRE_SLURM=1 (set by .ci/run) makes that skip a failure and lets
#               the script install Slurm with apt-get
VENV := .venv
PY := $(VENV)/bin/python
export PYO3_PYTHON := $(abspath $(PY))
BIN := target/release/ctsdg-sim
CARGO_NEXTEST := $(shell cargo nextest --version >/dev/null 2>&1 && echo yes)

.PHONY: run test test-slurm venv build
run: build
	$(BIN) bench scenarios/paper.toml --out results/paper-quick

test: venv
ifneq ($(CARGO_NEXTEST),yes)
	cargo install cargo-nextest --locked
endif
	cargo nextest run --release --no-fail-fast
	@# nextest built $(BIN) too (with the dev-dependencies' features): `make build`
	@# here would compile the crate and its dependencies a second time.
	scripts/slurm_cluster_test.sh $(BIN)

# Starts a one-node Slurm cluster (installing Debian's packages if missing), runs a tiny
# grid through --executor slurm, compares its tables with the local executor's, and
# stops the daemons it started. Fails (never skips) when it cannot run: not root, or
# Slurm cannot be installed.
test-slurm: build
	CTSDG_REQUIRE_SLURM=1 scripts/slurm_cluster_test.sh $(BIN)

build: venv
	cargo build --release

venv: $(VENV)/.ready
$(VENV)/.ready: requirements.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(PY) -c "import libsumo, sumolib, sumo; print('libsumo', libsumo.getVersion() if hasattr(libsumo, 'getVersion') else 'ok')"
	touch $@
