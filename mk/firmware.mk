# Firmware: AVR image, native (SIL) black box, cmocka unit tests, fuzzing.

FW := firmware
# Each application links one law, control/law_$(APP).c (control/law.h),
# and compiles out what it does not need (docs/control.md).
FW_LAWS := $(wildcard $(FW)/src/control/law_*.c)
FW_CORE_SRCS := $(wildcard $(FW)/src/app/*.c $(FW)/src/proto/*.c \
                  $(FW)/src/drivers/*.c) \
                $(filter-out $(FW_LAWS),$(wildcard $(FW)/src/control/*.c)) \
                $(FW)/src/control/law_$(APP).c $(FW)/src/hal/ring.c
# The guidance prepares the position's half of its law early (app.c), but
# on the 168, which has neither the flash nor the line-rate code for it.
APP_DEFS_guidance := $(if $(filter atmega168,$(MCU)),,-DAPP_WITH_LAW_PREPARE=1)
APP_DEFS_launcher := -DAPP_WITH_DIAG=0 -DAPP_WITH_ACTS=0 -DAPP_WITH_COILS=0 -DAPP_WITH_PAD=0 \
                     -DPROTO_WITH_CTRL=0 -DPROTO_WITH_DIAG=0 -DPROTO_WITH_ACTS=0 \
                     -DITG3200_WITH_TEMPERATURE=0
# The satellite: the coils on, the magnetometer and DATA's T in, the
# diagnostics out (as the launcher), and Timer0's postscaler for its 100 ms tick.
APP_DEFS_satellite := -DAPP_WITH_DIAG=0 -DAPP_WITH_ACTS=0 -DAPP_WITH_PAD=0 \
                      -DPROTO_WITH_CTRL=0 -DPROTO_WITH_DIAG=0 -DPROTO_WITH_ACTS=0 \
                      -DITG3200_WITH_TEMPERATURE=0 -DAPP_WITH_MAG=1 -DAPP_WITH_DATA_TIME=1 \
                      -DHAL_TICK_WITH_POSTSCALER=1 -DBOARD_COIL_TIMER2_CS=7u
APP_DEFS := $(APP_DEFS_$(APP))
# Per application and MCU, AVR only (the native build keeps the defaults):
# the launcher on the 168 trades speed it does not need at 115200 baud for
# room (docs/control.md): no digit fast path in the parser, the reply worked
# out at the terminator, a PD law, no aiding of the thrust axis from DATA,
# a 32 B TX ring (its stack needs the RAM), and the cold flags on every file.
# The 168 images also scale numbers by a float division (PROTO_WITH_FIXED_SCALE=0:
# 450 B less flash; docs/protocol.md, "Line rate").
# The line-rate code (docs/protocol.md, "Line rate": the RX interrupt's
# assembly fast path, signs, exponents and commas on the fast path, the
# multiply formatter, the busy skip, the bytes a run at a time, the reply in
# two parts, sink_send's clock read only when it waits) is in both
# applications' images on the 328P. The 168 has no flash for it; the
# satellite takes one DATA a second and has no use for it. (It once moved the
# launcher's limit cycle under simavr past the SIL/simavr tolerance of
# tests/hil/test_physical_loop.py; with the launcher's cheaper tick and
# per-DATA work it no longer moves it at all: the same 2.54 deg on the vector
# bench and 1.56 on the ascent with and without it.) The 168 launcher has no
# early reply to split.
AVR_DEFS_LINE_RATE_OFF := -DUART_RX_FAST_ISR=0 -DPROTO_WITH_FAST_FIELDS=0 -DPROTO_WITH_FAST_FORMAT=0 \
                          -DAPP_WITH_BUSY_SKIP=0 -DAPP_WITH_RUNS=0 -DAPP_WITH_FAST_SEND=0 \
                          -DPROTO_WITH_SKIP=0 -DPROTO_WITH_QUIET=0 -DUART_TX_DIRECT=0
AVR_DEFS_guidance_atmega168 := $(AVR_DEFS_LINE_RATE_OFF) -DAPP_WITH_SPLIT_REPLY=0 -DGUIDANCE_WITH_FAST_DIRECTION=0 \
                               -DPROTO_WITH_FIXED_SCALE=0
# The 328P launcher at line rate besides (docs/protocol.md, "Line rate"):
# ticks held while the RX ring could not take one, law_accept's position
# part worked out early (law_prepare, once the reply is staged) and
# law_accept before the reply when the ring could not wait for it; a 64 B TX
# ring (a CTRL is at most 50 B) for law_prepare's 73 B of RAM.
AVR_DEFS_launcher_atmega328p := -DAPP_WITH_TICK_HOLD=1 -DAPP_TICK_HOLD_US=4000u \
                                -DAPP_TICK_CYCLES=29000u -DAPP_WITH_LAW_PREPARE=1 \
                                -DAPP_WITH_ACCEPT_PREPARE=1 -DAPP_PREPARE_CYCLES=28000u \
                                -DBOARD_UART_TX_RING=64u
# The satellite takes one DATA a second: none of the line-rate code.
AVR_DEFS_satellite_atmega328p := $(AVR_DEFS_LINE_RATE_OFF) -DAPP_WITH_SPLIT_REPLY=0
AVR_DEFS_launcher_atmega168 := -DPROTO_WITH_FAST_PATH=0 -DAPP_WITH_EARLY_REPLY=0 -DPID_WITH_INTEGRAL=0 \
                               -DLAUNCHER_WITH_FAST_TICK=0 -DQUAT_WITH_FAST_FORMS=0 \
                               -DLAUNCHER_WITH_AIDING=0 -DBOARD_UART_TX_RING=32u $(AVR_DEFS_LINE_RATE_OFF) -DPROTO_WITH_FIXED_SCALE=0
AVR_HOT_launcher_atmega168 := none   # a pattern no file matches
FW_AVR_SRCS := $(FW_CORE_SRCS) $(wildcard $(FW)/src/hal/avr/*.c)
FW_POSIX_SRCS := $(FW_CORE_SRCS) $(wildcard $(FW)/src/hal/posix/*.c)
FW_HDRS := $(wildcard $(FW)/*.h $(FW)/src/*/*.h $(FW)/src/hal/*/*.h)

WARN := -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes \
        -Wdouble-promotion
FW_INC := -I$(FW) -I$(FW)/src

AVR_CC := avr-gcc
# Size flags beyond -Os, each measured alone on both applications (avr-gcc
# 5.4, docs/hardware.md has the table). AVR_SIZE_FLAGS leave the parser's
# cycles as they were (bench/bench_cycles.py) and apply everywhere;
# AVR_COLD_FLAGS would slow it by 8 %, so they apply to every file but
# AVR_HOT_SRCS (avr-gcc 5 keeps each function's own flags through -flto).
AVR_SIZE_FLAGS := -fno-move-loop-invariants -fno-jump-tables -fno-tree-loop-ivcanon -mstrict-X
AVR_COLD_FLAGS := -fno-gcse -fno-ipa-cp -fno-tree-ccp -fno-tree-ter -fno-split-wide-types
# The parser runs inlined into the shell's main loop, so app.c is hot too.
AVR_HOT_DEFAULT := $(FW)/src/proto/% $(FW)/src/hal/% $(FW)/src/app/app.c bench/cycles/%
AVR_HOT_SRCS := $(or $(AVR_HOT_$(APP)_$(MCU)),$(AVR_HOT_DEFAULT))
avr_file_flags = $(if $(filter $(AVR_HOT_SRCS),$(1)),,$(AVR_COLD_FLAGS))
AVR_CFLAGS := $(WARN) $(FW_INC) $(APP_DEFS) $(AVR_DEFS_$(APP)_$(MCU)) -mmcu=$(MCU) -DF_CPU=$(F_CPU)UL \
              -DBOARD_BAUD=$(BAUD)UL $(PARITY_DEFS) -Os -flto -ffunction-sections \
              -fdata-sections -fshort-enums -mcall-prologues -mrelax $(AVR_SIZE_FLAGS)
AVR_LDFLAGS := -mmcu=$(MCU) -Os -flto -mcall-prologues -mrelax $(AVR_SIZE_FLAGS) \
               -Wl,--gc-sections -lm

NATIVE_CC := cc
NATIVE_CFLAGS := $(WARN) $(FW_INC) -O2 -g -D_POSIX_C_SOURCE=200809L \
                 -DBOARD_BAUD=$(BAUD)UL
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all \
       -fno-omit-frame-pointer

# ---- AVR -----------------------------------------------------------------
firmware: deps-quiet $(AVR_DIR)/blackbox.hex
	@tools/check-size.sh $(AVR_DIR)/blackbox.elf $(MCU)

# Rebuild when the application, MCU, clock, baud or frame changes.
$(AVR_DIR)/config: FORCE
	@mkdir -p $(@D)
	@echo "$(APP) $(MCU) $(F_CPU) $(BAUD) $(AVR_CFLAGS) $(AVR_COLD_FLAGS) $(AVR_HOT_SRCS)" | cmp -s - $@ || \
	  echo "$(APP) $(MCU) $(F_CPU) $(BAUD) $(AVR_CFLAGS) $(AVR_COLD_FLAGS) $(AVR_HOT_SRCS)" > $@

# One LTO object per source, each with its own flags; code is generated at the link.
AVR_OBJS := $(patsubst %.c,$(AVR_DIR)/obj/%.o,$(FW_AVR_SRCS))
$(AVR_DIR)/obj/%.o: %.c $(FW_HDRS) $(AVR_DIR)/config mk/firmware.mk
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CFLAGS) $(call avr_file_flags,$<) -c -o $@ $<

$(AVR_DIR)/blackbox.elf: $(AVR_OBJS)
	@mkdir -p $(@D)
	$(AVR_CC) -o $@ $(AVR_OBJS) $(AVR_LDFLAGS)

$(AVR_DIR)/blackbox.hex: $(AVR_DIR)/blackbox.elf
	avr-objcopy -O ihex -R .eeprom $< $@

size: firmware

# ---- native (SIL) ---------------------------------------------------------
native: $(NATIVE_DIR)/blackbox$(APP_TAG)

$(NATIVE_DIR)/blackbox$(APP_TAG): $(FW_POSIX_SRCS) $(FW_HDRS)
	@mkdir -p $(@D)
	$(NATIVE_CC) $(NATIVE_CFLAGS) $(APP_DEFS) -o $@ $(FW_POSIX_SRCS) -lm

# ---- unit tests (cmocka, ASan + UBSan) ------------------------------------
# Each tests/firmware/test_NAME.c links with TEST_SRCS_NAME.
PROTO_SRCS := $(wildcard $(FW)/src/proto/*.c)
CONTROL_SRCS := $(filter-out $(FW_LAWS),$(wildcard $(FW)/src/control/*.c))
TEST_SRCS_ring := $(FW)/src/hal/ring.c
TEST_SRCS_uart_rx := $(PROTO_SRCS)
TEST_SRCS_uart_rx_8e1 := $(PROTO_SRCS)
TEST_SRCS_proto := $(PROTO_SRCS)
TEST_SRCS_proto_num := $(PROTO_SRCS)
TEST_SRCS_proto_fast := $(PROTO_SRCS) tests/firmware/proto_slow.c
TEST_SRCS_itg3200 := $(FW)/src/drivers/itg3200.c tests/firmware/mock_hal.c
TEST_SRCS_lis331hh := $(FW)/src/drivers/lis331hh.c tests/firmware/mock_hal.c
TEST_SRCS_hmc5883l := $(FW)/src/drivers/hmc5883l.c tests/firmware/mock_hal.c
TEST_SRCS_vec3 := $(CONTROL_SRCS)
TEST_SRCS_guidance := $(CONTROL_SRCS)
TEST_SRCS_quat := $(CONTROL_SRCS)
TEST_SRCS_imu := $(CONTROL_SRCS)
TEST_SRCS_pid := $(CONTROL_SRCS)
TEST_SRCS_pid_pd := $(CONTROL_SRCS)
TEST_DEFS_pid_pd := -DPID_WITH_INTEGRAL=0
TEST_SRCS_modulator_mixer := $(CONTROL_SRCS)
TEST_SRCS_launcher := $(CONTROL_SRCS) $(FW)/src/control/law_launcher.c \
                      $(FW)/src/app/mission.c $(PROTO_SRCS)
TEST_SRCS_satellite := $(CONTROL_SRCS) $(FW)/src/control/law_satellite.c $(PROTO_SRCS)
TEST_SRCS_satellite_app := $(FW)/src/app/app.c $(FW)/src/drivers/itg3200.c \
                           $(FW)/src/drivers/lis331hh.c $(FW)/src/drivers/hmc5883l.c \
                           $(PROTO_SRCS) $(CONTROL_SRCS) $(FW)/src/control/law_satellite.c \
                           tests/firmware/mock_hal.c
TEST_DEFS_satellite_app := -DAPP_WITH_DIAG=0 -DAPP_WITH_ACTS=0 -DAPP_WITH_PAD=0 \
                           -DAPP_WITH_MAG=1 -DAPP_WITH_DATA_TIME=1
TEST_SRCS_app_trigger := $(FW)/src/app/app.c $(FW)/src/drivers/itg3200.c \
                         $(FW)/src/drivers/lis331hh.c $(PROTO_SRCS) $(CONTROL_SRCS) \
                         tests/firmware/fake_law.c tests/firmware/mock_hal.c
TEST_SRCS_mission := $(FW)/src/app/mission.c $(PROTO_SRCS)
TEST_SRCS_app := $(FW)/src/app/app.c $(FW)/src/app/mission.c \
                 $(FW)/src/drivers/itg3200.c $(FW)/src/drivers/lis331hh.c \
                 $(PROTO_SRCS) $(CONTROL_SRCS) $(FW)/src/control/law_guidance.c \
                 tests/firmware/mock_hal.c
TEST_SRCS_posix_hal := $(filter-out $(FW)/src/hal/posix/main.c,$(wildcard $(FW)/src/hal/posix/*.c)) \
                       $(FW)/src/hal/ring.c $(FW)/src/drivers/itg3200.c \
                       $(FW)/src/drivers/lis331hh.c $(FW)/src/drivers/hmc5883l.c

FW_TESTS := $(patsubst tests/firmware/test_%.c,%,$(wildcard tests/firmware/test_*.c))
FW_TEST_BINS := $(addprefix $(TEST_DIR)/test_,$(FW_TESTS))
# Tests built again with a target's switches (the ATmega168 launcher's,
# AVR_DEFS_launcher_atmega168): the same checks hold for the code it runs.
FW_TEST_VARIANTS := proto_nofast proto_num_nofast app_late_reply proto_fast_168 proto_num_168 \
                    launcher_compact quat_compact
TEST_OF_proto_nofast := proto
TEST_DEFS_proto_nofast := -DPROTO_WITH_FAST_PATH=0
TEST_OF_proto_num_nofast := proto_num
TEST_DEFS_proto_num_nofast := -DPROTO_WITH_FAST_PATH=0
TEST_OF_app_late_reply := app
TEST_DEFS_app_late_reply := -DAPP_WITH_EARLY_REPLY=0
# The parser and formatter without the line-rate code (AVR_DEFS_LINE_RATE_OFF).
TEST_OF_proto_fast_168 := proto_fast
TEST_DEFS_proto_fast_168 := -DPROTO_WITH_FAST_FIELDS=0
TEST_OF_proto_num_168 := proto_num
TEST_DEFS_proto_num_168 := -DPROTO_WITH_FAST_FORMAT=0 -DPROTO_WITH_FIXED_SCALE=0
# The launcher's tick and the quaternions in their compact forms (the 168's).
TEST_OF_launcher_compact := launcher
TEST_DEFS_launcher_compact := -DLAUNCHER_WITH_FAST_TICK=0 -DQUAT_WITH_FAST_FORMS=0
TEST_OF_quat_compact := quat
TEST_DEFS_quat_compact := -DQUAT_WITH_FAST_FORMS=0
FW_TEST_BINS += $(addprefix $(TEST_DIR)/variant_,$(FW_TEST_VARIANTS))

.SECONDEXPANSION:
$(TEST_DIR)/test_%: tests/firmware/test_%.c $$(TEST_SRCS_$$*) $(FW_HDRS) \
                    $(wildcard tests/firmware/*.h)
	@mkdir -p $(@D)
	$(NATIVE_CC) $(NATIVE_CFLAGS) $(SAN) $(TEST_DEFS_$*) -Itests/firmware -o $@ $< \
	  $(TEST_SRCS_$*) -lcmocka -lm

$(TEST_DIR)/variant_%: tests/firmware/test_$$(TEST_OF_$$*).c $$(TEST_SRCS_$$(TEST_OF_$$*)) \
                       $(FW_HDRS) $(wildcard tests/firmware/*.h) mk/firmware.mk
	@mkdir -p $(@D)
	$(NATIVE_CC) $(NATIVE_CFLAGS) $(SAN) $(TEST_DEFS_$*) -Itests/firmware -o $@ $< \
	  $(TEST_SRCS_$(TEST_OF_$*)) -lcmocka -lm

test-firmware: $(FW_TEST_BINS)
	@set -e; for t in $(FW_TEST_BINS); do echo "== $$t"; $$t; done

# ---- fuzzing (libFuzzer) --------------------------------------------------
# Two targets: proto (the parser and number code alone) and app (the whole
# native application over the posix HAL and its virtual sensor bus). Each
# starts from its committed, minimised corpus in tests/firmware/fuzz_corpus/
# (read only during a campaign); what a campaign finds goes to
# build/fuzz/corpus-NAME/. `make fuzz-merge` folds those finds that add
# coverage back into the committed corpus (edges only, -use_counters=0,
# which keeps it small). FUZZ_SECONDS is split evenly
# between the targets.
FUZZ_TARGETS := proto app
FUZZ_FLAGS := $(WARN) $(FW_INC) -O1 -g -fsanitize=fuzzer,address,undefined \
              -fno-sanitize-recover=all
FUZZ_SRCS_proto := $(PROTO_SRCS) tests/firmware/proto_slow.c
FUZZ_SRCS_app := $(filter-out $(FW)/src/hal/posix/main.c,$(FW_POSIX_SRCS))
FUZZ_CFLAGS_app := -D_POSIX_C_SOURCE=200809L -DBOARD_BAUD=$(BAUD)UL $(APP_DEFS)
FUZZ_BINS := $(addprefix $(BUILD)/fuzz/fuzz_,$(FUZZ_TARGETS))
FUZZ_COMMITTED := tests/firmware/fuzz_corpus

$(BUILD)/fuzz/fuzz_%: tests/firmware/fuzz_%.c $$(FUZZ_SRCS_$$*) $(FW_HDRS)
	@mkdir -p $(@D)
	clang $(FUZZ_FLAGS) $(FUZZ_CFLAGS_$*) -o $@ $< $(FUZZ_SRCS_$*) -lm

fuzz-build: $(FUZZ_BINS)

fuzz: $(FUZZ_BINS)
	@set -e; for t in $(FUZZ_TARGETS); do \
	  tools/run-fuzz.sh $(BUILD)/fuzz/fuzz_$$t $$(( $(FUZZ_SECONDS) / 2 )) \
	    $(BUILD)/fuzz/corpus-$$t $(FUZZ_COMMITTED)/$$t; done

# A short campaign in every `make test` (10 s a target); any crash fails it.
test-fuzz:
	@$(MAKE) --no-print-directory fuzz FUZZ_SECONDS=20

fuzz-merge: $(FUZZ_BINS)
	@set -e; for t in $(FUZZ_TARGETS); do mkdir -p $(BUILD)/fuzz/corpus-$$t; \
	  before=$$(ls $(FUZZ_COMMITTED)/$$t | wc -l); \
	  $(BUILD)/fuzz/fuzz_$$t -merge=1 -use_counters=0 $(FUZZ_COMMITTED)/$$t $(BUILD)/fuzz/corpus-$$t \
	    >$(BUILD)/fuzz/merge-$$t.log 2>&1; \
	  echo "fuzz-merge: $$t: $$before -> $$(ls $(FUZZ_COMMITTED)/$$t | wc -l) files"; done

.PHONY: fuzz-build fuzz-merge

# ---- flashing a board ------------------------------------------------------
flash: firmware
	avrdude -p $(MCU) -c $(PROGRAMMER) -P $(PORT) -b $(UPLOAD_BAUD) -D \
	  -U flash:w:$(AVR_DIR)/blackbox.hex:i

deps-quiet:
	@tools/ensure-deps.sh

.PHONY: FORCE deps-quiet
FORCE:

# ---- cycle bench (bench/bench_cycles.py) ------------------------------------
# The parser, the CTRL writer and the guidance on a bare ATmega328P under the
# simavr board, built with the firmware's own flags.
CYCLES_ELF := $(BUILD)/bench/parse_cycles.elf
CYCLES_SRCS := bench/cycles/parse_cycles.c $(PROTO_SRCS) $(CONTROL_SRCS) \
               $(FW)/src/control/law_guidance.c $(FW)/src/app/mission.c
CYCLES_OBJS := $(patsubst %.c,$(BUILD)/bench/obj/%.o,$(CYCLES_SRCS))
CYCLES_CFLAGS := $(subst -mmcu=$(MCU),-mmcu=atmega328p,$(AVR_CFLAGS))
$(BUILD)/bench/obj/%.o: %.c $(FW_HDRS) mk/firmware.mk
	@mkdir -p $(@D)
	$(AVR_CC) $(CYCLES_CFLAGS) $(call avr_file_flags,$<) -c -o $@ $<

$(CYCLES_ELF): $(CYCLES_OBJS)
	@mkdir -p $(@D)
	$(AVR_CC) -o $@ $(CYCLES_OBJS) $(subst -mmcu=$(MCU),-mmcu=atmega328p,$(AVR_LDFLAGS))

bench-cycles: $(CYCLES_ELF)
.PHONY: bench-cycles

# ---- tick bench (bench/bench_tick.py) ----------------------------------------
# The launcher law's inner-loop tick and its parts on a bare ATmega328P under
# the simavr board, built with the 328P launcher image's own flags whatever
# APP and MCU say.
TICK_ELF := $(BUILD)/bench-tick/tick_cycles.elf
TICK_SRCS := bench/cycles/tick_cycles.c $(PROTO_SRCS) $(CONTROL_SRCS) \
             $(FW)/src/control/law_launcher.c $(FW)/src/app/mission.c \
             $(FW)/src/drivers/itg3200.c $(FW)/src/drivers/lis331hh.c
TICK_OBJS := $(patsubst %.c,$(BUILD)/bench-tick/obj/%.o,$(TICK_SRCS))
TICK_CFLAGS := $(WARN) $(FW_INC) $(APP_DEFS_launcher) $(AVR_DEFS_launcher_atmega328p) \
               -mmcu=atmega328p -DF_CPU=16000000UL -DBOARD_BAUD=115200UL -Os -flto \
               -ffunction-sections -fdata-sections -fshort-enums -mcall-prologues -mrelax \
               $(AVR_SIZE_FLAGS)
TICK_HOT := $(AVR_HOT_DEFAULT)
$(BUILD)/bench-tick/obj/%.o: %.c $(FW_HDRS) mk/firmware.mk
	@mkdir -p $(@D)
	$(AVR_CC) $(TICK_CFLAGS) $(if $(filter $(TICK_HOT),$<),,$(AVR_COLD_FLAGS)) -c -o $@ $<

$(TICK_ELF): $(TICK_OBJS)
	@mkdir -p $(@D)
	$(AVR_CC) -o $@ $(TICK_OBJS) $(subst -mmcu=$(MCU),-mmcu=atmega328p,$(AVR_LDFLAGS))

bench-tick: $(TICK_ELF)
.PHONY: bench-tick
