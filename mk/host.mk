# Host: the Python package in .venv, pytest suites, the default mission.

PYTEST := $(VENV)/bin/pytest
RUN_MISSION ?= missions/wikilauncher.toml
RUN_OUT ?= out

test-host: deps-quiet sim-lib
	$(PYTEST) -q tests/host

test-hil: deps-quiet
	$(PYTEST) -q tests/hil

# The default mission flown by the firmware ELF inside the simavr board
# (lockstep, faster than real time: well under a minute); prints the outcome,
# apogee, staging times, orbit, latency and where the report is.
run: deps-quiet
	@$(MAKE) --no-print-directory native inprocess firmware hil
	@$(PY) -m moonloop.cli run $(RUN_MISSION) --link simavr \
	  --elf $(AVR_DIR)/blackbox.elf --moonbox $(BUILD)/hil/moonbox \
	  --mcu $(MCU) --freq $(F_CPU) --out $(RUN_OUT)

bench: deps-quiet inprocess
	@for b in bench/*.py; do [ -e "$$b" ] || continue; echo "== $$b"; $(PY) $$b; done
