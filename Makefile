# Entry points (README, Quick start): `make demo` runs the main job, `make test` the suite and the checks.
# Each creates (or reuses) a local virtual environment in .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# ruff at the rev of .pre-commit-config.yaml
RUFF   := ruff==0.17.8

.PHONY: demo test lint smoke docs bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# the CPU build of torch first: a plain torch requirement resolved by stable-baselines3 can pull CUDA
	$(BIN)/python -m pip install --quiet --no-compile "torch==2.13.0"  # .pyc as modules load
	$(BIN)/python -m pip install --quiet -e ".[test,rl,docs]" "$(RUFF)" build
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/rotbeam simulate configs/paper.yaml --law eq38 --t-end 6 --out results/eq38.npz --plot results/eq38_tip.png
	# the shipped policy on the env id it was trained on (its run.yaml)
	$(BIN)/rotbeam evaluate --env rotbeam_env/SlewFlexible-v0 --policy slew-flexible-ppo \
		--episodes 64 --seed 2000000 --out results/slew_flexible

# the suite, the installed wheel (scripts/wheel_smoke.sh), lint and format, the documentation site
test: $(STAMP)
	$(BIN)/python -m pytest
	scripts/wheel_smoke.sh $(BIN)/python
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mkdocs build --strict

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

smoke: $(STAMP)
	scripts/wheel_smoke.sh $(BIN)/python

docs: $(STAMP)
	$(BIN)/mkdocs build --strict

bench: $(STAMP)
	$(BIN)/python benchmarks/simulate.py

clean:
	rm -rf $(VENV) results
