# Tasks (each installs what it needs first):
#   make run     the main job: the paper's study, end to end in the simulated work cell
#   make test    lint, type-check and the test suite
#   make bench   the benchmarks, results to docs/benchmarks.md (reading, learning, fuzzing, studio)
#   make fmt     format the code
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint browser bench fmt clean

# Debian packages for offscreen rendering on the CPU (EGL through Mesa's llvmpipe), and the
# browser the studio's tests drive (Playwright uses it; it never downloads one).
GL_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri
BROWSER_PACKAGES := chromium

# $(call debian,PACKAGES,WHY): install those of PACKAGES that are missing (as root or by sudo).
define debian
	@missing=$$(for p in $(1); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing $$missing $(2)"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
endef

$(STAMP): pyproject.toml
	$(call debian,$(GL_PACKAGES),for offscreen rendering)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	@# Bytecode up front: a one-shot command should not compile demoplan on every run.
	$(BIN)/python -m compileall -q src
	$(BIN)/python -m demoplan.robots.assets
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/demoplan study

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy

browser:
	$(call debian,$(BROWSER_PACKAGES),for the studio's browser tests)

# pytest exits 5 when it collected no test: that is a failure here, not a pass.
test: lint browser
	@$(BIN)/pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests"; exit 1; fi; exit $$rc

bench: $(STAMP) browser
	$(BIN)/python benchmarks/planning.py
	$(BIN)/python benchmarks/perception.py
	$(BIN)/python benchmarks/execution.py
	$(BIN)/python benchmarks/stacking.py
	$(BIN)/python benchmarks/tasks.py
	$(BIN)/python benchmarks/learning.py
	$(BIN)/python benchmarks/fuzz.py
	$(BIN)/python benchmarks/studio.py

fmt: $(STAMP)
	$(BIN)/ruff check --fix src tests benchmarks
	$(BIN)/ruff format src tests benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
