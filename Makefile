# swarmevo — every target sets up .venv by itself when needed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

# Nothing leaves the machine; a local Ray stays on loopback.
export RAY_USAGE_STATS_ENABLED := 0
export RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER := 0

.PHONY: run test test-fast lint docs bench clean browser compose docker image postgres

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

# The embedded default: api + coordinator + local Ray + SQLite under var/, with a demo run to watch at
# http://127.0.0.1:8000/ and the shipped reference champions imported (Ctrl-C stops it; the run resumes where
# it stopped on the next start).
run: $(STAMP)
	mkdir -p var
	$(BIN)/swarmevo db upgrade
	$(BIN)/swarmevo serve --demo

# The dashboard test drives Debian's chromium through Playwright (never a downloaded browser).
browser:
	@command -v chromium >/dev/null 2>&1 || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium; }

# The PostgreSQL backend's tests start a server of their own from Debian's binaries (tests/postgres.py);
# installing the package starts none here (no init system), and the tests use no other.
postgres:
	@ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends postgresql; }

# The compose file is validated by Debian's docker-compose (tests/test_compose_config.py).
compose:
	@command -v docker-compose >/dev/null 2>&1 || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends docker-compose; }

# The container test (tests/e2e/test_containers.py) starts a Docker daemon of its own (no bridge, host
# networking on loopback) and builds the image itself; it needs Debian's docker.io and debootstrap.
docker:
	@{ command -v dockerd && command -v debootstrap; } >/dev/null 2>&1 || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends docker.io debootstrap; }

# The image of the Dockerfile, built on that daemon (the base image made from Debian's packages when no
# registry answers).
image: $(STAMP) docker
	$(BIN)/python -m tests.e2e.docker_host image

# ruff's rules and format (pyproject.toml [tool.ruff]), the import contracts, and mypy on storage/,
# services/es/ and api/ ([tool.mypy]).
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/mypy

# The documentation site (mkdocs.yml) into site/; --strict: a broken link or a page missing from the nav fails.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

test: lint browser compose docker postgres
	$(BIN)/python -m pytest

# The inner loop: everything but the tests marked slow (end-to-end servers, clusters, containers, browsers).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow and not postgres"

bench: $(STAMP)
	$(BIN)/swarmevo bench sim --json

clean:
	rm -rf $(VENV) var .pytest_cache .hypothesis
