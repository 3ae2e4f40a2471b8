# pipetrack task runner: used by people and by CI alike.
#
# The virtual environment is built from the lock file, requirements/lock.txt:
# exact versions of every dependency, every extra and the build backend, so a
# fresh machine installs what was tested. `make lock` re-makes the lock from
# pyproject.toml and requirements/tools.in; `make test-latest` tests against
# the newest releases in a throw-away environment, to see drift early.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements/lock.txt
TOOLS := requirements/tools.in
CONSTRAINTS := requirements/constraints.txt
# Where the CPU-only torch wheel lies on the project's machines (see
# requirements/constraints.txt); used by `make lock` when the folder exists.
TORCH_WHEELS ?= /opt/wheels
LATEST := .venv-latest
# Every extra the tests use; the lock holds them all.
EXTRAS := dev,train,mavlink,ros,distributed,video
PIP := python -m pip --disable-pip-version-check

.PHONY: venv demo test lint format bench segmenter lock test-latest clean

venv: $(STAMP)

# A changed pyproject.toml or lock rebuilds the environment from nothing, so
# it never keeps a package the lock dropped. --no-deps: the lock is complete
# (pip check proves it), so pip resolves nothing of its own.
$(STAMP): pyproject.toml $(LOCK)
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/$(PIP) install --quiet --no-deps "$$(grep -E '^pip==' $(LOCK))"
	$(BIN)/$(PIP) install --quiet --no-deps -r $(LOCK)
	$(BIN)/$(PIP) install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/$(PIP) check
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pipetrack demo --closed-loop straight

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy src

format: $(STAMP)
	$(BIN)/ruff check --fix src tests benchmarks
	$(BIN)/ruff format src tests benchmarks

test: lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# Re-make the shipped segmenter (docs/vision.md, "The learned method"): the
# scenes, then the training, scored on the realset when it is there. The model
# and its JSON land in $(SEGMENTER); copy both to src/pipetrack/data/ to ship them.
# 6-40 minutes on the shared 2-core machine, depending on its load; --minutes 40
# only guards the 45-minute budget (its JSON says when it stopped early).
SEGMENTER := pipetrack-out/segmenter
segmenter: $(STAMP)
	$(BIN)/pipetrack dataset --n 2000 --out $(SEGMENTER)/scenes --seed 1 --workers 2 --negatives 0.3
	$(BIN)/pipetrack vision train --data $(SEGMENTER)/scenes --out $(SEGMENTER)/segmenter.onnx \
		--epochs 16 --seed 0 --threads 2 --crop 112x160 --minutes 40

# Re-make the lock from the newest releases that satisfy pyproject.toml, one
# version per package wherever the supported Pythons allow it.
lock: $(STAMP)
	$(BIN)/uv pip compile pyproject.toml $(TOOLS) -c $(CONSTRAINTS) --all-extras --universal \
		--fork-strategy fewest --python-version 3.11 --upgrade --quiet \
		$(if $(wildcard $(TORCH_WHEELS)),--find-links $(TORCH_WHEELS)) \
		--custom-compile-command "make lock" -o $(LOCK)

# Lint and tests on the newest releases (not the lock), in a throw-away venv.
test-latest:
	rm -rf $(LATEST)
	$(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/$(PIP) install --quiet --upgrade pip
	$(LATEST)/bin/$(PIP) install --quiet --upgrade -e '.[$(EXTRAS)]' -c $(CONSTRAINTS)
	$(LATEST)/bin/ruff check src tests benchmarks
	$(LATEST)/bin/mypy src
	PIPETRACK_UNLOCKED=1 $(LATEST)/bin/python -m pytest -q -p no:cacheprovider
	rm -rf $(LATEST)

clean:
	rm -rf $(VENV) $(LATEST) build dist .pytest_cache .mypy_cache .ruff_cache pipetrack-out
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
