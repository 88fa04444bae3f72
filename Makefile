# The user's commands. Each one creates/updates .venv first (tools/bootstrap.sh): a fresh
# clone needs nothing but `make demo` or `make test`.
PY := .venv/bin/python
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: setup demo test test-fast lint bench sample-bags clean-venv

setup:
	@./tools/bootstrap.sh

demo: setup
	$(PY) -m robolab_ros.launch.demo

# everything: the linter, then every test (graph tests start real processes: ~10 min)
test: setup lint
	$(PY) -m pytest -q

# the unit tests and docstring examples only (no processes, no DDS): under a minute
test-fast: setup
	$(PY) -m pytest -q -m 'not graph'

lint: setup
	$(PY) -m ruff check .

bench: setup
	$(PY) -m bench

# remake bags/manipulator and bags/vehicle (the first demo run of each graph)
sample-bags: setup
	$(PY) -m robolab_ros.launch.demo --sample-bags

clean-venv:
	rm -rf .venv
