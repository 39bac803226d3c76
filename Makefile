# `make demo` and `make test` each set up .venv on first use (python3 -m venv) and reinstall only
# when pyproject.toml changes (the package is installed editable, so code changes need nothing).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# make demo VIEW=0: check the files the viewer would show, without serving them.
VIEW ?= 1
# The viewer's browser test (tests/test_viewer_browser.py) opens the page in it.
CHROMIUM := /usr/bin/chromium

.PHONY: demo test lint clean

# The demo ends serving the viewer until Ctrl-C. An infeasible plan exits 1 but is written, with its
# report: the viewer shows it all the same.
demo: $(VENV)/.installed-run
	$(BIN)/fpjax info dome
	$(BIN)/fpjax allocate dome --airs 2 -o runs/demo/dome.alloc.json
	-$(BIN)/fpjax plan runs/demo/dome.alloc.json -o runs/demo/dome.plan.json
	$(BIN)/fpjax view runs/demo $(if $(filter 0,$(VIEW)),--no-view)

test: $(VENV)/.installed-dev $(CHROMIUM)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest -n 2 --dist loadgroup

lint: $(VENV)/.installed-dev
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed-run: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet --disable-pip-version-check -e .
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $@ $(VENV)/.installed-run

$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ]; then \
		apt-get install -y chromium || (apt-get update && apt-get install -y chromium); \
	else \
		echo "make test needs chromium for the viewer's browser test: sudo apt-get install -y chromium" >&2; exit 1; \
	fi

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
