# railwear: set-up, tests and the paper's experiments.
#
#   make test        install what is missing, then run the whole test suite
#   make reproduce   install what is missing, then reproduce the paper into out/paper/
#   make bench       the criterion benchmarks
#   make fmu         build the FMI 3.0 co-simulation FMU railwear.fmu
#   make fmu-test    check railwear.fmu with FMPy (fmpy validate, co-simulation)
#   make venv        .venv/ with requirements-dev.txt (maturin, pytest, numpy, fmpy)
#   make pytest      build the Python package into .venv/ and run python/tests
#   make slurm-check run examples/slurm/ under a one-node Slurm started here (root)

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build needs: SUNDIALS (CVODE), libclang for bindgen,
# and DejaVu Sans for the text in the PNG figures; python3-venv for the
# tests' virtual environment, valgrind for the C ABI's leak check.
DEB_PACKAGES := libsundials-dev libclang-dev fonts-dejavu-core python3-venv valgrind
# The tests' Python tools (requirements-dev.txt), in a virtual environment.
VENV := .venv
PYTHON := $(VENV)/bin/python
# One cargo build serves the whole test run: the FMU, the C ABI, the Python
# extension, the command line and the examples are all taken from what
# `cargo test --workspace --no-run` (the same units `cargo nextest run
# --workspace` builds) wrote into target/debug. A cargo call that selects
# other packages or targets resolves other features and rebuilds about fifty
# crates, so the steps below run the built files instead of calling cargo.
DEBUG := target/debug
CAPI_LIB := $(DEBUG)/deps/librailwear_capi.so
PYTHON_EXTENSION := $(DEBUG)/deps/lib_railwear.so

.PHONY: deps test build-tests reproduce bench lint venv fmu fmu-test pytest python-install wheel slurm-check

deps:
	@./scripts/install-deps.sh $(DEB_PACKAGES)

test: deps build-tests fmu-test
	@if $(CARGO) nextest --version >/dev/null 2>&1; then \
		$(CARGO) nextest run --workspace --no-fail-fast; \
	else \
		$(CARGO) test --workspace --no-fail-fast --lib --bins --tests --examples; \
	fi
	$(CARGO) test --workspace --doc
	@$(MAKE) --no-print-directory pytest

# Every test binary, the libraries, the command line and the examples, in the
# test profile (optimised).
build-tests: deps
	$(CARGO) test --workspace --no-run --quiet

reproduce: deps
	$(CARGO) run --release -p railwear-cli -- reproduce --out out/paper

bench: deps
	$(CARGO) bench --workspace

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps

venv: $(VENV)/.installed

$(VENV)/.installed: requirements-dev.txt | deps
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q -r requirements-dev.txt
	touch $@

# railwear.fmu: modelDescription.xml, binaries/x86_64-linux/railwear.so
# (the C ABI's library, which exports the FMI 3.0 functions), documentation.
fmu: build-tests
	mkdir -p target/fmu
	$(DEBUG)/examples/fmu_description target/fmu/modelDescription.xml
	strip --strip-debug -o target/fmu/railwear.so $(CAPI_LIB)
	python3 scripts/package-fmu.py target/fmu/modelDescription.xml target/fmu/railwear.so \
		docs/embedding.md railwear.fmu

# FMPy validates the FMU and co-simulates it against the E4 run of
# railwear_sim::run_plant and a shortened flexible-f3 run of
# railwear_sim::run_built (what `railwear simulate` runs).
fmu-test: fmu venv
	$(DEBUG)/examples/e4_reference target/fmu/e4-reference.csv
	$(DEBUG)/examples/flexible_reference target/fmu
	$(VENV)/bin/fmpy validate railwear.fmu
	$(PYTHON) crates/capi/tests/fmu/check_fmu.py railwear.fmu target/fmu/e4-reference.csv \
		target/fmu/flexible-small.toml target/fmu/flexible-reference.csv

# The Python package for the tests: the extension module that build-tests
# compiled (test profile; .cargo/config.toml sets PYO3_BUILD_EXTENSION_MODULE
# for every cargo call, so it is a proper extension that does not link
# libpython) is put beside the package's Python sources, and a .pth file puts
# python/ on the virtual environment's path: what `maturin develop` does,
# without a second (release) build of every crate. `make wheel` builds the
# wheel users install, with maturin.
python-install: build-tests venv
	cp $(PYTHON_EXTENSION) python/railwear/.tmp-_railwear.abi3.so
	mv python/railwear/.tmp-_railwear.abi3.so python/railwear/_railwear.abi3.so
	echo "$(CURDIR)/python" > "$$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_path("purelib"))')/railwear-dev.pth"

# Then its tests, which compare it with the command line built by build-tests.
pytest: python-install
	CARGO_TARGET_DIR="$(CURDIR)/target" $(PYTHON) -m pytest -q python/tests

# The release wheel of the Python package, into target/wheels/.
wheel: venv
	CARGO_TARGET_DIR="$(CURDIR)/target" $(VENV)/bin/maturin build --release

# examples/slurm/ under a real Slurm: scripts/slurm-local.sh installs
# slurm-wlm and munge if missing, starts a one-node cluster under
# /tmp/railwear-slurm, runs studies/sweep-test.toml as a 3-task job array and
# its merge (then again with one task cancelled mid-run and resubmitted), and
# compares each merged table with a local `railwear sweep` byte for byte. As
# root; not part of `make test`. RAILWEAR=path/to/railwear picks the binary
# (default: railwear on PATH, else target/release/railwear, which it does not
# build).
slurm-check:
	./scripts/slurm-local.sh
