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
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[ros,bags,security,fleet,test]'
	touch $@

# The node graph (four nodes, one process) drives over the bundled class-D sample road and
# prints the live η_n once a second; DURATION=0 runs until Ctrl-C.
DURATION ?= 20
run: $(STAMP)
	$(BIN)/roughtrac run $(if $(filter 0,$(DURATION)),,--duration $(DURATION)) --ros-args \
	  --params-file config/roughtrac.yaml -p source:=file -p profile_file:=config/sample_road.npy -p publish_rate:=2.0

# The report test renders a page in Debian's headless chromium; install it where we may.
test: $(STAMP)
	@command -v chromium >/dev/null 2>&1 || (apt-get install -y -qq chromium || (apt-get update -qq && apt-get install -y -qq chromium)) >/dev/null 2>&1 \
	  || echo "make: chromium is not available here: the report render test will be skipped"
	$(BIN)/ruff check roughtrac_ros test benchmarks bags config
	$(BIN)/mypy
	$(BIN)/python -m pytest -q test

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_model.py
	$(BIN)/python benchmarks/bench_graph.py
	$(BIN)/python benchmarks/bench_bags.py
	$(BIN)/python benchmarks/bench_advice.py

clean:
	rm -rf $(VENV) build install log out
