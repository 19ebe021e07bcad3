# Two commands do everything on a fresh machine with python3 (see README):
#   make report   install into .venv, then run the pipeline on data/raw -> reports/report.html
#   make test     install into .venv (and the browser, see `browser`), then run the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
CORES ?= 2

CHROMIUM ?= /usr/bin/chromium
CHROMEDRIVER ?= /usr/bin/chromedriver
CHROMIUM_FLAGS := --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync --hide-scrollbars

.PHONY: install browser report test bench lint clean data data-check screenshot

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@# numba's compile of the simulator kernel, once, here rather than in the first run
	$(BIN)/python -c "from stickslip.simulate import warm_up; \
	  print(f'compiled the simulator kernel in {warm_up():.0f} s (cached on disk)')"
	touch $@

install: $(BIN)/.installed

report: install
	$(BIN)/snakemake --cores $(CORES)

# The browser test (tests/test_browser.py) needs Debian's chromium and chromedriver: installed
# here when missing, as root with apt-get; otherwise a note says how, and the test skips (or
# fails, under CI=true).
browser:
	@if [ -x $(CHROMIUM) ] && [ -x $(CHROMEDRIVER) ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing chromium and chromium-driver (apt-get) for the browser test"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y -qq chromium chromium-driver >/dev/null; \
	else \
	  echo "note: no $(CHROMIUM) / $(CHROMEDRIVER), and not root with apt-get: the browser" \
	    "test will be skipped (sudo apt-get install chromium chromium-driver)"; \
	fi

test: install browser
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_identify.py
	$(BIN)/python benchmarks/bench_continuation.py
	$(BIN)/python benchmarks/bench_discrepancy.py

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

# The report's first screen, 1280x800, as shown in the README (docs/report-screenshot.png).
screenshot: browser
	@test -f reports/report.html || { echo "no reports/report.html: run make report first"; exit 1; }
	@tmp=$$(mktemp -d) && $(CHROMIUM) $(CHROMIUM_FLAGS) --user-data-dir=$$tmp \
	  --window-size=1280,800 --screenshot=docs/report-screenshot.png \
	  "file://$(CURDIR)/reports/report.html" 2>/dev/null; rc=$$?; rm -rf $$tmp; exit $$rc

clean:
	rm -rf results reports logs .snakemake
