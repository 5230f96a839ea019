# The two commands of the README. Each sets up its own virtual environment first.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.tvadapt-installed
# Python's bytecode written, under the venv, even where the environment sets PYTHONDONTWRITEBYTECODE (this one does):
# without it every process (the suite's workers, the processes its tests start, reproduce's) compiled every module it
# imported from source again, NumPy, SciPy and SymPy included, since pip installs with --no-compile (only what is
# imported is compiled, once); under the venv, so nothing is written beside the sources and `make clean` removes it
export PYTHONDONTWRITEBYTECODE :=
export PYTHONPYCACHEPREFIX := $(abspath $(VENV))/pycache

.PHONY: reproduce test docs bench mutate clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "tvadapt needs Python >= 3.11")'
	@echo "tvadapt: setting up $(VENV) (once; about a minute): a virtual environment, then tvadapt with every extra"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --no-compile --progress-bar off -e ".[all]"
	touch $(STAMP)
	@echo "tvadapt: $(VENV) is ready"

# `tvadapt compile`: tvadapt's kernel and the built-in models into the cache (about 30 s once per installation,
# a second or two when they are there), so that the first run does not wait for numba
reproduce: $(STAMP)
	$(BIN)/tvadapt compile
	$(BIN)/tvadapt reproduce --out out

# the browser for the report's test installed and mypy run over src/ (the [tool.mypy] of pyproject.toml) while the
# kernel compiles; the suite on every core (pytest-xdist, one file's tests on one worker: measured 120 s against 190 s
# in one process on 2 cores, the compiled kernel shared)
# The suite (and the compile before it) runs in the arithmetic of a baseline x86-64 CPU (tools/baseline-cpu: NumPy's,
# OpenBLAS's, libm's and numba's code chosen for the baseline, not for this CPU), so that a number shipped from one
# machine and compared exactly on another fails here, where its test is written; reproduce runs on the host's own code
test: $(STAMP)
	@tools/ensure-chromium & pid=$$!; $(BIN)/mypy & types=$$!; $(BIN)/python tools/baseline-cpu $(BIN)/tvadapt compile || exit 1; wait $$pid; wait $$types || exit 1
	$(BIN)/ruff check src tests
	$(BIN)/python tools/baseline-cpu $(BIN)/python -m pytest -q -n auto --dist loadfile

# the documentation (the guides of docs/ and the API reference from the docstrings, docs/conf.py) into build/docs/index.html;
# strict: any warning (a reference that resolves to nothing, a docstring that is not valid reST) fails it. make test
# builds the same in tests/test_docs_build.py, which also fails on a public name without a docstring
docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -q -b html -d build/doctrees docs build/docs
	@echo "tvadapt: build/docs/index.html"

# every benchmark script (each prints its ratios against a baseline measured in the same run)
bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# mutation testing (docs/testing.md): mutmut over the modules of tools/mutate.py, each with its part of the suite, one
# worker; not part of `make test`. MODULES="experiments/_claims.py ..." runs a subset; the report: build/mutate/report.md
mutate: $(STAMP)
	$(BIN)/python -m pip install --quiet --no-compile -e ".[mutate]"
	$(BIN)/python tools/mutate.py $(MODULES)

clean:
	rm -rf $(VENV) out build src/*.egg-info .mypy_cache
