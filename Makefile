# bridgesim: the user's front door. Every target sets up what it needs itself.
PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
BRIDGESIM := $(VENV)/bin/bridgesim
STAMP   := $(VENV)/.installed
OUT     ?= results
WORKERS ?= 2

.PHONY: help setup network demo lint test verify smoke case1 case2 case3 study attribution bounds safety-bounds attribution-smoke worst worst-smoke notebooks report bench \
        bench-traffic bench-wind bench-solver bench-realisation bench-compile bench-scaling bench-study bench-dask wheel-check clean

help:
	@echo "make demo     - set up and run a short Case 3 WT realisation on the default bridge"
	@echo "make lint     - set up and check lint rules and formatting (ruff; [tool.ruff] in pyproject.toml)"
	@echo "make test     - set up and run the short-horizon tests on both cores, with coverage (1.5-3.5 min on 2 cores)"
	@echo "make verify   - the slower verification: convergence, statistics, reference digests, faults, notebooks (4-8 min on 2 cores)"
	@echo "make smoke    - W, T, WT smoke study (30 s) into OUT=$(OUT)"
	@echo "make case1|case2|case3|study - the study cases (W, T, WT x 6 realisations x 600 s)"
	@echo "make attribution - WT - (W+T) of the study cases split by mechanism (every step, same seeds, one SUMO run per seed; 7.5 min on 2026-12-24)"
	@echo "make bounds   - WT / (W+T) with every mechanism on at both ends of each assumed input's band (450 runs; 540 took 34 min on 2026-12-24)"
	@echo "make safety-bounds - the vehicle-safety tail counts at both ends of each safety band (378 runs; 37 min on 2026-12-24)"
	@echo "make worst    - the worst combination: every case under every traffic state, 3 realisations (7.8 min on 2026-12-24)"
	@echo "make notebooks / report - execute the notebooks on smoke results / export them to HTML"
	@echo "make wheel-check - build the wheel, install it in a fresh venv, run 10 s of WT from an empty folder"
	@echo "make bench    - every benchmark, the whole study included (~25 min), then its figures and each performance target beside its figure"

# one line per step; the main install (~4 min on a new machine) shows pip's own progress,
# a line per package it collects, so that a first `make` never sits silent for minutes
$(STAMP): pyproject.toml requirements/tested.txt
	@echo "setup 1/3: creating the virtual environment $(VENV) with $(PYTHON)"
	$(PYTHON) -m venv $(VENV)
	@echo "setup 2/3: upgrading pip in $(VENV)"
	$(PY) -m pip install --quiet --upgrade pip
	@echo "setup 3/3: installing bridgesim and its pinned dependencies (requirements/tested.txt; about 4 minutes on a new machine)"
	$(PY) -m pip install --progress-bar off -c requirements/tested.txt -e ".[dev]"
	touch $(STAMP)
	@echo "setup done: $(VENV) is ready"

setup: $(STAMP)

network: $(STAMP)
	$(PY) -c "from bridgesim.traffic.sumo import build_network; print(build_network())"

demo: $(STAMP)
	$(BRIDGESIM) run scenarios/case3.toml --scenario WT --realisations 0 --duration 120 --out $(OUT)/demo --no-resume
	@echo "results in $(OUT)/demo; next:"
	@echo "  $(BRIDGESIM) envelopes $(OUT)/demo      # the deck's envelope extremes of this run"
	@echo "  $(BRIDGESIM) wheels $(OUT)/demo         # wheel loads of every crossing"
	@echo "  $(BRIDGESIM) run scenarios/case3.toml --out $(OUT)/case3   # the full Case 3 study (W, T, WT x 6 x 600 s)"

# read-only: `ruff check --fix .` and `ruff format .` apply what this reports
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# The two test tiers (CONTRIBUTING.md, "Tests"): every test is in one of them, `verify` by
# its marker. Both run on PYTEST_WORKERS processes (pytest-xdist; a module's tests stay on
# one worker, so its fixtures are built once), list the slowest tests and measure line
# coverage; `make verify` also reports both tiers together when `make test` ran before it.
PYTEST_WORKERS ?= 2
PYTEST := $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadscope --durations=25 --cov --cov-report=term:skip-covered
# the same figures counting the numba-compiled functions as not covered (coverage.py cannot
# trace machine code; [tool.coverage.report] in pyproject.toml leaves them out)
RAW_COVERAGE = $(VENV)/bin/coverage report --rcfile=/dev/null --precision=1 --data-file=$(1) | tail -1 | \
	sed 's/^TOTAL */counting the numba-compiled functions as not covered: /'

test: $(STAMP)
	COVERAGE_FILE=.coverage-test $(PYTEST) -m "not verify"
	@$(call RAW_COVERAGE,.coverage-test)

verify: $(STAMP)
	COVERAGE_FILE=.coverage-verify $(PYTEST) -m verify
	@$(call RAW_COVERAGE,.coverage-verify)
	@if [ -f .coverage-test ]; then \
	    echo "coverage of both tiers (make test's data of this tree and make verify's):"; \
	    $(VENV)/bin/coverage combine --quiet --keep --data-file=.coverage-both .coverage-test .coverage-verify && \
	    $(VENV)/bin/coverage report --data-file=.coverage-both | tail -1 && \
	    $(call RAW_COVERAGE,.coverage-both); \
	fi

smoke: $(STAMP)
	$(BRIDGESIM) run scenarios/smoke.toml --out $(OUT)/smoke --workers $(WORKERS)
	touch $(OUT)/smoke/.complete

case1 case2 case3: $(STAMP)
	$(BRIDGESIM) run scenarios/$@.toml --out $(OUT)/study --workers $(WORKERS)

study: $(STAMP)
	$(BRIDGESIM) run scenarios/case1.toml scenarios/case2.toml scenarios/case3.toml --out $(OUT)/study --workers $(WORKERS)

# WT - (W+T) split by mechanism (bridgesim.studies.attribution): every step of the default study
attribution: $(STAMP)
	$(BRIDGESIM) attribute scenarios/case1.toml scenarios/case2.toml scenarios/case3.toml \
	    --out $(OUT)/attribution/study --workers $(WORKERS) --location all --csv $(OUT)/attribution/study.csv

# WT / (W+T) with every mechanism on, at both ends of each assumed input's band (bridgesim.studies.bounds)
bounds: $(STAMP)
	$(BRIDGESIM) bounds scenarios/case1.toml scenarios/case2.toml scenarios/case3.toml \
	    --out $(OUT)/bounds/study --workers $(WORKERS) --location all --csv $(OUT)/bounds/study.csv

# the vehicle-safety tail counts over the bands of road, axle load, unsprung mass, tyre
# stiffness and fifth wheel (parameters.SAFETY_BANDS); a folder of its own, so that a bounds
# folder of another revision never stands in the way (its base is the same configuration)
safety-bounds: $(STAMP)
	$(BRIDGESIM) bounds --safety scenarios/case1.toml scenarios/case2.toml scenarios/case3.toml \
	    --out $(OUT)/safety/study --workers $(WORKERS) --csv $(OUT)/safety/study.csv

$(OUT)/attribution/smoke/.complete: | $(STAMP)
	$(BRIDGESIM) attribute scenarios/smoke.toml --duration 10 --out $(OUT)/attribution/smoke --workers $(WORKERS) --quiet
	touch $@

attribution-smoke: $(OUT)/attribution/smoke/.complete

worst: $(STAMP)
	$(BRIDGESIM) worst scenarios/case1.toml scenarios/case2.toml scenarios/case3.toml --realisations 0-2 \
	    --out $(OUT)/worst/study --workers $(WORKERS) --csv $(OUT)/worst/study.csv

$(OUT)/worst/smoke/.complete: | $(STAMP)
	$(BRIDGESIM) worst scenarios/smoke.toml --duration 10 --out $(OUT)/worst/smoke --workers $(WORKERS) --quiet
	touch $@

worst-smoke: $(OUT)/worst/smoke/.complete

$(OUT)/smoke/.complete: | $(STAMP)
	$(BRIDGESIM) run scenarios/smoke.toml --out $(OUT)/smoke --workers $(WORKERS) --quiet
	touch $@

# The kernel's inline backend puts the figures into the notebooks (MPLBACKEND=Agg would keep
# them out, so it is unset). The kernel talks over Unix sockets in a private temporary folder
# (IPC transport): over TCP, ipykernel warns that localhost traffic is unencrypted.
notebooks: $(OUT)/smoke/.complete $(OUT)/attribution/smoke/.complete $(OUT)/worst/smoke/.complete
	mkdir -p $(OUT)/notebooks
	ipc=$$(mktemp -d) && trap 'rm -rf "$$ipc"' EXIT && \
	env -u MPLBACKEND BRIDGESIM_RESULTS=$(abspath $(OUT)/smoke) BRIDGESIM_ATTRIBUTION=$(abspath $(OUT)/attribution/smoke) \
	    BRIDGESIM_WORST=$(abspath $(OUT)/worst/smoke) \
	    $(VENV)/bin/jupyter nbconvert --to notebook --execute \
	    --KernelManager.transport=ipc --KernelManager.ip=$$ipc/kernel \
	    --output-dir $(OUT)/notebooks notebooks/envelopes.ipynb notebooks/response.ipynb notebooks/vehicles.ipynb \
	    notebooks/attribution.ipynb notebooks/worst_case.ipynb notebooks/fatigue.ipynb

report: notebooks
	$(VENV)/bin/jupyter nbconvert --to html --output-dir $(OUT)/report $(OUT)/notebooks/*.ipynb
	@echo "report: $(OUT)/report/envelopes.html, response.html, vehicles.html, attribution.html, worst_case.html"

# the install a user gets (.ci/wheel-check): wheel, fresh venv, empty folder, empty cache
wheel-check:
	.ci/wheel-check $(PYTHON)

bench-traffic: $(STAMP)
	$(PY) benchmarks/bench_traffic.py --access

bench-wind: $(STAMP)
	$(PY) benchmarks/bench_wind.py

bench-realisation: $(STAMP)
	$(PY) benchmarks/bench_realisation.py

bench-compile: $(STAMP)
	$(PY) benchmarks/bench_compile.py

bench-scaling: $(STAMP)
	$(PY) benchmarks/bench_scaling.py

bench-study: $(STAMP)
	$(PY) benchmarks/bench_study.py --workers $(WORKERS)

bench-dask: $(STAMP)
	$(PY) benchmarks/bench_dask.py

bench-solver: $(STAMP)
	$(PY) benchmarks/bench_solver.py

# every benchmark in turn, then one table of their headline figures
bench: $(STAMP)
	$(PY) benchmarks/run_all.py bench_traffic.py:--access bench_wind.py bench_solver.py bench_coupling.py bench_realisation.py bench_compile.py \
	    bench_scaling.py bench_study.py:--workers,$(WORKERS) bench_dask.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache build dist .coverage-test .coverage-verify .coverage-both
	@echo "the built SUMO network and the compiled kernels stay in $${XDG_CACHE_HOME:-~/.cache}/bridgesim (rm -rf it to rebuild)"
