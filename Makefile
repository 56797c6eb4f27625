# Two entry points (README, Quick start): `make demo` runs the main job, `make test` the suite.
# Each creates (or reuses) a local virtual environment in .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# the CPU build of torch first: a plain torch requirement resolved by stable-baselines3 can pull CUDA
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test,rl]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/rotbeam simulate configs/paper.yaml --law eq38 --t-end 6 --out results/eq38.npz --plot results/eq38_tip.png
	$(BIN)/rotbeam evaluate --env rotbeam_env/SlewFlexible-v0 --policy agents/trained_policies/slew_flexible_ppo \
		--episodes 64 --seed 2000000 --out results/slew_flexible

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/simulate.py

clean:
	rm -rf $(VENV) results
