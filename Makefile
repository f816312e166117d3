# The README's two commands are `make run` and `make test`; both set up .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
PIP_QUIET ?= -q

.PHONY: run test bench eval ablation scenes turned redrawn figures clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip $(PIP_QUIET) install --upgrade pip

# An editable install leaves segmap's own modules uncompiled; compiling them once spares
# every run the work where the environment does not write bytecode (PYTHONDONTWRITEBYTECODE).
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip $(PIP_QUIET) install -e .
	$(BIN)/python -m compileall -q segmap
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip $(PIP_QUIET) install -e '.[test]'
	$(BIN)/python -m compileall -q segmap
	touch $@ $(STAMP)

run: $(STAMP)
	$(BIN)/segmap segment maps/*.yaml -c configs/default.yaml -o out/

test: $(TEST_STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m compileall -q segmap
	$(BIN)/python tools/bench.py
	$(foreach script,$(wildcard tools/bench_*.py),$(BIN)/python $(script) &&) true

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache .hypothesis
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

eval: $(STAMP)
	$(BIN)/python tools/run_eval.py

figures: $(STAMP)
	$(BIN)/python tools/make_figures.py

ablation: $(STAMP)
	$(BIN)/python tools/ablation.py

scenes: $(STAMP)
	$(BIN)/python tools/scenes.py

turned: $(STAMP)
	$(BIN)/python tools/turned.py

redrawn: $(STAMP)
	$(BIN)/python tools/redrawn.py
