# splitbottom: set-up and entry points.  `make demo` and `make test` bootstrap everything
# on a fresh Debian machine: the virtualenv, the package, and the Debian `liggghts` package.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
DEMO_DIR ?= demo_out
# numba compiles each kernel once into this cache; later runs (and test workers) load it.
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache

.PHONY: bootstrap liggghts chromium venv demo test lint docs bench clean

bootstrap: venv liggghts chromium

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

# $(call apt_install,COMMAND,PACKAGE): install the Debian PACKAGE unless COMMAND is on PATH
# (apt-get update first: a fresh machine's package lists are empty)
define apt_install
@if command -v $(1) >/dev/null 2>&1; then \
  echo "$(1): $$(command -v $(1))"; \
else \
  echo "$(1) not on PATH: installing the Debian package $(2)"; \
  $(SUDO) apt-get update -qq && \
  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(2); \
fi
endef

liggghts:
	$(call apt_install,liggghts,liggghts)

# headless Chromium: the report test renders index.html in it (tests/analysis/test_htmlreport.py)
chromium:
	$(call apt_install,chromium,chromium)

demo: bootstrap
	$(BIN)/splitbottom demo -o $(DEMO_DIR)

lint: venv
	$(BIN)/ruff check .

# the documentation site (docs/_build/html/index.html); warnings are errors, so that `make test`
# catches broken docstrings, examples and generated pages; the generated API pages are made anew
# each time, so that a moved module leaves no stale page behind
docs: venv
	rm -rf docs/api
	$(BIN)/sphinx-build -W --keep-going -b html docs docs/_build/html

# pytest-xdist on TEST_WORKERS processes (2 halves the wall time on 2 cores); the numba kernels are
# compiled once before the workers start, and each worker gets its own copy of that cache
# (tests/conftest.py), as numba's on-disk cache is not safe to write from several processes
TEST_WORKERS ?= 2
test: bootstrap lint docs
	$(BIN)/python tests/support/warmup.py
	$(BIN)/python -m pytest -n $(TEST_WORKERS) $(PYTEST_ARGS)

bench: bootstrap
	$(BIN)/splitbottom bench band
	$(BIN)/splitbottom bench read
	$(BIN)/splitbottom bench dem

clean:
	rm -rf $(VENV) $(DEMO_DIR) .pytest_cache
