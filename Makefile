# The README's two commands: `make demo` and `make test`. Both build .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
OUT    ?= out/demo

.PHONY: demo test bench assets check-gl clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# CPU torch first, so that nothing later pulls a multi-GB CUDA build.
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

check-gl: $(VENV)/.installed
	@$(PY) -m moca_sim.gl_check

demo: $(VENV)/.installed check-gl
	$(VENV)/bin/moca-sim demo --out $(OUT)

# Two pytest workers (one per core of the 2-core machines this runs on), each test module whole on one worker
# (its module fixtures built once), every worker's torch on one thread; the 20 slowest tests are printed, so
# every CI run shows where its time goes.
test: $(VENV)/.installed check-gl
	$(VENV)/bin/ruff check .
	OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -q -n 2 --dist loadscope --durations=20

bench: $(VENV)/.installed check-gl
	$(PY) tools/bench_scenes.py

assets: $(VENV)/.installed
	$(PY) tools/build_assets.py

clean:
	rm -rf out .pytest_cache
