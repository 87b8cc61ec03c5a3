# Quick start: `make demo`, then `make test`. Only python3 is needed on the machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test test-slow bench venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m drake_grasp pipeline --object bottle1 --replay $(OUT)/demo.html

test: $(STAMP)
	$(PY) -m ruff check drake_grasp tests benchmarks diagrams models
	$(PY) -m pytest -q -m "not slow" -p no:cacheprovider

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow -p no:cacheprovider

bench: $(STAMP)
	$(PY) benchmarks/sim_speed.py --out $(OUT)/bench

clean:
	rm -rf $(OUT) .pytest_cache
