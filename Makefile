# bridgesim: the user's front door. Every target sets up what it needs itself.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= results

.PHONY: setup network demo test smoke bench bench-traffic bench-wind clean help

help:
	@echo "make demo   - set up and run the main job on the default bridge"
	@echo "make test   - set up and run the test suite"
	@echo "make bench  - performance benchmarks (prints figures; not tests)"

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

network: $(STAMP)
	$(PY) -c "from bridgesim.traffic import build_network; print(build_network())"

demo: $(STAMP)
	$(VENV)/bin/bridgesim traffic --duration 300

test: $(STAMP)
	$(PY) -m pytest -q

bench-traffic: $(STAMP)
	$(PY) benchmarks/bench_traffic.py --access

bench-wind: $(STAMP)
	$(PY) benchmarks/bench_wind.py

bench: bench-traffic bench-wind

clean:
	rm -rf $(VENV) sumo_net/build $(OUT) .pytest_cache
