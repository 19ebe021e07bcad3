# Two commands do everything on a fresh machine with python3 (see README):
#   make report   install into .venv, then run the pipeline on data/raw -> reports/report.html
#   make test     install into .venv, then run the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
CORES ?= 2

.PHONY: install report test bench lint clean data data-check

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

install: $(BIN)/.installed

report: install
	$(BIN)/snakemake --cores $(CORES)

test: install
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_identify.py
	$(BIN)/python benchmarks/bench_continuation.py

# Regenerate the shipped synthetic dataset (data/raw, data/truth) from its specification.
data: install
	$(BIN)/python -m stickslip.rig data/virtual_setup.yaml --out data/raw --truth data/truth

# Regenerate into a temporary folder and compare byte for byte with the shipped data.
data-check: install
	@tmp=$$(mktemp -d) && $(BIN)/python -m stickslip.rig data/virtual_setup.yaml \
	  --out $$tmp/raw --truth $$tmp/truth >/dev/null && \
	  diff -r --exclude=README.md data/raw $$tmp/raw && diff -r data/truth $$tmp/truth && \
	  echo "data/raw and data/truth regenerate byte for byte"; rc=$$?; rm -rf $$tmp; exit $$rc

lint: install
	$(BIN)/ruff check src tests benchmarks workflow/scripts
	# snakemake --lint, accepting only its "no conda environment" lint (see the test)
	$(BIN)/python -m pytest -q tests/test_workflow.py -k lint

clean:
	rm -rf results reports logs .snakemake
