# The two commands of the README:
#   make run   — set up .venv and run the node graph on the bundled sample, printing live η_n
#   make test  — set up .venv and run the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test bench setup clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[ros,bags,test]'
	touch $@

run: $(STAMP)
	$(BIN)/roughtrac predict
	$(BIN)/roughtrac sweep slip --out out/sweep-slip

test: $(STAMP)
	$(BIN)/python -m pytest -q test

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_model.py

clean:
	rm -rf $(VENV) build install log out
