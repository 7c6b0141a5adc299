# wiregrasp: `make demo` runs the main job, `make test` runs the tests.
# Both create .venv and install the project on first use, and again when pyproject.toml changes.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test test-quick lint model self-mask golden clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wiregrasp demo

DOCTESTS := conventions.py assets sim detector controller

test: $(STAMP)
	$(VENV)/bin/ruff check conventions.py assets sim detector controller tests
	$(VENV)/bin/python -m pytest -q -n auto --dist loadfile
	$(VENV)/bin/python -m pytest -q --doctest-modules $(DOCTESTS)

# The tests without the `slow` marker and the docstrings' examples: for the edit-test loop.
test-quick: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n auto --dist loadfile -m "not slow"
	$(VENV)/bin/python -m pytest -q --doctest-modules $(DOCTESTS)

# Rebuilds the bundled detector models from generated sets: the paper's AHSL
# (assets/models/ahsl_default.npz), the HOG + SVM baseline (assets/models/hogsvm_default.npz),
# ahsl-plus (assets/models/ahslplus_default.npz) and wire-net
# (assets/models/wirenet_default.onnx, on ahsl-plus's sets with its defaults, about 20 min on
# one core; PyTorch, which the test extra installs: docs/wire-net.md).
model: $(STAMP)
	$(VENV)/bin/wiregrasp generate --set A --count 350 --seed 100 --out data/train_A --workers 2
	$(VENV)/bin/wiregrasp generate --set B --count 350 --seed 100 --out data/train_B --workers 2
	$(VENV)/bin/wiregrasp generate --set A --count 600 --seed 4100 --out data/train_A2 --workers 2
	$(VENV)/bin/wiregrasp generate --set B --count 600 --seed 4600 --out data/train_B2 --workers 2
	$(VENV)/bin/wiregrasp generate --set A --count 1000 --seed 8100 --out data/train_A3 --workers 2
	$(VENV)/bin/wiregrasp generate --set B --count 1000 --seed 8600 --out data/train_B3 --workers 2
	$(VENV)/bin/wiregrasp train --method ahsl --data data/train_A data/train_B --per-image 2 \
		--out assets/models/ahsl_default.npz
	$(VENV)/bin/wiregrasp train --method hog-svm --data data/train_A data/train_B --per-image 2 \
		--out assets/models/hogsvm_default.npz
	$(VENV)/bin/wiregrasp train --method ahsl-plus \
		--data data/train_A data/train_A2 data/train_A3 data/train_B data/train_B2 data/train_B3 \
		--out assets/models/ahslplus_default.npz
	$(VENV)/bin/wiregrasp train --method wire-net \
		--data data/train_A data/train_A2 data/train_A3 data/train_B data/train_B2 data/train_B3 \
		--out assets/models/wirenet_default.onnx

# Rebuilds the robot's camera-frame self mask (assets/robot/self_mask.png) from the arm model.
self-mask: $(STAMP)
	$(VENV)/bin/wiregrasp self-mask --out assets/robot/self_mask.png

# Renders the golden frames (assets/golden) again: after a change of the world made on
# purpose; the commit that holds them says why.
golden: $(STAMP)
	$(VENV)/bin/python -m controller.app.golden

lint: $(STAMP)
	$(VENV)/bin/ruff check conventions.py assets sim detector controller tests

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
