# Two entry points: `make run` (the main job) and `make test`. Each creates .venv if needed.
# `make test-fast` leaves out the tests marked slow (more than about 3 s each).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: run test test-fast bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,mujoco]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/biped compare

test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP)
	$(PY) benchmarks/bench_solve.py

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
