# Everything installs itself on first use: `make test` on a fresh clone works.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: install test train bench lint clean figures table animation

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	# torch first: torchrl's compiled extension needs exactly this build (see shared notes)
	$(BIN)/pip install -q torch==2.14.1
	$(BIN)/pip install -q -e ".[dev,distributed]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest tests

train: $(STAMP)
	$(BIN)/python -m runway_rl.train

bench: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/learner_throughput.py

figures: $(STAMP)
	$(BIN)/python -m runway_rl.figures --results results --out figures

table: $(STAMP)
	$(BIN)/python -m runway_rl.table --results results --out figures

animation: $(STAMP)
	$(BIN)/python -m runway_rl.animate --out figures/flight_2q_failure.gif

lint: $(STAMP)
	$(BIN)/ruff check runway_rl tests benchmarks

clean:
	rm -rf $(VENV) outputs multirun
