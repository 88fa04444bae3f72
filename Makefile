# The user's commands. Each one creates/updates .venv first (tools/bootstrap.sh): a fresh
# clone needs nothing but `make demo` or `make test`.
PY := .venv/bin/python
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: setup demo test test-fast lint bench soak fuzz sample-bags clean-venv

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

# the manipulator graph at real time for 30 minutes, a random goal every 8 s, the recorder
# on: memory, rate, answered fraction and goals over time (a benchmark, not a test)
soak: setup
	$(PY) -m bench.bench_soak --minutes 30

# every input of every node of the three graphs fuzzed over DDS (the long run; make test runs
# the bounded one, test/test_graph_fuzz.py); exits 1 on a crash or an unsafe command
fuzz: setup
	$(PY) -m tools.fuzz --log-dir out/fuzz

# remake bags/manipulator and bags/vehicle (the first demo run of each graph)
sample-bags: setup
	$(PY) -m robolab_ros.launch.demo --sample-bags

clean-venv:
	rm -rf .venv
