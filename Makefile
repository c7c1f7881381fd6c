# keepaway-bench: the commands the README names. Everything installs into .venv with constraints.txt.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install run test bench fidelity clean

$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# the main job, short: 200 episodes of the hand-coded keepers on 3v2 20x20 (about a minute with compilation)
run: $(STAMP)
	$(BIN)/keepaway-bench eval task=3v2 algorithm=handcoded episodes=200 seed=0

# the test suite; pytest's own exit code is kept (5 = no tests collected fails the target)
test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/keepaway-bench bench

# the README fidelity tables (results/fidelity/fidelity.md): benchmark policies under each perception mode
fidelity: $(STAMP)
	$(BIN)/python -m keepaway_bench.experiment.fidelity episodes=2000 seed=0 out=results/fidelity

clean:
	rm -rf $(VENV) outputs build *.egg-info $${XDG_CACHE_HOME:-$$HOME/.cache}/keepaway-bench
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
