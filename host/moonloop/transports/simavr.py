"""The simavr link: the firmware ELF running inside the board build/hil/moonbox.

`LockstepBoard` drives one moonbox process through its lockstep line
protocol (docs/hil.md): every command is one line, every answer one JSON
object. Emulated time advances only inside `xfer` and `run`, so the same
inputs always give the same cycles.

`SimavrLink` puts the `Link` interface over it for the runner, in one of two
modes chosen when it is built:
- exchange mode (default): `send` queues a block, `receive` feeds the queued
  bytes at the line rate and runs the MCU until it has answered (or the
  time-out, in emulated seconds, has passed);
- plant mode (`plant=True`): emulated time moves only in `plant_step`, one
  `step` command per physics step that sets the sensors, carries the bytes
  queued by `send` and runs the step's cycles; the blocks the firmware sent
  are kept, and `receive` only hands out a kept block (None when there is
  none: it never runs the MCU itself, whatever its time-out).
`last_exchange` reports the cycle stamps and the actuator readback.
"""
from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from .base import ActuatorReadback, Exchange, LinkError, SensorSample, StepClock

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_MOONBOX = REPO_ROOT / "build" / "hil" / "moonbox"
DEFAULT_ELF = REPO_ROOT / "build" / "avr" / "blackbox.elf"
LAUNCHER_ELF = REPO_ROOT / "build" / "avr-launcher" / "blackbox.elf"
SATELLITE_ELF = REPO_ROOT / "build" / "avr-satellite" / "blackbox.elf"
DEFAULT_FREQ_HZ = 16_000_000
# How long, in wall-clock seconds, one command may take beyond its emulated
# time at a pessimistic emulation speed (1x real time), before the board
# counts as hung.
WALL_MARGIN_S = 10.0
# How long a board whose output has closed may take to exit.
EXIT_WAIT_S = 5.0


class BoardError(LinkError):
    """The board refused a command or stopped; the message says why."""


def exit_status_text(code: int) -> str:
    """A process' return code in words: 'exit 2', 'killed by SIGSEGV'."""
    if code >= 0:
        return f"exit {code}"
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = f"signal {-code}"
    return f"killed by {name}"


@dataclass
class BoardConfig:
    elf: Path | None = DEFAULT_ELF
    moonbox: Path = DEFAULT_MOONBOX
    mcu: str = "atmega328p"
    freq_hz: int = DEFAULT_FREQ_HZ
    terminator: bytes = b"\0"
    vcd: Path | None = None
    extra_args: Sequence[str] = ()

    def argv(self) -> list[str]:
        args = [str(self.moonbox), "--mcu", self.mcu, "--freq", str(self.freq_hz),
                "--terminator", self.terminator.hex()]
        if self.elf is not None:
            args += ["--elf", str(self.elf)]
        if self.vcd is not None:
            args += ["--vcd", str(self.vcd)]
        return args + list(self.extra_args)


class LockstepBoard:
    """One moonbox process in lockstep mode, over its stdin/stdout."""

    def __init__(self, config: BoardConfig | None = None) -> None:
        self.config = config or BoardConfig()
        self._proc: subprocess.Popen[bytes] | None = None
        self._buffer = b""
        self._deadline: float | None = None    # a command in flight: when it is overdue

    # ---- process ---------------------------------------------------------
    def start(self) -> None:
        if not Path(self.config.moonbox).is_file():
            raise BoardError(f"simavr board not built: {self.config.moonbox} (run `make hil`)")
        if self.config.elf is not None and not Path(self.config.elf).is_file():
            raise BoardError(f"firmware image not found: {self.config.elf} (run `make firmware`)")
        self._proc = subprocess.Popen(self.config.argv(), stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.command("hello", emulated_s=0.0)

    def close(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        try:
            if proc.poll() is None and proc.stdin:
                proc.stdin.write(b"quit\n")
                proc.stdin.flush()
            proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            proc.kill()
            proc.wait(timeout=5)
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream:
                try:
                    stream.close()
                except OSError:     # a dead board: stdin's unsent "quit" cannot flush
                    pass

    def __enter__(self) -> "LockstepBoard":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- protocol --------------------------------------------------------
    def _stderr_tail(self) -> str:
        """Why the board stopped: its exit status and the end of its stderr.

        The board's stdout can close a moment before the process is reaped;
        it is waited for (briefly) so that the reason is never lost."""
        proc = self._proc
        if proc is None or proc.stderr is None:
            return ""
        try:
            code = proc.wait(timeout=EXIT_WAIT_S)
        except subprocess.TimeoutExpired:
            return "(still running, no reason given)"
        message = proc.stderr.read().decode(errors="replace").strip()[-2000:]
        return f"{exit_status_text(code)}: {message or 'no message'}"

    def _read_line(self, deadline: float) -> bytes:
        assert self._proc is not None and self._proc.stdout is not None
        fd = self._proc.stdout.fileno()
        while b"\n" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise BoardError("simavr board did not answer in time (hung?)")
            ready, _, _ = select.select([fd], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                raise BoardError(f"simavr board exited: {self._stderr_tail()}")
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line

    def command(self, line: str, emulated_s: float) -> dict[str, Any]:
        """Sends one command; returns its answer. Raises BoardError when the
        board refuses it (the answer's message) or dies."""
        self.send_command(line, emulated_s)
        return self.answer()

    def send_command(self, line: str, emulated_s: float) -> None:
        """The first half of command(): sends the line and returns at once;
        answer() reads what it gives. One command in flight at a time."""
        if self._proc is None or self._proc.stdin is None:
            raise BoardError("simavr board not started")
        if self._deadline is not None:
            raise BoardError("simavr board: a command is still in flight (read its answer first)")
        try:
            self._proc.stdin.write(line.encode() + b"\n")
            self._proc.stdin.flush()
        except OSError as e:
            raise BoardError(f"simavr board gone: {e}; {self._stderr_tail()}") from e
        self._deadline = time.monotonic() + WALL_MARGIN_S + emulated_s

    def answer(self) -> dict[str, Any]:
        """The answer of the command sent by send_command()."""
        if self._deadline is None:
            raise BoardError("simavr board: no command in flight")
        deadline, self._deadline = self._deadline, None
        reply = json.loads(self._read_line(deadline))
        if not reply.get("ok"):
            raise BoardError(f"simavr board: {reply.get('error', reply)}")
        return reply

    def cycles(self, seconds: float) -> int:
        return max(1, int(round(seconds * self.config.freq_hz)))

    def xfer(self, data: bytes, max_cycles: int, replies: int = 1) -> dict[str, Any]:
        """Feeds data at the line rate, runs until `replies` terminators were
        sent and all data fed, or max_cycles passed."""
        payload = data.hex() if data else "-"
        return self.command(f"xfer {payload} {max_cycles} {replies}",
                            emulated_s=max_cycles / self.config.freq_hz)

    def run(self, cycles: int) -> dict[str, Any]:
        return self.command(f"run {cycles}", emulated_s=cycles / self.config.freq_hz)

    def sensors(self, sample: SensorSample) -> dict[str, Any]:
        return self.command("sensors " + sensor_words(sample), 0.0)

    def step(self, cycles: int, sample: SensorSample, data: bytes = b"") -> dict[str, Any]:
        """One physics step: the parts show `sample`, `data` joins the bytes
        being fed at the line rate, the MCU runs exactly `cycles` (the board
        keeps consecutive steps' targets exact)."""
        self.step_begin(cycles, sample, data)
        return self.answer()

    def step_begin(self, cycles: int, sample: SensorSample, data: bytes = b"",
                   brief: bool = False) -> None:
        """step() without waiting: its answer comes from answer(). With
        `brief`, the board's `pstep`: the same step, its answer cut after the
        readback unless a block ended in it (docs/hil.md)."""
        payload = data.hex() if data else "-"
        self.send_command(f"{'pstep' if brief else 'step'} {cycles} {sensor_words(sample)} "
                          f"{payload}", emulated_s=cycles / self.config.freq_hz)

    def fault(self, part: str, mode: str) -> dict[str, Any]:
        return self.command(f"fault {part} {mode}", 0.0)

    def state(self) -> dict[str, Any]:
        return self.command("state", 0.0)

    def reset(self) -> dict[str, Any]:
        return self.command("reset", 0.0)

    def exchange(self, block: bytes, timeout_s: float = 1.0, replies: int = 1) -> tuple[bytes, dict[str, Any]]:
        """One block in, the bytes out (terminators kept) and the answer."""
        reply = self.xfer(block, self.cycles(timeout_s) + len(block) * 4000, replies)
        return bytes.fromhex(reply["out"]), reply


def sensor_words(sample: SensorSample) -> str:
    """GX GY GZ AX AY AZ TEMP as the board's commands take them (repr keeps
    every bit of the float), then BX BY BZ (tesla) when the sample has a
    magnetometer field: the board's virtual HMC5883L is on the bus only
    while the commands carry one."""
    values: tuple[float, ...] = (*sample.rates_rad_s, *sample.specific_force_m_s2,
                                 sample.temperature_c)
    if sample.magnetic_field_T is not None:
        values += tuple(sample.magnetic_field_T)
    return " ".join(repr(float(v)) for v in values)


def readback_from_reply(reply: dict[str, Any], freq_hz: int) -> ActuatorReadback:
    """What the firmware drove at the end of a step: the scheduled servo
    pulses (OCR1A, exact; docs/hil.md) and the coil duties, at the board's
    cycle."""
    acts = reply.get("acts", {})
    servo = tuple(float(v) for v in acts.get("servo_us", ()))
    coil = tuple(float(v) for v in acts.get("coil_duty", ()))
    if len(servo) != 4 or len(coil) != 2:
        raise BoardError(f"simavr board: step answer without 4 servos and 2 coils: {acts!r}")
    return ActuatorReadback(t_s=int(reply["cycle"]) / freq_hz,
                            valve_us=(servo[0], servo[1], servo[2], servo[3]),
                            coil_duty=(coil[0], coil[1]))


def exchange_from_reply(reply: dict[str, Any], freq_hz: int) -> Exchange:
    """Cycle stamps and actuator readback of one lockstep answer."""
    cycles = {k: int(reply[k]) for k in ("rx_first", "rx_last", "tx_first", "tx_last", "cycle")
              if k in reply}
    acts = reply.get("acts", {})
    actuators: dict[str, float] = {}
    for ch, us in enumerate(acts.get("servo_us", [])):
        actuators[f"servo{ch}_us"] = float(us)
    for ch, pin_us in enumerate(acts.get("servo_pin_us", [])):
        actuators[f"servo{ch}_pin_us"] = float(pin_us)
    for ch, period in enumerate(acts.get("servo_period_us", [])):
        actuators[f"servo{ch}_period_us"] = float(period)
    for name, duty in zip(("coil_x", "coil_z"), acts.get("coil_duty", [])):
        actuators[f"{name}_duty"] = float(duty)
    latency = None
    if cycles.get("tx_last") and cycles.get("rx_last"):
        latency = (cycles["tx_last"] - cycles["rx_last"]) / freq_hz
    return Exchange(latency_s=latency, cycles=cycles, actuators=actuators)


@dataclass
class SimavrLink:
    """The Link of the emulated-hardware loop (transports.base.Link; with
    plant=True also transports.base.PlantLink)."""
    config: BoardConfig = field(default_factory=BoardConfig)
    name: str = "simavr"
    plant: bool = False
    _board: LockstepBoard | None = None
    _outgoing: bytearray = field(default_factory=bytearray)
    _received: list[tuple[bytes, Exchange]] = field(default_factory=list)
    _partial: bytes = b""
    _last: Exchange = field(default_factory=Exchange)
    _clock: StepClock = field(default_factory=StepClock)
    _cycles_run: int = 0            # cycles asked for by plant steps so far
    _rx_last: int = 0               # plant mode: cycle the last fed byte became readable
    _step_target: int | None = None # plant mode: the cycle the step in flight ends at
    _mcu_cycle: int = 0             # exchange mode: where the MCU stands (the last answer's cycle)

    def open(self) -> None:
        self._board = LockstepBoard(self.config)
        self._board.start()

    def _require(self) -> LockstepBoard:
        if self._board is None:
            raise LinkError("simavr link is not open")
        return self._board

    def send(self, block: bytes) -> None:
        self._require()
        self._outgoing += block

    def receive(self, timeout_s: float) -> bytes | None:
        board = self._require()
        if not self._received and not self.plant:
            data, self._outgoing = bytes(self._outgoing), bytearray()
            max_cycles = board.cycles(timeout_s) + len(data) * 4000  # line time
            reply = board.xfer(data, max_cycles, replies=1)
            self._last = exchange_from_reply(reply, self.config.freq_hz)
            # the MCU stands still between commands: the bytes began to be
            # fed where the last answer left it (clock.emulated_latency_s)
            self._last.cycles["xfer_start"] = self._mcu_cycle
            self._mcu_cycle = int(reply.get("cycle", self._mcu_cycle))
            self._keep(bytes.fromhex(reply["out"]), self._last)
        if not self._received:
            return None
        block, self._last = self._received.pop(0)
        return block

    def plant_step(self, dt_s: float, sample: SensorSample) -> ActuatorReadback:
        """One `step` command: dt_s of emulated time (whole cycles, the
        remainder carried to the next step), with the sensors at `sample`
        and the bytes sent since the last step fed on the way."""
        self.plant_begin(dt_s, sample)
        return self.plant_end()

    def plant_begin(self, dt_s: float, sample: SensorSample) -> None:
        """plant_step's first half: the `step` command goes out and the board
        runs it while the caller computes (transports.base.SplitPlantLink)."""
        board = self._require()
        if not self.plant:
            raise LinkError(f"{self.name}: plant_step needs the link built in plant mode "
                            "(SimavrLink(plant=True), LinkOptions(plant=True))")
        if self._step_target is not None:
            raise LinkError(f"{self.name}: a plant step is already in flight (plant_end first)")
        clock = StepClock()
        clock.ns = self._clock.ns
        clock.advance(dt_s, self.name)
        target = clock.cycles(self.config.freq_hz)
        cycles = target - self._cycles_run
        if cycles <= 0:
            raise ValueError(f"{self.name}: plant step of {dt_s!r} s is shorter than one "
                             f"cycle at {self.config.freq_hz} Hz")
        board.step_begin(cycles, sample, bytes(self._outgoing), brief=True)
        self._clock, self._outgoing, self._step_target = clock, bytearray(), target

    def plant_end(self) -> ActuatorReadback:
        """plant_step's second half: the board's answer to the step in flight."""
        board = self._require()
        if self._step_target is None:
            raise LinkError(f"{self.name}: no plant step in flight (plant_begin first)")
        target, self._step_target = self._step_target, None
        reply = board.answer()
        self._cycles_run = target
        if reply.get("rx_last"):
            self._rx_last = int(reply["rx_last"])
        out = bytes.fromhex(reply["out"])
        if self.config.terminator in out:     # a block ends here: it gets this step's stamps
            self._keep(out, self._step_exchange(reply))
        else:
            self._partial += out
        return readback_from_reply(reply, self.config.freq_hz)

    def _step_exchange(self, reply: dict[str, Any]) -> Exchange:
        """Stamps of a step; the latency spans steps (a DATA fed in one step
        may be answered in a later one)."""
        exchange = exchange_from_reply(reply, self.config.freq_hz)
        tx_last = int(reply.get("tx_last") or 0)
        if tx_last and self._rx_last and tx_last >= self._rx_last:
            exchange.latency_s = (tx_last - self._rx_last) / self.config.freq_hz
        return exchange

    def _keep(self, out: bytes, exchange: Exchange) -> None:
        """Splits the bytes at the terminator; whole blocks wait for receive."""
        term = self.config.terminator
        *blocks, self._partial = (self._partial + out).split(term)
        self._received += [(b, exchange) for b in blocks if b]

    def set_sensors(self, sample: SensorSample) -> None:
        self._require().sensors(sample)

    def last_exchange(self) -> Exchange:
        return self._last

    def close(self) -> None:
        board, self._board = self._board, None
        if board is not None:
            board.close()
