# neckid: two commands take a fresh clone to a trained, deployed model and to a
# green test run. Everything installs into .venv from pyproject.toml, pinned by
# constraints.txt.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: all setup demo test bench clean

all: test

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[all]"
	touch $(STAMP)

setup: $(STAMP)

## demo: the thesis's study on the virtual neck through the CAN stack (a few minutes; see README)
demo: $(STAMP)
	$(BIN)/neckid demo --out runs/demo

## test: the whole test suite (what CI runs)
test: $(STAMP)
	$(BIN)/python -m pytest -q

## bench: every benchmark (minutes; `neckid bench train` runs the 15-minute scikit-learn baseline)
bench: $(STAMP)
	$(BIN)/neckid bench kinematics
	$(BIN)/neckid bench twin
	$(BIN)/neckid bench io
	$(BIN)/neckid bench train

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
