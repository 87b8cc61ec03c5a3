# Quick start: `make demo`, then `make test`. Only python3 is needed on the machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out
# The exact versions the tests passed with; `make upgrade` refreshes them.
CONSTRAINTS := constraints.txt

.PHONY: demo test test-slow bench venv upgrade clean

venv: $(STAMP)

$(STAMP): pyproject.toml $(CONSTRAINTS)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -c $(CONSTRAINTS) pip
	$(PY) -m pip install -q -c $(CONSTRAINTS) -e ".[test]"
	touch $(STAMP)

# Re-resolve every dependency from pyproject.toml in a fresh venv, run the tests, and only if
# they pass rewrite constraints.txt. If they fail, constraints.txt is unchanged: `rm -rf .venv &&
# make venv` restores the pinned environment.
upgrade:
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	$(PY) -m ruff check drake_grasp tests benchmarks diagrams models
	$(PY) -m pytest -q -m "not slow" -p no:cacheprovider
	{ sed -n '/^#/p' $(CONSTRAINTS); $(PY) -m pip freeze --all --exclude drake_grasp --exclude setuptools --exclude wheel | grep -v '^#'; } > $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)
	touch $(STAMP)
	git --no-pager diff --stat -- $(CONSTRAINTS) || true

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
