# The user's commands. Each one creates/updates .venv first (tools/bootstrap.sh): a fresh
# clone needs nothing but `make demo` or `make test`.
PY := .venv/bin/python
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: setup demo test bench sample-bags clean-venv

setup:
	@./tools/bootstrap.sh

demo: setup
	$(PY) -m robolab_ros.launch.demo

test: setup
	$(PY) -m pytest -q

bench: setup
	$(PY) -m bench

# remake bags/manipulator and bags/vehicle (the first demo run of each graph)
sample-bags: setup
	$(PY) -m robolab_ros.launch.demo --sample-bags

clean-venv:
	rm -rf .venv
