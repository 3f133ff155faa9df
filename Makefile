# Two entry points: `make run` (the main job) and `make test`. Each creates .venv if needed.
# `make test-fast` leaves out the tests marked slow (more than about 3 s each).
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: run test test-fast bench clean constraints

# Reproducible installs: the tested versions pinned by constraints.txt (pyproject.toml keeps
# ranges for library users).
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test,mujoco]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/biped compare

test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP)
	$(PY) benchmarks/bench_solve.py

# after a deliberate upgrade in .venv and a passing `make test`: pin what was tested
constraints: $(STAMP)
	{ sed -n '/^#/p' constraints.txt; $(PY) -m pip freeze --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
