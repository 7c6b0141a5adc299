# wiregrasp: `make demo` runs the main job, `make test` runs the tests.
# Both create .venv and install the project on first use, and again when pyproject.toml changes.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wiregrasp demo

test: $(STAMP)
	$(VENV)/bin/ruff check sim detector controller tests
	$(VENV)/bin/python -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check sim detector controller tests

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
