# The firmware as a shared library for the host's own process (issue 11):
# build/native/libblackbox-$(APP).so, the application, its law, the
# protocol and the drivers over hal/inproc/ (and the posix build's virtual
# bus), loaded by host/moonloop/transports/inprocess.py with cffi. Only the
# inproc_* entry points are exported, so private copies of the file loaded
# side by side never bind to each other's symbols.

INPROC_HAL_SRCS := $(FW)/src/hal/inproc/hal_inproc.c $(FW)/src/hal/posix/vbus.c \
                   $(FW)/src/hal/posix/outputs.c
INPROC_SRCS := $(FW_CORE_SRCS) $(INPROC_HAL_SRCS)
INPROC_LIB := $(NATIVE_DIR)/libblackbox-$(APP).so
INPROC_CFLAGS := $(NATIVE_CFLAGS) $(APP_DEFS) -DINPROC_APP_NAME='"$(APP)"' -fPIC \
                 -fvisibility=hidden
INPROC_LDFLAGS := -shared -Wl,-Bsymbolic -Wl,-z,defs

# The 3-DOF point mass's dynamics (sim/pointmass.c), which the simulator
# calls (host/moonloop/models/pointmass.py), the 6-DOF rigid body's
# (sim/rigidbody.c, host/moonloop/sim/rigidbody.py), and sim/flight.c, the
# 3-DOF simulator's steady step and flight loop: no firmware in it.
SIM_LIB := $(NATIVE_DIR)/libmoonsim.so
SIM_SRCS := $(sort $(wildcard sim/*.c) sim/rigidbody.c)
SIM_CFLAGS := $(WARN) -O2 -g -fPIC -fvisibility=hidden -ffp-contract=off

# The in-process HAL's unit test (tests/firmware/test_inproc.c, run by
# `make test-firmware` under ASan and UBSan) links the guidance application.
TEST_SRCS_inproc := $(INPROC_HAL_SRCS) $(filter-out $(FW_LAWS),$(FW_CORE_SRCS)) \
                    $(FW)/src/control/law_guidance.c
TEST_DEFS_inproc := -DINPROC_APP_NAME='"guidance"'

inprocess: $(INPROC_LIB) $(SIM_LIB)

sim-lib: $(SIM_LIB)

$(SIM_LIB): $(SIM_SRCS) $(wildcard sim/*.h) mk/inprocess.mk
	@mkdir -p $(@D)
	$(NATIVE_CC) $(SIM_CFLAGS) $(INPROC_LDFLAGS) -o $@ $(SIM_SRCS) -lm

$(INPROC_LIB): $(INPROC_SRCS) $(FW_HDRS) mk/inprocess.mk
	@mkdir -p $(@D)
	$(NATIVE_CC) $(INPROC_CFLAGS) $(INPROC_LDFLAGS) -o $@ $(INPROC_SRCS) -lm

.PHONY: inprocess sim-lib
