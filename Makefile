# Two commands do all the set-up on a fresh machine (each creates .venv when it is missing):
#   make demo   runs the main job (walk at 0.5 m/s in MuJoCo, the full MPC -> ERG -> QP stack, and the
#               thesis's drop-walk: metrics, replay, plots in out/walk and out/drop-walk)
#   make test   runs the tests
#   make docs   builds the documentation site (strict) into site/
#   make results  measures the benchmarks and writes docs/results.md and the docs' figures from them
# The install compiles the C++ whole-body tick (CMakeLists.txt, through scikit-build-core; about 2 min, needs a
# C++17 compiler); it is compiled again when its source changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test docs results urdf clean lint

$(BIN)/.installed: pyproject.toml CMakeLists.txt cmake/daqp.cmake harpy_wbc/native/wbc_tick.cpp
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# the build backend's own requirements in the venv, then an editable build against them (no isolated build
	# environment: its paths stay the same between builds, so a re-install recompiles only what changed)
	$(BIN)/python -m pip install --quiet $$($(BIN)/python -c "import tomllib; print(' '.join(tomllib.load(open('pyproject.toml', 'rb'))['build-system']['requires']))")
	$(BIN)/python -m pip install --quiet --no-build-isolation -e ".[test,docs]"
	touch $@

demo: $(BIN)/.installed
	$(BIN)/harpy-wbc info
	$(BIN)/harpy-wbc run walk --set speed=0.5 --duration 10 --json out/walk/metrics.json --html out/walk/replay.html --plots out/walk --log out/walk/log.parquet
	$(BIN)/harpy-wbc run drop-walk --json out/drop-walk/metrics.json --html out/drop-walk/replay.html --plots out/drop-walk --log out/drop-walk/log.parquet

test: $(BIN)/.installed
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

lint: $(BIN)/.installed
	$(BIN)/lint-imports

docs: $(BIN)/.installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# the results page from the benchmarks' JSON (about 20 min on 2 cores), and the docs' figures and replays
results: $(BIN)/.installed
	HARPY_WBC_MPC_BUDGET_S=10 $(BIN)/python benchmarks/locomotion_goals.py --json out/locomotion_goals.json
	$(BIN)/python benchmarks/push_ratio.py --deterministic --json out/push_ratio.json
	$(BIN)/harpy-wbc sweep push --grid impulse_ns=2,4,6 --grid direction_deg=-90,0,90,180 --duration 7 --out out/campaign_pushes
	$(BIN)/harpy-wbc sweep --spec campaigns/single_faults.toml --out out/single_faults
	$(BIN)/harpy-wbc sweep --spec campaigns/robustness.toml --out out/robustness
	$(BIN)/python scripts/make_results.py
	$(BIN)/python scripts/make_doc_figures.py

urdf: $(BIN)/.installed
	$(BIN)/python scripts/generate_urdf.py

clean:
	rm -rf $(VENV) build *.egg-info
