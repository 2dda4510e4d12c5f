# swarmevo — every target sets up .venv by itself when needed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

# Nothing leaves the machine; a local Ray stays on loopback.
export RAY_USAGE_STATS_ENABLED := 0
export RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER := 0

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

# Until the service lands: one scripted episode of the paper world, its metrics and its replay picture.
run: $(STAMP)
	mkdir -p var
	$(BIN)/swarmevo simulate --scripted --seed 1
	$(BIN)/swarmevo replay --scripted --seed 1 --out var/replay-scripted.png
	@echo "open var/replay-scripted.png"

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/swarmevo bench sim --json

clean:
	rm -rf $(VENV) var .pytest_cache .hypothesis
