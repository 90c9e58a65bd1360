"""sil: the firmware compiled for the host (build/native/blackbox), started
as a child process and spoken to over its stdin/stdout pipes.

In plant mode (`SilLink(..., plant=True)`) the box is also started with
`--sensors fd:N --readback fd:M` and runs on a virtual clock that only the
host moves: each `plant_step` writes one `TICK,<t_us>,gx,gy,gz,ax,ay,az,temp_c`
line on N and reads the box's `ACT,<t_us>,s0,s1,s2,s3,cx,cz` line from M
(docs/physical-loop.md). Protocol blocks still go over stdin/stdout."""
from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import subprocess
import tempfile
import time
from typing import Sequence

from .base import ActuatorReadback, LinkError, SensorSample, StepClock
from .fdio import read_available, wait_readable, write_all
from .stream import DEFAULT_WRITE_TIMEOUT_S, StreamLink

# Found from the package's place in the repository, as simavr.py finds the
# board and the ELF, so `--link sil` works from any directory.
REPO_ROOT = pathlib.Path(__file__).resolve().parents[3]
DEFAULT_BLACKBOX = REPO_ROOT / "build" / "native" / "blackbox"
LAUNCHER_BLACKBOX = REPO_ROOT / "build" / "native" / "blackbox-launcher"
SATELLITE_BLACKBOX = REPO_ROOT / "build" / "native" / "blackbox-satellite"
# How long the box may take to answer one TICK (wall clock) before it counts
# as hung: a step is microseconds of work, so this only catches a dead box.
PLANT_TIMEOUT_S = 5.0
TICK_WRAP_US = 1 << 32   # TICK's t_us: the box's 32-bit microsecond clock
STOP_TIMEOUT_S = 2.0
SPIN_S = 200e-6      # how long a wait for the reply polls before it sleeps


def sensor_line(sample: SensorSample) -> bytes:
    """The native black box's sensor sample line (its --sensors source):
    SENS,gx,gy,gz,ax,ay,az,temp_c in rad/s, m/s^2, deg C; 9 digits hold a
    float32 exactly."""
    r, f = sample.rates_rad_s, sample.specific_force_m_s2
    return (b"SENS,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n"
            % (r[0], r[1], r[2], f[0], f[1], f[2], sample.temperature_c))


def tick_line(t_us: int, sample: SensorSample) -> bytes:
    """The plant step's sensor line: the box's clock goes to t_us and its
    sensors show the sample (same units and digits as SENS), then the
    magnetometer's field in tesla when the sample has one (the box's
    virtual HMC5883L answers only then)."""
    r, f = sample.rates_rad_s, sample.specific_force_m_s2
    line = (b"TICK,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g"
            % (t_us, r[0], r[1], r[2], f[0], f[1], f[2], sample.temperature_c))
    if sample.magnetic_field_T is not None:
        b = sample.magnetic_field_T
        line += b",%.9g,%.9g,%.9g" % (b[0], b[1], b[2])
    return line + b"\n"


def parse_act_line(line: bytes, t_us: int) -> ActuatorReadback | None:
    """ACT,<t_us>,s0,s1,s2,s3,cx,cz as the box answers TICK,<t_us>; None when
    the line is anything else (wrong time, wrong count, not numbers)."""
    fields = line.strip().split(b",")
    if len(fields) != 8 or fields[0] != b"ACT" or fields[1] != b"%d" % t_us:
        return None
    try:
        values = [float(v) for v in fields[2:]]
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in values):
        return None
    s0, s1, s2, s3, cx, cz = values
    if not (-1.0 <= cx <= 1.0 and -1.0 <= cz <= 1.0):
        return None
    return ActuatorReadback(t_s=t_us / 1e6, valve_us=(s0, s1, s2, s3), coil_duty=(cx, cz))


class SilLink(StreamLink):
    """A black box process on pipes. `command` is the program and its
    arguments (default: build/native/blackbox); the process gets the protocol
    on stdin and answers on stdout. With `sensors`, it also gets
    `--sensors fd:N`, a pipe on which each set_sensors() writes a SENS line
    before the DATA it belongs to (the firmware reads the latest line when it
    reads its sensors). With `plant`, the box runs on the host's clock:
    plant_step() carries the sensors (set_sensors is then ignored) and reads
    the actuators back, one TICK/ACT exchange per physics step, and receive()
    returns at once with what the box has sent (None when nothing)."""

    def __init__(self, command: Sequence[str] | None = None, name: str = "sil",
                 write_timeout_s: float = DEFAULT_WRITE_TIMEOUT_S,
                 cwd: str | os.PathLike[str] | None = None,
                 sensors: bool = False, plant: bool = False,
                 plant_timeout_s: float = PLANT_TIMEOUT_S) -> None:
        super().__init__(name, write_timeout_s)
        self.command = list(command) if command else [str(DEFAULT_BLACKBOX)]
        self.cwd = cwd
        self.uses_sensors = sensors
        self.plant = plant
        self.plant_timeout_s = plant_timeout_s
        self._clock = StepClock()
        self._readback_fd = -1
        self._act_buffer = b""
        self._tick_in_flight: int | None = None     # t_us of the TICK awaiting its ACT
        self._proc: subprocess.Popen[bytes] | None = None
        self._stderr: tempfile._TemporaryFileWrapper[bytes] | None = None
        self._in_fd = -1
        self._out_fd = -1
        self._sensor_fd = -1
        self.sensor_lines_dropped = 0

    def open(self) -> None:
        program = pathlib.Path(self.command[0])
        if os.sep in self.command[0] and not program.exists():
            raise LinkError(f"{self.name}: {program} not found (build it with "
                            "`make native`)")
        self._stderr = tempfile.TemporaryFile()
        command, child_ends = self._child_pipes()
        try:
            self._proc = subprocess.Popen(
                command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                stderr=self._stderr, bufsize=0, cwd=self.cwd, pass_fds=child_ends)
        except OSError as e:
            raise LinkError(f"{self.name}: cannot start {self.command[0]}: "
                            f"{e.strerror}") from None
        finally:
            for fd in child_ends:
                os.close(fd)
        assert self._proc.stdin is not None and self._proc.stdout is not None
        self._in_fd = self._proc.stdin.fileno()
        self._out_fd = self._proc.stdout.fileno()
        os.set_blocking(self._in_fd, False)
        os.set_blocking(self._out_fd, False)
        super().open()

    def _child_pipes(self) -> tuple[list[str], tuple[int, ...]]:
        """The command with its sensor (and readback) descriptors, and the
        child's ends of those pipes (closed here once it has started)."""
        command: list[str] = list(self.command)
        if not (self.uses_sensors or self.plant):
            return command, ()
        sensor_child, self._sensor_fd = os.pipe()
        os.set_blocking(self._sensor_fd, False)
        command += ["--sensors", f"fd:{sensor_child}"]
        if not self.plant:
            return command, (sensor_child,)
        self._readback_fd, readback_child = os.pipe()
        os.set_blocking(self._readback_fd, False)
        command += ["--readback", f"fd:{readback_child}"]
        return command, (sensor_child, readback_child)

    def plant_step(self, dt_s: float, sample: SensorSample) -> ActuatorReadback:
        """TICK to the accumulated time (integer us), then the box's ACT."""
        self.plant_begin(dt_s, sample)
        return self.plant_end()

    def plant_begin(self, dt_s: float, sample: SensorSample) -> None:
        """plant_step's first half: the TICK goes out and the box runs to it
        while the caller computes (transports.base.SplitPlantLink)."""
        if not self.plant or self._readback_fd < 0:
            raise LinkError(f"{self.name}: plant_step needs the link opened in plant "
                            "mode (SilLink(..., plant=True), LinkOptions(plant=True))")
        if self._tick_in_flight is not None:
            raise LinkError(f"{self.name}: a plant step is already in flight (plant_end first)")
        self._clock.advance(dt_s, self.name)
        # The box's clock is hal_micros(), 32 bits: TICK carries the time
        # modulo 2^32 (71.6 min), which the box compares modulo 2^32 too, so
        # a flight of hours (nine orbits) runs on; the readback's time is the
        # host's whole count.
        t_us = self._clock.us % TICK_WRAP_US
        try:
            write_all(self._sensor_fd, tick_line(t_us, sample), self.name,
                      self.plant_timeout_s)
        except LinkError as e:
            raise LinkError(self._death_note() if self._exited() else str(e)) from None
        self._tick_in_flight = t_us

    def plant_end(self) -> ActuatorReadback:
        """plant_step's second half: the box's ACT for the TICK in flight."""
        t_us, self._tick_in_flight = self._tick_in_flight, None
        if t_us is None:
            raise LinkError(f"{self.name}: no plant step in flight (plant_begin first)")
        line = self._read_act_line(t_us)
        readback = parse_act_line(line, t_us)
        if readback is None:
            raise LinkError(f"{self.name}: the black box answered TICK,{t_us} with "
                            f"{line[:120]!r}; expected ACT,{t_us},s0,s1,s2,s3,cx,cz "
                            "(docs/physical-loop.md)")
        return dataclasses.replace(readback, t_s=self._clock.us / 1e6)

    def _read_act_line(self, t_us: int) -> bytes:
        deadline = time.perf_counter() + self.plant_timeout_s
        while b"\n" not in self._act_buffer:
            remaining = deadline - time.perf_counter()
            if remaining <= 0 or not self._wait_fd(self._readback_fd, remaining):
                if self._exited():
                    raise LinkError(self._death_note())
                raise LinkError(f"{self.name}: the black box did not answer TICK,{t_us} "
                                f"within {self.plant_timeout_s:g} s (no ACT line on its "
                                "readback descriptor)")
            try:
                self._act_buffer += read_available(self._readback_fd, self.name)
            except LinkError:
                raise LinkError(self._death_note()) from None
        line, self._act_buffer = self._act_buffer.split(b"\n", 1)
        return line

    def receive(self, timeout_s: float) -> bytes | None:
        """In plant mode the box's time moves only in plant_step, and what it
        sent during a step is in the pipe before its ACT: so look, never
        wait (as the simavr link in plant mode)."""
        return super().receive(0.0 if self.plant else timeout_s)

    def _exited(self) -> bool:
        return self._proc is not None and self._proc.poll() is not None

    def set_sensors(self, sample: SensorSample) -> None:
        if self._sensor_fd < 0 or self.plant:
            return
        try:
            os.write(self._sensor_fd, sensor_line(sample))
        except BlockingIOError:
            # The black box has not read the last ~60 KB of samples; it only
            # wants the latest, and the next one will come.
            self.sensor_lines_dropped += 1
        except OSError:
            raise LinkError(self._death_note()) from None

    def _wait_readable(self, timeout_s: float) -> bool:
        return self._wait_fd(self._out_fd, timeout_s)

    @staticmethod
    def _wait_fd(fd: int, timeout_s: float) -> bool:
        # The black box answers within tens of microseconds: poll for a
        # moment before sleeping, since waking a sleeping process costs
        # about as much again (bench/bench_sil.py).
        start = time.perf_counter()
        spin = min(SPIN_S, timeout_s)
        while time.perf_counter() - start < spin:
            if wait_readable(fd, 0.0):
                return True
        return wait_readable(fd, max(0.0, timeout_s - (time.perf_counter() - start)))

    def _read(self) -> bytes:
        try:
            return read_available(self._out_fd, self.name)
        except LinkError:
            raise LinkError(self._death_note()) from None

    def _write(self, data: bytes) -> None:
        try:
            write_all(self._in_fd, data, self.name, self.write_timeout_s)
        except LinkError as e:
            if self._proc is not None and self._proc.poll() is not None:
                raise LinkError(self._death_note()) from None
            raise e

    def _death_note(self) -> str:
        """What to say when the process went away: exit code and stderr."""
        code = None
        if self._proc is not None:
            try:
                code = self._proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                code = None
        note = f"{self.name}: the black box ({self.command[0]}) "
        note += ("closed its output" if code is None
                 else f"exited with code {code}")
        tail = self.stderr_tail()
        return note + (f"; its last words: {tail}" if tail else "")

    def stderr_tail(self, limit: int = 300) -> str:
        if self._stderr is None:
            return ""
        try:
            self._stderr.seek(0, os.SEEK_END)
            size = self._stderr.tell()
            self._stderr.seek(max(0, size - limit))
            text = self._stderr.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return ""
        return " | ".join(line.strip() for line in text.splitlines() if line.strip())

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    def close(self) -> None:
        super().close()
        proc, self._proc = self._proc, None
        # End of input on every pipe first: a box on the virtual clock may be
        # waiting for its next TICK rather than for stdin.
        for attr in ("_sensor_fd", "_readback_fd"):
            fd = getattr(self, attr)
            if fd >= 0:
                os.close(fd)
                setattr(self, attr, -1)
        if proc is not None:
            for stream in (proc.stdin, proc.stdout):
                try:
                    if stream is not None:
                        stream.close()
                except OSError:
                    pass
            try:
                proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.terminate()
                try:
                    proc.wait(timeout=STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=STOP_TIMEOUT_S)
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None
