# Two commands for a fresh machine (see README.md):
#   make demo   set up .venv and run the main job on the embedded default
#   make test   set up .venv and run the whole test suite (what CI runs; the MLflow UI
#               browser test needs Debian's chromium, which .ci/run installs)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup demo test test-fast bench clean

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

# two pytest-xdist workers (this project's reference machine has 2 cores; each worker
# builds its own session dataset and models, tests/conftest.py)
test: $(STAMP)
	$(PY) -m pytest -n 2

test-fast: $(STAMP)
	$(PY) -m pytest -m "not slow" -n 2

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) data/demo
