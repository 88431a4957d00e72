# Two commands for a fresh machine (see README.md):
#   make demo   set up .venv and run the main job on the embedded default
#   make test   set up .venv and headless Chromium, run the whole test suite (what CI runs)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup browser demo test test-fast bench clean

setup: $(STAMP)

# torch is pinned and installed first so pip takes the local CPU wheel and never a
# multi-GB CUDA build (see ../shared/docs/stack.md). Re-runs only when pyproject changes.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# the seed's figures, then the units demo: 40 gearboxes over their life, a boosting detector
# on baseline-relative features and a CNN on the whitened TSA residual, scored on held-out
# units; the registry's candidate (the better validation score) is promoted to champion, so
# `python -m gearml.predict` finds models:/gearml-detector@champion
demo: $(STAMP)
	$(PY) -m gearml.demo
	$(PY) -m gearml.generate experiment=demo_units
	$(PY) -m gearml.train experiment=demo_units
	$(PY) -m gearml.train experiment=demo_units_cnn
	$(PY) -m gearml.registry promote gearml-detector @candidate
	$(PY) -m gearml.registry promote gearml-grader @candidate

# The MLflow UI browser test (tests/tracking/test_mlflow_ui.py) drives headless Chromium:
# Debian's `chromium` package, installed here when make runs as root with apt-get (CI
# containers, .ci/run); otherwise the one line to run is printed and that test is skipped with
# the same line as its reason. With CI=true (.ci/run) a missing browser fails the test instead.
BROWSER_INSTALL := sudo apt-get install chromium
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium >/dev/null; \
	else \
	  echo "note: no chromium on PATH; the MLflow UI browser test needs it: $(BROWSER_INSTALL)" >&2; \
	fi

# two pytest-xdist workers (this project's reference machine has 2 cores; each worker
# builds its own session dataset and models, tests/conftest.py)
test: $(STAMP) browser
	$(PY) -m pytest -n 2

test-fast: $(STAMP)
	$(PY) -m pytest -m "not slow" -n 2

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) data/demo
