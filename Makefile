# railwear: set-up, tests and the paper's experiments.
#
#   make test        install what is missing, then run the whole test suite
#   make reproduce   install what is missing, then reproduce the paper into out/paper/
#   make bench       the criterion benchmarks
#   make fmu         build the FMI 3.0 co-simulation FMU railwear.fmu
#   make fmu-test    check railwear.fmu with FMPy (fmpy validate, co-simulation)
#   make venv        .venv/ with requirements-dev.txt (maturin, pytest, numpy, fmpy)
#   make pytest      build the Python package into .venv/ and run python/tests

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build needs: SUNDIALS (CVODE), libclang for bindgen,
# and DejaVu Sans for the text in the PNG figures; python3-venv for the
# tests' virtual environment, valgrind for the C ABI's leak check.
DEB_PACKAGES := libsundials-dev libclang-dev fonts-dejavu-core python3-venv valgrind
# The tests' Python tools (requirements-dev.txt), in a virtual environment.
VENV := .venv
PYTHON := $(VENV)/bin/python
# The C ABI and the FMU are built with the test profile (optimised, the
# same artifacts as `cargo test`: one build serves both).
CAPI_LIB := target/debug/librailwear_capi.so

.PHONY: deps test reproduce bench lint venv fmu fmu-test pytest

deps:
	@./scripts/install-deps.sh $(DEB_PACKAGES)

test: deps fmu-test
	@if $(CARGO) nextest --version >/dev/null 2>&1; then \
		$(CARGO) nextest run --workspace --no-fail-fast; \
	else \
		$(CARGO) test --workspace --no-fail-fast --lib --bins --tests --examples; \
	fi
	$(CARGO) test --workspace --doc
	@$(MAKE) --no-print-directory pytest

reproduce: deps
	$(CARGO) run --release -p railwear-cli -- reproduce --out out/paper

bench: deps
	$(CARGO) bench --workspace

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

venv: $(VENV)/.installed

$(VENV)/.installed: requirements-dev.txt | deps
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q -r requirements-dev.txt
	touch $@

# railwear.fmu: modelDescription.xml, binaries/x86_64-linux/railwear.so
# (the C ABI's library, which exports the FMI 3.0 functions), documentation.
fmu: deps
	$(CARGO) build -p railwear-capi --profile test --lib --example fmu_description
	mkdir -p target/fmu
	target/debug/examples/fmu_description target/fmu/modelDescription.xml
	strip --strip-debug -o target/fmu/railwear.so $(CAPI_LIB)
	python3 scripts/package-fmu.py target/fmu/modelDescription.xml target/fmu/railwear.so \
		docs/embedding.md railwear.fmu

# FMPy validates the FMU and co-simulates it against the E4 run of
# railwear_sim::run_plant (what `railwear simulate` runs).
fmu-test: fmu venv
	$(CARGO) run -q -p railwear-capi --profile test --example e4_reference -- target/fmu/e4-reference.csv
	$(VENV)/bin/fmpy validate railwear.fmu
	$(PYTHON) crates/capi/tests/fmu/check_fmu.py railwear.fmu target/fmu/e4-reference.csv

# The Python package: built by maturin into .venv (release: maturin's test
# profile would build a test harness, not the module; the release build shares
# target/ with `make reproduce`), then its tests, which compare it with the
# command line that nextest has just built.
pytest: deps venv
	CARGO_TARGET_DIR="$(CURDIR)/target" VIRTUAL_ENV="$(CURDIR)/$(VENV)" \
		PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(VENV)/bin/maturin develop --release --quiet
	CARGO_TARGET_DIR="$(CURDIR)/target" $(PYTHON) -m pytest -q python/tests
