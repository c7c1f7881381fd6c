# keepaway-bench: the commands the README names. Everything installs into .venv with constraints.txt.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install run test chromium bench fidelity clean

$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# the main job, short: 200 episodes of the hand-coded keepers on 3v2 20x20 (about a minute with compilation)
run: $(STAMP)
	$(BIN)/keepaway-bench eval task=3v2 algorithm=handcoded episodes=200 seed=0

# the test suite; pytest's own exit code is kept (5 = no tests collected fails the target). The replay
# test opens an HTML file in headless Chromium: Debian's package, installed here when missing and apt-get
# can (root); without it that test is skipped, unless KEEPAWAY_REQUIRE_CHROMIUM=1 (CI) makes it fail.
test: $(STAMP) chromium
	$(BIN)/python -m pytest -q

chromium:
	@command -v chromium >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
		echo "chromium not installed: the HTML replay screenshot test will be skipped"

bench: $(STAMP)
	$(BIN)/keepaway-bench bench

# the README fidelity tables (results/fidelity/fidelity.md): benchmark policies under each perception mode,
# classic profile, version 0 (the committed tables; the tool's own defaults are the default task's)
fidelity: $(STAMP)
	$(BIN)/python -m keepaway_bench.experiment.fidelity episodes=2000 seed=0 profile=classic version=0 out=results/fidelity

clean:
	rm -rf $(VENV) outputs build *.egg-info $${XDG_CACHE_HOME:-$$HOME/.cache}/keepaway-bench
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
