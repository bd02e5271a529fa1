# railwear: set-up, tests and the paper's experiments.
#
#   make test        install what is missing, then run the whole test suite
#   make reproduce   install what is missing, then reproduce the paper into out/paper/
#   make bench       the criterion benchmarks
#   make venv        .venv/ with requirements-dev.txt (maturin, pytest, numpy)
#   make pytest      build the Python package into .venv/ and run python/tests

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build needs: SUNDIALS (CVODE), libclang for bindgen,
# and DejaVu Sans for the text in the PNG figures.
DEB_PACKAGES := libsundials-dev libclang-dev fonts-dejavu-core

.PHONY: deps test reproduce bench lint venv pytest

deps:
	@./scripts/install-deps.sh $(DEB_PACKAGES)

test: deps
	@if $(CARGO) nextest --version >/dev/null 2>&1; then \
		$(CARGO) nextest run --workspace --no-fail-fast; \
	else \
		$(CARGO) test --workspace --no-fail-fast --lib --bins --tests --examples; \
	fi
	$(CARGO) test --workspace --doc
	@$(MAKE) --no-print-directory pytest

# The Python package: a virtual environment with the pinned build and test
# tools, the package built into it by maturin (release, into the workspace's
# own target/ so that the Rust and Python builds share what they can), and
# its tests, which compare it with the command line built above.
PYTHON ?= python3
VENV := .venv

venv: $(VENV)/.installed

$(VENV)/.installed: requirements-dev.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements-dev.txt
	@touch $@

pytest: deps venv
	CARGO_TARGET_DIR="$(CURDIR)/target" VIRTUAL_ENV="$(CURDIR)/$(VENV)" \
		PATH="$(CURDIR)/$(VENV)/bin:$$PATH" maturin develop --release --quiet
	CARGO_TARGET_DIR="$(CURDIR)/target" $(VENV)/bin/python -m pytest -q python/tests

reproduce: deps
	$(CARGO) run --release -p railwear-cli -- reproduce --out out/paper

bench: deps
	$(CARGO) bench --workspace

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
