# moonloop: one entry point. `make run` and `make test` install what is
# missing, build, then run or test. See README.md.

MCU ?= atmega328p
F_CPU ?= 16000000
BAUD ?= 115200
# UART0 frame: none (8N1) or even (8E1, docs/hardware.md).
PARITY ?= none
PORT ?= /dev/ttyUSB0
PROGRAMMER ?= arduino
UPLOAD_BAUD ?= 57600
FUZZ_SECONDS ?= 60

BUILD := build
VENV := .venv
PY := $(VENV)/bin/python
DEPS_STAMP := $(VENV)/.moonloop-installed

APP ?= guidance
ifeq ($(filter $(APP),guidance launcher satellite),)
$(error APP=$(APP): the applications are guidance, launcher and satellite)
endif
# guidance keeps the contract paths build/avr/ and build/native/blackbox;
# launcher builds in build/avr-launcher/ and build/native/blackbox-launcher,
# satellite in build/avr-satellite/ and build/native/blackbox-satellite.
ifeq ($(APP),guidance)
APP_TAG :=
else
APP_TAG := -$(APP)
endif

ifeq ($(filter $(PARITY),none even),)
$(error PARITY=$(PARITY): the UART frames are none (8N1) and even (8E1))
endif
ifeq ($(PARITY),even)
PARITY_TAG := -8e1
PARITY_DEFS := -DBOARD_UART_PARITY_EVEN=1
else
PARITY_TAG :=
PARITY_DEFS :=
endif

# The default board keeps the contract path build/avr$(APP_TAG)/; other
# MCUs, clocks, bauds or frames build beside it (8E1: a -8e1 suffix).
ifeq ($(MCU)-$(F_CPU)-$(BAUD)-$(PARITY),atmega328p-16000000-115200-none)
AVR_DIR := $(BUILD)/avr$(APP_TAG)
else
AVR_DIR := $(BUILD)/avr$(APP_TAG)-$(MCU)-$(F_CPU)-$(BAUD)$(PARITY_TAG)
endif
NATIVE_DIR := $(BUILD)/native
TEST_DIR := $(BUILD)/tests

.PHONY: all deps run test firmware native hil flash fuzz bench clean \
        test-firmware test-fuzz test-host test-hil size inprocess

all: firmware native

deps:
	@tools/ensure-deps.sh

include mk/firmware.mk
include mk/inprocess.mk
-include mk/hil.mk
include mk/host.mk

test: deps
	@$(MAKE) --no-print-directory firmware native inprocess
	@$(MAKE) --no-print-directory firmware MCU=atmega168
	@$(MAKE) --no-print-directory firmware native inprocess APP=launcher
	@$(MAKE) --no-print-directory firmware native inprocess APP=satellite
	@$(MAKE) --no-print-directory test-firmware test-fuzz test-host test-hil
	@# Last: the tightest fit, 30 B to spare (docs/control.md).
	@$(MAKE) --no-print-directory firmware MCU=atmega168 APP=launcher

clean:
	rm -rf $(BUILD) out
