# Two commands: `make demo` and `make test`. Both bootstrap .venv (idempotent).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.pv_gait-installed
# rclpy needs a writable log directory; keep it inside the checkout.
export ROS_LOG_DIR ?= $(CURDIR)/.ros/log

.PHONY: demo test test-fast layout experiment bench compare tune mutate clean

$(STAMP): setup.py setup.cfg package.xml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $(STAMP)

# The real node graph: three node processes on a local ROS domain, 30,000 steps, the default seed 0.
# The learner is the one that walks a tripod in the most tuning seeds at this length (pr 16/16,
# pv 5/16: pv-gait probe --seeds 16 --steps 30000 [--algorithm pv]); pr searches until its turnover
# phase ends at 25,000 steps and does not walk before.
demo: $(STAMP)
	$(BIN)/pv-gait bringup --steps 30000 --algorithm pr

test: $(STAMP)
	$(BIN)/python -m pytest -q --durations=15 test

# The ROS-free tests only (no DDS, no node processes): the edit-test loop.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not ros" test

# The module graph in numbers: modules per folder, import cycles, what each node loads.
layout: $(STAMP)
	$(BIN)/python scripts/module_graph.py

experiment: $(STAMP)
	$(BIN)/pv-gait experiment all --out docs/results

bench: $(STAMP)
	$(BIN)/pv-gait bench --json bench/results.json --markdown docs/benchmarks.md

# PV against SB3 DQN/PPO and XCS: installs the optional peers extra (torch CPU build) first.
# The fair comparison (issue protocol): every learner with the settings its own `pv-gait tune`
# search chose on seeds 100-101 (docs/results/compare/tuning.json; `make tune` redoes it), on the
# reported seeds 0-19 for 50,000 steps, K = 0 (about an hour of both cores; docs/compare.md is
# its report). COMPARE_ARGS="... --k 0,6" adds the 6 irrelevant features (another hour);
# COMPARE_ARGS="--seeds 2 --steps 2000" for a quick look.
COMPARE_ARGS ?= --seeds 20 --steps 50000 --k 0 --tuning docs/results/compare/tuning.json --tuned-only
compare: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[peers]'
	$(BIN)/pv-gait compare $(COMPARE_ARGS)

# The same Optuna search (20 trials, seeds 100-101, 20,000 steps) for pr, DQN, PPO and XCS.
tune: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[peers]'
	$(BIN)/pv-gait tune --json docs/results/compare/tuning.json

# Mutation testing of the ROS-free core (setup.cfg [mutmut]) against the fast tests, from scratch:
# well over an hour on 2 cores (`.venv/bin/mutmut run` alone resumes a cut run). Writes
# docs/results/mutation.md; fails while a survivor is unexplained (docs/results/mutation_reasons.txt)
# or a mutant is unchecked. `.venv/bin/mutmut browse` shows the mutants afterwards.
MUTATE_JOBS ?= 2
mutate: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[mutate]'
	rm -rf mutants
	$(BIN)/mutmut run --max-children $(MUTATE_JOBS)
	$(BIN)/python scripts/mutation_report.py

clean:
	rm -rf $(VENV) .ros build install log .pytest_cache .hypothesis mutants
