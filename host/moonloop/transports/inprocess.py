"""inprocess: the firmware compiled as a shared library for this machine
(build/native/libblackbox-APP.so, `make inprocess APP=guidance|launcher`)
and run inside the host's own process through cffi in ABI mode (no
compiler at import time), with no pipes and no child process.

The library is the same application, law, protocol and drivers as the
native black box (firmware/src/hal/inproc/inproc.h): the bytes that go in
and come out are the ones `--link sil` carries, and in plant mode
(`InProcessLink(..., plant=True)`) each `plant_step` is the same exchange as
SilLink's TICK/ACT lines, with the sample as the float32 the box would have
parsed and the actuators as the ACT line prints them.

The firmware keeps its state in statics, as on the board, so one loaded
copy is one black box. Each link loads a private copy of the file (an
anonymous memory file, or a temporary file unlinked at once), so any number
of independent boxes can run side by side in one process."""
from __future__ import annotations

import functools
import os
import pathlib
import tempfile
import time
from typing import Any

from ..protocol import BlockSplitter
from .base import ActuatorReadback, Exchange, LinkError, SensorSample, StepClock
from .stream import StreamLink

# Found from the package's place in the repository, as sil.py finds the
# native black box, so `--link inprocess` works from any directory.
REPO_ROOT = pathlib.Path(__file__).resolve().parents[3]
NATIVE_DIR = REPO_ROOT / "build" / "native"
INPROC_VERSION = 2          # firmware/src/hal/inproc/inproc.h
OUT_MAX = 8192              # INPROC_OUT_MAX
IN_CHUNK = 2048             # bytes given to the box per call (INPROC_IN_MAX is 4096)
TERMINATORS = {b"\x00": 0, b";": ord(";"), b"\r": ord("\r"), b"\n": ord("\n")}

_CDEF = """
typedef struct { float gyro_rad_s[3]; float accel_m_s2[3]; float temp_c; } inproc_sample;
typedef struct { uint32_t t_us; uint16_t servo_us[4]; int16_t coil_q15[2]; } inproc_act;
typedef struct { uint32_t in_dropped; uint16_t rx_overruns, rx_errors, tx_overruns;
                 uint32_t polls; } inproc_counters;
int inproc_version(void);
bool inproc_claim(void);
const char *inproc_app(void);
void inproc_start(uint8_t terminator, bool pad, bool plant);
uint32_t inproc_write(const uint8_t *bytes, uint32_t n);
void inproc_run(void);
uint32_t inproc_exchange(const uint8_t *bytes, uint32_t n, uint8_t *out, uint32_t cap);
uint32_t inproc_read(uint8_t *out, uint32_t cap);
void inproc_set_sensors(const inproc_sample *sample);
bool inproc_tick(uint32_t t_us, const inproc_sample *sample, inproc_act *out);
void inproc_get_counters(inproc_counters *out);
bool inproc_law_step(const double *data, double *ctrl);
uint32_t inproc_law_fields(void);
uint32_t inproc_law_tick_us(void);
bool inproc_parse_number(const char *text, float *out);
bool inproc_field_format(double x, char *out, uint32_t cap);
double inproc_reply_number(float v);
"""


def library_path(app: str) -> pathlib.Path:
    """Where `make inprocess APP=app` puts the library."""
    return NATIVE_DIR / f"libblackbox-{app}.so"


@functools.lru_cache(maxsize=1)
def _ffi() -> Any:
    """The declarations of inproc.h (parsed once; immutable)."""
    try:
        import cffi
    except ImportError as e:          # a dependency of the package
        raise LinkError(f"inprocess: cffi is not installed ({e})") from None
    ffi = cffi.FFI()
    ffi.cdef(_CDEF)
    return ffi


def load_private_copy(path: pathlib.Path, name: str = "inprocess") -> tuple[Any, int]:
    """A copy of the library of its own (its own statics: its own black box),
    and the descriptor that holds it (-1: none; close it after unloading).
    dlopen() returns the handle it has for a name or a file already loaded,
    so the bytes are copied first: into an anonymous memory file where the
    system has them (Linux memfd: nothing on disk, works with a noexec
    /tmp), kept open while loaded so its name is unique, else into a
    temporary file unlinked once loaded. The copy must then claim itself
    (inproc_claim): a copy already in use is never shared."""
    ffi = _ffi()
    if not path.is_file():
        raise LinkError(f"{name}: {path} not found (build it with `make inprocess "
                        f"APP={path.stem.removeprefix('libblackbox-')}`)")
    image = path.read_bytes()
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create("moonloop-box", 0)
        os.write(fd, image)
        lib = _dlopen(ffi, f"/proc/self/fd/{fd}", path, name, quiet=True)
        if lib is not None and _claimed(lib, path, name):
            return lib, fd
        os.close(fd)
    fd, copy = tempfile.mkstemp(prefix="moonloop-box-", suffix=".so")
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(image)
        lib = _dlopen(ffi, copy, path, name, quiet=False)
    finally:
        os.unlink(copy)
    if not _claimed(lib, path, name):
        raise LinkError(f"{name}: the copy of {path} just loaded is already in use by "
                        "another box (the system shared it)")
    return lib, -1


def _dlopen(ffi: Any, where: str, path: pathlib.Path, name: str, quiet: bool) -> Any:
    try:
        return ffi.dlopen(where)
    except OSError as e:
        if quiet:
            return None           # try the next way
        raise LinkError(f"{name}: cannot load {path}: {e}") from None


def _claimed(lib: Any, path: pathlib.Path, name: str) -> bool:
    """Checks the library is ours and claims its copy (False: in use)."""
    try:
        version = lib.inproc_version()
    except AttributeError:
        raise LinkError(f"{name}: {path} is not a moonloop in-process library "
                        "(no inproc_version)") from None
    if version != INPROC_VERSION:
        raise LinkError(f"{name}: {path} speaks in-process version {version}, this "
                        f"package {INPROC_VERSION}: rebuild it with `make inprocess`")
    return bool(lib.inproc_claim())


def _act_duty(q15: int) -> float:
    """A coil duty as the ACT line prints it (%.6f of q15 / 32767) and
    parse_act_line reads it back: the plant sees the same number."""
    return float("%.6f" % (q15 / 32767.0))


class InProcessLink(StreamLink):
    """A black box inside this process (see the module docstring).

    `library` is the shared library (default: the repository's
    build/native/libblackbox-APP.so for `app`). `terminator` is the byte the
    box ends its replies with (newline, as the pipe-driven box on a pipe).
    With `sensors`, set_sensors() shows each sample to the box's virtual
    sensors (as SilLink(sensors=True) does with SENS lines). With `plant`,
    the box runs on the host's clock: plant_step() carries the sensors and
    reads the actuators back, and receive() returns at once with what the
    box has sent (None when nothing)."""

    def __init__(self, app: str = "guidance", library: str | os.PathLike[str] | None = None,
                 name: str | None = None, sensors: bool = False, plant: bool = False,
                 terminator: bytes = b"\n", pad: bool = False) -> None:
        super().__init__(name or ("inprocess" if app == "guidance" else f"inprocess:{app}"))
        if terminator not in TERMINATORS:
            raise LinkError(f"{self.name}: terminator {terminator!r}: expected NUL, ';', "
                            "CR or LF")
        self.app = app
        self.library = pathlib.Path(library) if library is not None else library_path(app)
        self.uses_sensors = sensors
        self.plant = plant
        self._terminator = TERMINATORS[terminator]
        self._pad = pad
        self._clock = StepClock()
        self._lib: Any = None
        self._out: Any = None
        self._sample: Any = None
        self._act: Any = None
        self._ffi: Any = None
        self._holder_fd = -1

    # ---- base.Link -------------------------------------------------------------
    def open(self) -> None:
        if self._lib is not None:
            raise LinkError(f"{self.name}: already open")
        lib, self._holder_fd = load_private_copy(self.library, self.name)
        self._lib = lib
        built_for = _ffi().string(lib.inproc_app()).decode("ascii", "replace")
        if built_for != self.app:
            self.close()
            raise LinkError(f"{self.name}: {self.library} holds the {built_for} application, "
                            f"not {self.app}")
        ffi = _ffi()
        self._out = ffi.new("uint8_t[]", OUT_MAX)
        self._sample = ffi.new("inproc_sample *")
        self._act = ffi.new("inproc_act *")
        self._clock = StepClock()
        self._ffi = ffi
        self._splitter = BlockSplitter()      # a reopened link starts afresh
        self._ready.clear()
        self._sent_at = None
        lib.inproc_start(self._terminator, self._pad, self.plant)
        super().open()

    def close(self) -> None:
        super().close()
        lib, self._lib = self._lib, None
        if lib is not None:
            try:
                _ffi().dlclose(lib)
            except (OSError, ValueError):
                pass                    # nothing left to release
        if self._holder_fd >= 0:
            os.close(self._holder_fd)
            self._holder_fd = -1

    def set_sensors(self, sample: SensorSample) -> None:
        if self._lib is None or not self.uses_sensors or self.plant:
            return
        if self._fill_sample(sample):
            self._lib.inproc_set_sensors(self._sample)

    def plant_step(self, dt_s: float, sample: SensorSample) -> ActuatorReadback:
        """The clock to the accumulated time (integer us), the box's ticks
        due on the way, then its actuators."""
        if not self.plant or self._lib is None:
            raise LinkError(f"{self.name}: plant_step needs the link opened in plant mode "
                            "(InProcessLink(..., plant=True), LinkOptions(plant=True))")
        self._clock.advance(dt_s, self.name)
        t_us = self._clock.us
        if t_us > 0xFFFFFFFF:
            raise LinkError(f"{self.name}: the box's clock passed 2^32 us (71.6 min)")
        if not self._fill_sample(sample):
            raise LinkError(f"{self.name}: sensor sample at {t_us} us is not finite "
                            f"float32 ({sample}); the black box would refuse it")
        act = self._act
        if not self._lib.inproc_tick(t_us, self._sample, act):
            raise LinkError(f"{self.name}: the black box did not finish the tick at "
                            f"{t_us} us (its inner loop did not run the ticks due)")
        self._collect()
        return ActuatorReadback(t_s=t_us / 1e6,
                                valve_us=(float(act.servo_us[0]), float(act.servo_us[1]),
                                          float(act.servo_us[2]), float(act.servo_us[3])),
                                coil_duty=(_act_duty(act.coil_q15[0]),
                                           _act_duty(act.coil_q15[1])))

    def send(self, block: bytes) -> None:
        """The box takes the bytes at once and answers before this returns
        (in plant mode: at the next plant_step, before its tick)."""
        lib = self._lib
        if lib is None or not self._open:
            raise LinkError(f"{self.name}: not open")
        n = len(block)
        self._sent_at = time.perf_counter()      # the latency: the box's time to answer
        if self.plant:
            if lib.inproc_write(block, n) != n:
                raise LinkError(f"{self.name}: {n} bytes do not fit the box's input queue "
                                "(4096 bytes between plant steps)")
        else:
            for i in range(0, n, IN_CHUNK):
                chunk = block[i:i + IN_CHUNK] if n > IN_CHUNK else block
                got = lib.inproc_exchange(chunk, len(chunk), self._out, OUT_MAX)
                if got:
                    self._take(got)

    def receive(self, timeout_s: float) -> bytes | None:
        """Everything the box sent is here already: look, never wait."""
        if not self._ready:
            if not self._open:
                raise LinkError(f"{self.name}: not open")
            return None
        block, arrived = self._ready.popleft()
        sent = self._sent_at
        self._exchange = Exchange(latency_s=None if sent is None else max(0.0, arrived - sent))
        return block

    def _take(self, n: int) -> None:
        """n bytes the box sent (in self._out) through the block splitter."""
        now = time.perf_counter()
        for block in self._splitter.feed(self._ffi.buffer(self._out, n)[:]):
            self._ready.append((block, now))

    def _collect(self) -> None:
        n = self._lib.inproc_read(self._out, OUT_MAX)
        if n:
            self._take(n)

    def _fill_sample(self, sample: SensorSample) -> bool:
        """The sample as the pipe-driven box gets it: each value printed
        with 9 significant digits (sil.sensor_line) and read back, then
        rounded to float32 (as its strtod and cast do). False, and nothing
        shown, when a value is not a finite float32 (that box drops the line)."""
        r, f = sample.rates_rad_s, sample.specific_force_m_s2
        values = [float("%.9g" % v) for v in (r[0], r[1], r[2], f[0], f[1], f[2],
                                               sample.temperature_c)]
        if not all(abs(v) <= 3.0e38 for v in values):      # NaN fails too
            return False
        s = self._sample
        s.gyro_rad_s[0], s.gyro_rad_s[1], s.gyro_rad_s[2] = values[0], values[1], values[2]
        s.accel_m_s2[0], s.accel_m_s2[1], s.accel_m_s2[2] = values[3], values[4], values[5]
        s.temp_c = values[6]
        return True

    # ---- the law without the text (the campaign's flight loop) ----------------------------
    def law_entry(self) -> tuple[int, int] | None:
        """(address of this box's inproc_law_step, the DATA fields its law
        reads): its law called directly on DATA's fields, with the rounding
        the text would give them (inproc.h), by the simulator's compiled
        flight loop (Simulator.fly_law). None when the box is not open, runs
        in plant mode, reads its sensors (the loop shows it none) or its law
        has an inner loop (its ticks run between DATA on the text path)."""
        lib = self._lib
        if (lib is None or not self._open or self.plant or self.uses_sensors
                or lib.inproc_law_tick_us() != 0):
            return None
        ffi = self._ffi
        return (int(ffi.cast("uintptr_t", lib.inproc_law_step)), int(lib.inproc_law_fields()))

    def parse_number(self, text: str) -> float | None:
        """The firmware's number parser on one field's text (float32), None
        when it refuses it."""
        if self._lib is None:
            raise LinkError(f"{self.name}: not open")
        out = self._ffi.new("float *")
        return float(out[0]) if self._lib.inproc_parse_number(text.encode("ascii"), out) else None

    # ---- counters ---------------------------------------------------------------------
    def box_counters(self) -> dict[str, int]:
        """The library's own counts (input refused, UART overruns, polls)."""
        if self._lib is None:
            return {}
        c = _ffi().new("inproc_counters *")
        self._lib.inproc_get_counters(c)
        return {"in_dropped": c.in_dropped, "rx_overruns": c.rx_overruns,
                "rx_errors": c.rx_errors, "tx_overruns": c.tx_overruns, "polls": c.polls}


__all__ = ["InProcessLink", "library_path", "load_private_copy"]
