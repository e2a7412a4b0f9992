# formclosure: every target installs the project into .venv first when it is missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install generate test demo bench lint

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[derive,dev,plot,fast,batch]"
	$(PY) -m formclosure.interior_point_compiled  # compile and cache the numba kernels
	touch $(STAMP)

generate: $(STAMP)
	PYTHONHASHSEED=0 $(PY) -m derivation.generate

test: $(STAMP)
	$(PY) -m pytest -q

demo: $(STAMP)
	mkdir -p out
	@echo "The paper's example part with the paper's torque scale (lambda = 1) and margin 0.05:"
	$(VENV)/bin/formclosure solve examples/paper_object.json --margin 0.05 --torque-scale 1 --plot out/paper_object.png

bench: $(STAMP)
	$(PY) benchmarks/run.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check src derivation tests benchmarks
