# formclosure: every target installs the project into .venv first when it is missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install generate test demo serve screenshot docs bench bench-first bench-solids bench-solid-friction bench-threads bench-modular lint browser fuzz wheel

install: $(STAMP)

# the compiled core (Cython) is rebuilt when its sources (.pyx, .pxd) or the generated C
# kernels change
CORE := setup.py $(wildcard src/formclosure/*/kernels/*.pyx) $(wildcard src/formclosure/*/kernels/*.pxd) \
  $(wildcard generated/c/*.h)

$(STAMP): pyproject.toml $(CORE)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[derive,dev,docs,plot,batch,step,serve]"  # (builds the compiled core)
	touch $(STAMP)

generate: $(STAMP)
	PYTHONHASHSEED=0 $(PY) -m derivation.generate

test: $(STAMP) browser
	$(PY) -m pytest -q

# the HTML report's browser test needs Debian's chromium: installed when it is missing and this
# runs as root with apt-get; otherwise the test is skipped with the reason
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's chromium for the browser test"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null \
	      || echo "chromium could not be installed: the browser test will be skipped"; \
	  else echo "no chromium (not root on Debian): the browser test will be skipped"; fi; }

demo: $(STAMP)
	mkdir -p out
	@echo "The paper's example part with the paper's torque scale (lambda = 1) and margin 0.05:"
	$(VENV)/bin/formclosure solve examples/paper_object.json --margin 0.05 --torque-scale 1 --plot out/paper_object.png
	@echo "A solid part (an L-bracket with two holes, STL) with a 1 mm margin, 10 s:"
	$(VENV)/bin/formclosure solve examples/bracket_3d.stl --margin 1 --time-limit 10 --plot out/bracket_3d.png

# the documentation site in out/docs/html (Sphinx; warnings are errors; runs the tour notebook)
docs: $(STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs out/docs/html
	@echo "the documentation: out/docs/html/index.html"

# the designer's page on http://127.0.0.1:8000 (PORT=...), opened in the browser
PORT ?= 8000
serve: $(STAMP)
	$(VENV)/bin/formclosure serve --port $(PORT) --open

# the README's picture of the page (docs/serve.png), taken by the browser test of the page
screenshot: $(STAMP) browser
	FORMCLOSURE_SCREENSHOT=docs/serve.png $(PY) -m pytest -q tests/test_page.py -k designer

bench: $(STAMP)
	$(PY) benchmarks/run.py
	$(PY) benchmarks/plots.py out/bench/report.json
	$(PY) benchmarks/solids.py
	$(PY) benchmarks/solid_friction.py
	$(PY) benchmarks/modular.py
	$(PY) benchmarks/first_answers.py

# a new process's first answers alone (benchmarks/results/first_answers.md)
bench-first: $(STAMP)
	$(PY) benchmarks/first_answers.py

# the modular fixture bench alone (benchmarks/results/modular.md)
bench-modular: $(STAMP)
	$(PY) benchmarks/modular.py

# the threads rows alone, quiet and under load (benchmarks/results/threads.md)
bench-threads: $(STAMP)
	$(PY) benchmarks/run.py --threads-only

# the frictional solid bench alone (benchmarks/results/solid_friction.md)
bench-solid-friction: $(STAMP)
	$(PY) benchmarks/solid_friction.py

# the solid bench alone (benchmarks/results/solids.md)
bench-solids: $(STAMP)
	$(PY) benchmarks/solids.py

# the wheel users install, in dist/: built afresh (setuptools reuses build/, whose stale
# extension modules would otherwise ship beside the current ones)
wheel: $(STAMP)
	rm -rf build dist
	$(PY) -m pip wheel -q --no-deps . -w dist
	@ls dist/*.whl

# coverage-guided fuzzing of the readers (atheris), FUZZ_SECONDS per format; not part of CI.
# Each format's corpus grows in out/fuzz/<format>, seeded from the project's own files; a
# crash (an exception other than formclosure's typed errors) is saved as out/fuzz/crash-*.
FUZZ_SECONDS ?= 60
fuzz: $(STAMP)
	$(PY) -m pip install -q atheris
	@mkdir -p out/fuzz
	@for f in json csv wkt geojson svg dxf; do \
	  mkdir -p out/fuzz/$$f; \
	  for s in examples/*.$$f fuzz/seeds/*.$$f tests/data/*.$$f tests/data/*/*.$$f; do [ -f "$$s" ] && cp "$$s" out/fuzz/$$f/; done; \
	  echo "fuzzing the $$f reader for $(FUZZ_SECONDS) s"; \
	  $(PY) fuzz/readers.py $$f -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=4096 \
	    -artifact_prefix=out/fuzz/crash-$$f- out/fuzz/$$f 2>out/fuzz/$$f.log \
	    || { echo "crash in the $$f reader: see out/fuzz/$$f.log"; exit 1; }; \
	done

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports  # the layer contracts in pyproject.toml
	$(VENV)/bin/ruff format --check src derivation tests benchmarks
