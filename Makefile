# splitbottom: set-up and entry points.  `make demo` and `make test` bootstrap everything
# on a fresh Debian machine: the virtualenv, the package with all its extras, and the Debian
# packages `liggghts`, `chromium` and the EGL/Mesa libraries of off-screen rendering.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
DEMO_DIR ?= demo_out
# numba compiles each kernel once into this cache; later runs (and test workers) load it.  It
# is the `splitbottom` command's own default (splitbase.numbacache.default_cache_dir), so the
# kernels `make bootstrap` compiles are the ones every later command loads.
export NUMBA_CACHE_DIR ?= $(or $(XDG_CACHE_HOME),$(HOME)/.cache)/splitbottom/numba

BARE_VENV := .venv-bare
BARE_RUN := $(CURDIR)/tests/data/contacts_run

.PHONY: bootstrap kernels liggghts chromium render venv bare demo test lint docs bench clean

bootstrap: venv liggghts chromium render kernels

# the band-model kernels compiled once into $(NUMBA_CACHE_DIR) (about a minute the first time,
# announced; a few seconds to load them when the cache is warm)
kernels: venv
	$(BIN)/python -m bandmodel.warm

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all,test]'
	touch $@

# $(call apt_ensure,PROBE,PACKAGES,WHY): run the shell test PROBE; when it fails, install the Debian
# PACKAGES (one `apt-get update` first, as a fresh machine has no package lists yet)
define apt_ensure
	@if $(1) >/dev/null 2>&1; then \
	  echo "$(3): found"; \
	else \
	  echo "$(3): installing the Debian package(s) $(2)"; \
	  $(SUDO) apt-get update -qq && \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(2); \
	fi
endef

liggghts:
	$(call apt_ensure,command -v liggghts,liggghts,liggghts)

# headless Chromium: the report test renders index.html in it (tests/analysis/report/test_report.py)
chromium:
	$(call apt_ensure,command -v chromium,chromium,chromium)

# off-screen rendering of the report's 3D snapshot (analysis/snapshot.py): VTK's EGL window,
# rendered in software by Mesa when there is no display and no GPU
RENDER_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri
render:
	$(call apt_ensure,dpkg -s $(RENDER_PACKAGES),$(RENDER_PACKAGES),EGL/Mesa for off-screen rendering)

# `pip install .` without extras (no dask, no pyvista/VTK) into a fresh $(BARE_VENV), then
# `splitbottom analyze` of a small run of tests/data in a temporary directory: the core works
# alone.  setuptools builds in ./build, emptied first so that no module removed from the source
# lingers there and gets installed.
bare:
	rm -rf $(BARE_VENV) build
	$(PYTHON) -m venv $(BARE_VENV)
	$(BARE_VENV)/bin/python -m pip install --quiet .
	rm -rf build
	@out=$$(mktemp -d) && trap 'rm -rf "$$out"' EXIT && cd "$$out" && \
	  if $(CURDIR)/$(BARE_VENV)/bin/python -c "import importlib.util as u, sys; \
	    sys.exit(any(u.find_spec(m) for m in ('dask', 'distributed', 'pyvista', 'vtk')))"; \
	  then echo "bare: no dask, distributed, pyvista or vtk installed"; \
	  else echo "bare: an optional dependency was installed by 'pip install .'"; exit 1; fi && \
	  $(CURDIR)/$(BARE_VENV)/bin/splitbottom analyze $(BARE_RUN) -o "$$out/analysis" \
	    --no-progress && \
	  test -s "$$out/analysis/widths.csv" && test -s "$$out/analysis/summary.json" && \
	  echo "bare: splitbottom analyze wrote widths.csv and summary.json"

demo: bootstrap
	$(BIN)/splitbottom demo -o $(DEMO_DIR)

lint: venv
	$(BIN)/ruff check .

# the documentation site (docs/_build/html/index.html); warnings are errors, so that `make test`
# catches broken docstrings, examples and generated pages; the generated API pages are made anew
# each time, so that a moved module leaves no stale page behind; docs/tutorial.rst runs its commands
# (a tiny DEM ensemble, its analysis and calibration: about a minute), hence LIGGGHTS
docs: venv liggghts
	rm -rf docs/api
	$(BIN)/sphinx-build -W --keep-going -b html docs docs/_build/html

# pytest-xdist on TEST_WORKERS processes (2 halves the wall time on 2 cores); the numba kernels are
# compiled once before the workers start, and each worker gets its own copy of that cache
# (tests/conftest.py), as numba's on-disk cache is not safe to write from several processes
TEST_WORKERS ?= 2
test: bootstrap bare lint docs
	$(BIN)/python tests/support/warmup.py
	$(BIN)/python -m pytest -n $(TEST_WORKERS) $(PYTEST_ARGS)

bench: bootstrap
	$(BIN)/splitbottom bench band
	$(BIN)/splitbottom bench read
	$(BIN)/splitbottom bench dem

clean:
	rm -rf $(VENV) $(BARE_VENV) build $(DEMO_DIR) .pytest_cache
