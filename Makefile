# Every target creates (or reuses) the local virtual environment .venv first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

# The README's main job: a short island-model evolution of the frisbee task with the default EA.
# 6 islands x 128 individuals, 9 robots x 60 s per evaluation, 16 minutes of experiment time
# (79 generations, the last 7 racing the elite; 7 real-swarm segments), then the fresh step: about 3 minutes on
# 2 quiet cores.
EVOLVE_ARGS ?= --islands 6 --pop 128 --seed 1 --out runs/quickstart-$$(date +%Y%m%d-%H%M%S)

.PHONY: evolve test lint bench mutate clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,dev]'
	touch $(STAMP)

evolve: $(STAMP)
	$(BIN)/btc evolve $(EVOLVE_ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy btlang runtime

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,dev,bench]'
	$(BIN)/python benchmarks/calibration.py
	$(BIN)/python benchmarks/baselines.py
	$(BIN)/python benchmarks/simulator.py
	$(BIN)/python benchmarks/reducer.py
	$(BIN)/python benchmarks/evolution.py
	$(BIN)/python benchmarks/analysis.py
	$(BIN)/python benchmarks/tune.py
	$(BIN)/python benchmarks/scaleout.py

# Mutation testing (slow, not in CI): the modules and tests named in pyproject.toml [tool.mutmut].
mutate: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,dev,mutate]'
	rm -rf mutants
	$(BIN)/mutmut run || true
	$(BIN)/python tools/recheck_survivors.py

clean:
	rm -rf $(VENV) .cache .pytest_cache .hypothesis mutants
