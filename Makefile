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

test: $(VENV)/.installed check-gl
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q --durations=20

bench: $(VENV)/.installed check-gl
	$(PY) tools/bench_scenes.py

assets: $(VENV)/.installed
	$(PY) tools/build_assets.py

clean:
	rm -rf out .pytest_cache
