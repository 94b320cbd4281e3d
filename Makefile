# fuzzydrive: `make demo` and `make test` set up what they need (.venv, pip, apt when root).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
FD     := $(VENV)/bin/fuzzydrive

# Generated files and the commands that regenerate them (CI checks they are current).
GAIN_FIS   := rules/paper_gains.fis
GAIN_TABLE := firmware/generated/gain_table.h
MOTOR_FIS   := rules/paper_motor.fis
MOTOR_TABLE := firmware/generated/motor_table.h
PROTO_HEADER := firmware/generated/protocol.h
PROTO_DOC    := docs/protocol.md

.PHONY: setup demo test test-fast lint typecheck generated check-generated bench results clean

setup:
	@PYTHON=$(PYTHON) VENV=$(VENV) tools/bootstrap.sh

demo: setup
	$(PY) -m fuzzydrive demo --out out/demo

test: setup check-generated lint typecheck firmware-elf harness
	$(PY) -m pytest -q

# The tests not marked slow (no simavr, no whole runs): under a minute, for the edit-test loop.
test-fast: setup
	$(PY) -m pytest -q -m "not slow"

lint: setup
	$(VENV)/bin/ruff check host sim tests bench
	$(VENV)/bin/ruff format --check host sim tests bench

typecheck: setup
	$(VENV)/bin/mypy -p fuzzydrive -p fuzzydrive_sim

# The same flags as the regenerate command in each header's banner.
GAIN_FLAGS  := --grid 17 --format int8
MOTOR_FLAGS := --grid 33 --format int16

generated: setup
	$(FD) compile $(GAIN_FIS) $(GAIN_FLAGS) -o $(GAIN_TABLE)
	$(FD) compile $(MOTOR_FIS) $(MOTOR_FLAGS) -o $(MOTOR_TABLE)
	$(FD) protocol header -o $(PROTO_HEADER)
	$(FD) protocol docs $(PROTO_DOC)

check-generated: setup
	$(FD) compile $(GAIN_FIS) $(GAIN_FLAGS) -o $(GAIN_TABLE) --check -q
	$(FD) compile $(MOTOR_FIS) $(MOTOR_FLAGS) -o $(MOTOR_TABLE) --check -q
	$(FD) protocol header -o $(PROTO_HEADER) --check
	$(FD) protocol docs $(PROTO_DOC) --check

# The results that depend on the code (run when the control law, the plant or the tuner
# change; ~20 min on 2 cores): the tuned parameters, the whole report (every scenario set,
# every controller) into docs/results/, and the paper's paths under every disturbance with
# default and tuned gains into docs/results/paper/ (report.md, results.json, figures; the
# run logs in out/).
RESULTS_CONTROLLERS := pid,flc,hybrid,kanayama,alg2
results: setup firmware-elf
	$(FD) tune --budget 200 --jobs 2 -o params/
	$(FD) experiment --scenario all --seeds 30 --controllers $(RESULTS_CONTROLLERS) \
	  --params params/ --jobs 2 --out docs/results --logs out/results-logs
	$(FD) experiment --scenario paper --seeds 30 --disturbance every --compare-default \
	  --controllers $(RESULTS_CONTROLLERS) --params params/ --jobs 2 --out docs/results/paper \
	  --logs out/results-logs/paper

bench: setup
	$(PY) bench/bench_compile.py
	$(PY) bench/bench_core_step.py
	$(PY) bench/bench_sim.py
	$(PY) bench/bench_experiment.py

include firmware/firmware.mk

clean:
	rm -rf $(VENV) build out .pytest_cache .mypy_cache .ruff_cache
