# Everything installs itself on first use: `make test` on a fresh clone works.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: install test train bench lint clean figures table animation

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	# a full disk fails pip halfway with an OSError: say so first (torch with its CUDA
	# libraries makes the venv ~6.3 GiB)
	$(BIN)/python -c "import torch" 2>/dev/null || $(BIN)/python -c "import shutil, sys; \
	free = shutil.disk_usage('$(VENV)').free / 2**30; \
	sys.exit(0 if free >= 7 else f'make install: $(VENV) needs ~7 GiB (torch 2.14.1 and its CUDA libraries), {free:.1f} GiB free')"
	# torch first: torchrl 0.14.1's compiled extension is built against exactly this torch (README)
	$(BIN)/pip install -q torch==2.14.1
	$(BIN)/pip install -q -e ".[dev,distributed,mavlink,onnx]"
	touch $(STAMP)

install: $(STAMP)

# the suite on two processes (pytest-xdist): most tests are one core's work, and the
# tests that train in subprocesses wait on imports; PYTEST_WORKERS=0 runs it in this one
PYTEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest tests -n $(PYTEST_WORKERS)

train: $(STAMP)
	$(BIN)/python -m runway_rl.train

bench: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/learner_throughput.py

figures: $(STAMP)
	$(BIN)/python -m runway_rl.reporting.figures --results results --out figures

table: $(STAMP)
	$(BIN)/python -m runway_rl.reporting.table --results results --out figures

# the trained fault-tolerant outdoor 2Q policy, quad 0 failing at 20 s (the planner when not trained)
ANIM_RUN ?= results/outdoor2q
animation: $(STAMP)
	if [ -f $(ANIM_RUN)/policy.pt ]; then \
	  $(BIN)/python -m runway_rl.reporting.animate --run $(ANIM_RUN) --fail-at 20 --out figures/flight_2q_failure.gif; \
	else \
	  $(BIN)/python -m runway_rl.reporting.animate --guidance planner --out figures/flight_2q_failure.gif; \
	fi

lint: $(STAMP)
	$(BIN)/ruff check runway_rl tests benchmarks

clean:
	rm -rf $(VENV) outputs multirun
