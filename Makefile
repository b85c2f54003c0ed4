# Two entry points for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench clean clean-cache

venv: $(STAMP)

# Reinstall only when the project's declaration changes.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: venv
	$(BIN)/axisrig demo --out out

test: venv
	$(BIN)/python -m pytest -q

bench: venv
	$(BIN)/axisrig bench plan

# numba's on-disk cache checks only the file of the function it caches, not the functions
# it inlines from other modules: after editing a compiled module, drop the cache.
clean-cache:
	find planner robot drives ident sim_bus -name '*.nb[ic]' -delete

clean: clean-cache
	rm -rf $(VENV) out build *.egg-info
