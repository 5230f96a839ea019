# The two commands of the README. Each sets up its own virtual environment first.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.tvadapt-installed

.PHONY: reproduce test bench clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "tvadapt needs Python >= 3.11")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[all]"
	@# tvadapt's kernel and the built-in models compiled into the cache once, here (about 30 s), not in the first run
	$(BIN)/tvadapt compile
	touch $(STAMP)

reproduce: $(STAMP)
	$(BIN)/tvadapt reproduce --out out

test: $(STAMP)
	@tools/ensure-chromium
	$(BIN)/ruff check src tests
	$(BIN)/python -m pytest -q

# every benchmark script (each prints its ratios against a baseline measured in the same run)
bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) out build src/*.egg-info
