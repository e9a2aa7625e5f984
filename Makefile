# Two commands do all the set-up on a fresh machine (each creates .venv when it is missing):
#   make demo   runs the main job (walk at 0.5 m/s in MuJoCo, the full MPC -> ERG -> QP stack, and the
#               thesis's drop-walk: metrics, replay, plots in out/walk and out/drop-walk)
#   make test   runs the tests
#   make docs   builds the documentation site (strict) into site/
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test docs urdf clean native

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,docs]"
	touch $@

# the C++ whole-body tick (harpy_wbc/native): compiled once per source version, about 1.5 min; a no-op when built
native: $(BIN)/.installed
	$(BIN)/python -m harpy_wbc.native || echo "warning: the C++ tick was not built; the Python path runs (about 3x slower)"

demo: native
	$(BIN)/harpy-wbc info
	$(BIN)/harpy-wbc run walk --set speed=0.5 --duration 10 --json out/walk/metrics.json --html out/walk/replay.html --plots out/walk
	$(BIN)/harpy-wbc run drop-walk --json out/drop-walk/metrics.json --html out/drop-walk/replay.html --plots out/drop-walk

test: native
	$(BIN)/python -m pytest

docs: $(BIN)/.installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

urdf: $(BIN)/.installed
	$(BIN)/python scripts/generate_urdf.py

clean:
	rm -rf $(VENV) build *.egg-info harpy_wbc/native/_build
