# Two commands for a fresh machine: `make demo` (the main job) and `make test` (the test suite).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test quick-demo bench campaign install clean down

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/reach demo $(ARGS)

quick-demo: $(STAMP)
	$(BIN)/reach demo --quick $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest -q -rs $(ARGS)

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py
	$(BIN)/python benchmarks/bench_sim_service.py
	$(BIN)/python benchmarks/bench_babble.py
	$(BIN)/python benchmarks/bench_learn.py
	$(BIN)/python benchmarks/bench_plan.py --sizes 1e5,3e5,1e6
	$(BIN)/python benchmarks/bench_plan_core.py --sizes 1e5,1e6 --plans 100 $(if $(MODEL),--model $(MODEL))

# issue 15's campaigns: 10,000 fuzzed requests, the planner killed mid-query 10 times, the learner
# killed while writing 10 times, sims killed 10 times in one babbling run, 50 clients x 200 plans,
# the router restarted 5 times during babbling and 5 during planning, the disk full 8 times,
# 8 concurrent babble clients, floods on a bounded queue and requests over the size limit, the
# secured deployment's refusals, 5 runs across two hosts with the link down (the disk and two-host
# ones need root; without it they say so and skip)
campaign: $(STAMP)
	$(BIN)/python benchmarks/campaign_fuzz.py
	$(BIN)/python benchmarks/campaign_kill.py
	$(BIN)/python benchmarks/campaign_learner_kill.py
	$(BIN)/python benchmarks/campaign_sim_kill.py
	$(BIN)/python benchmarks/campaign_load.py
	$(BIN)/python benchmarks/campaign_router_restart.py
	$(BIN)/python benchmarks/campaign_disk_full.py
	$(BIN)/python benchmarks/campaign_babble_clients.py
	$(BIN)/python benchmarks/campaign_queue.py
	$(BIN)/python benchmarks/campaign_secure.py
	$(BIN)/python benchmarks/campaign_two_hosts.py

down: $(STAMP)
	$(BIN)/reach down

clean:
	rm -rf $(VENV) var
