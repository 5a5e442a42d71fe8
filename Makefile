# Task runner. `make study` and `make test` work on a fresh machine: both install first.
SHELL := /bin/bash
PY312 := $(shell scripts/find-python.sh 3.12 || scripts/find-python.sh 3.13 || scripts/find-python.sh 3.11)
VENV := .venv
BIN := $(VENV)/bin
SAM_VENV := .tools/sam
SAM := $(SAM_VENV)/bin/sam
# checkov pins its own dependency tree (boto3, networkx, ...): a venv of its own, like SAM's.
CHECKOV_VENV := .tools/checkov
CHECKOV := $(CHECKOV_VENV)/bin/checkov
CHECKOV_VERSION := 3.4.5
STAMP := $(VENV)/.installed

.PHONY: install lock study test test-slow lint typecheck unit integration e2e bench scale cost sam-validate sam-build checkov clean

$(STAMP): pyproject.toml layers/advisory/requirements.txt constraints.txt
	@test -n "$(PY312)" || { echo "no Python 3.11-3.13 found" >&2; exit 1; }
	test -x $(BIN)/python || $(PY312) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $@

$(SAM): | $(STAMP)
	@PY=$$(scripts/find-python.sh 3.12) || { echo "sam build needs python3.12" >&2; exit 1; }; \
	  test -x $(SAM_VENV)/bin/python || $$PY -m venv $(SAM_VENV); \
	  $(SAM_VENV)/bin/python -m pip install -q --upgrade pip; \
	  $(SAM_VENV)/bin/python -m pip install -q aws-sam-cli

$(CHECKOV):
	@test -n "$(PY312)" || { echo "no Python 3.11-3.13 found" >&2; exit 1; }
	test -x $(CHECKOV_VENV)/bin/python || $(PY312) -m venv $(CHECKOV_VENV)
	$(CHECKOV_VENV)/bin/python -m pip install -q --upgrade pip
	$(CHECKOV_VENV)/bin/python -m pip install -q checkov==$(CHECKOV_VERSION)

install: $(STAMP) $(SAM) $(CHECKOV)

# constraints.txt: the dependency versions the README's figures were measured with.
lock:
	python3 scripts/lock.py

# The main job: a short study on the embedded local cloud; prints the table, writes plots.
study: $(STAMP)
	$(BIN)/cvadvisory experiment --densities low,medium,high --seeds 2 \
	  --controllers none,none-obey,sumo-glosa,cloud --transport local --jobs 2 --out out/study

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy layers/advisory/advisory layers/advisory/advisory_cloud simulation/cvadvisory functions scripts

# template.yaml = the core stack, signal.yaml = one stack per traffic signal (docs/SAM.md).
sam-validate: $(STAMP) $(SAM)
	$(BIN)/cfn-lint template.yaml signal.yaml
	PATH="$(SAM_VENV)/bin:$$PATH" $(SAM) validate --lint --region us-east-1
	PATH="$(SAM_VENV)/bin:$$PATH" $(SAM) validate --lint --region us-east-1 -t signal.yaml

# sam build resolves python3.12 from PATH for BuildMethod python3.12; PIP_CONSTRAINT makes its
# pip install the layer at constraints.txt's versions (what the figures were measured with)
# instead of the newest within requirements.txt's ranges.
SAM_BUILD_ENV = PIP_CONSTRAINT="$(CURDIR)/constraints.txt" \
  PATH="$$(dirname $$(scripts/find-python.sh 3.12)):$(SAM_VENV)/bin:$$PATH"
sam-build: $(SAM)
	$(SAM_BUILD_ENV) $(SAM) build --region us-east-1
	$(SAM_BUILD_ENV) $(SAM) build --region us-east-1 -t signal.yaml --build-dir .aws-sam/signal-build

# 0 failed checks; a skip lives in the template beside its resource, with its reason
# (docs/SECURITY.md). --skip-download: offline, no Prisma Cloud guideline fetch.
checkov: $(CHECKOV)
	$(CHECKOV) --framework cloudformation -f template.yaml -f signal.yaml \
	  --skip-download --compact --quiet

test: lint typecheck sam-validate checkov sam-build
	$(BIN)/python -m pytest -m "not slow"

# The long suites: the 10,000-platoon QP safety property and solver cross-check, 10,000-input
# fuzz runs per handler, the longer fault injections, and a SUMO run through a throttling window
# (several minutes; not part of `make test`).
test-slow: $(STAMP)
	nice -n 10 $(BIN)/python -m pytest -m slow

bench: $(STAMP)
	$(BIN)/cvadvisory bench

# Scaling curves (signals 1-20 at 50 CVs, CVs 50-400 at 3 signals, TrajectoryBucketS) on the
# local cloud, 60 s per point (~25 min): out/scale/*.json, docs/results/scale/scale.{png,md}.
scale: $(STAMP)
	nice -n 10 $(BIN)/python scripts/scale_curves.py --out out/scale --docs docs/results/scale

# Monthly cost per intersection at 50 CVs, measured on the local cloud (docs/COST.md).
cost: $(STAMP)
	nice -n 10 $(BIN)/cvadvisory cost --transport local --signals 2 --cvs-per-signal 50 --seconds 60 \
	  --json docs/results/cost/cost.json

clean:
	rm -rf .aws-sam out .pytest_cache .mypy_cache .ruff_cache
