"""Network-on-the-loop: any link behind a reproducible delay, jitter and
block loss (--net-delay MS --net-jitter MS --net-loss P --net-seed N).

Each block, in each direction, is lost with probability `loss`, or delivered
after delay + U(-jitter, +jitter) (never negative). Delivery keeps the order
of sending, as the stream links underneath (TCP, serial) do. The delays are
real wall-clock time, so a real board sees them; the same seed gives the same
draws in the same order of blocks.

On a plant link (sil or simavr in plant mode) plant_step goes straight to
the link underneath: the sensors and valves are wired to the box, not behind
the network; only the protocol blocks are delayed or lost. Blocks due by a
step are handed to the box before it, and receive never waits on the box
underneath (its time moves only in plant_step), just on the delays.

Virtual mode (set_virtual(True), what the runner's deadline clock asks for
on a sil or simavr link, docs/host.md "Clocks"): the delays are simulated
time, never slept. Off a plant link, every block goes through at once and the
runner reads the draw of the last block sent (sent_delay, None when lost) and
of the last block received (received_delay) to place the CTRL in simulated
time. On a plant link, the delays run on the box's clock (the sum of the
plant steps): a block sent is handed to the box at the first step that
starts at or after its due time, and one the box sent is received from the
step end at or after its own.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import random
import time

from .base import (ActuatorReadback, Exchange, Link, LinkError, NS_PER_S, SensorSample,
                   StepClock, supports_plant)


@dataclass(frozen=True)
class NetemConfig:
    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.delay_s < 0 or self.jitter_s < 0:
            raise ValueError("network delay and jitter must be >= 0 ms")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"network loss {self.loss:g}: expected a "
                             "probability in [0, 1)")

    @property
    def active(self) -> bool:
        return self.delay_s > 0 or self.jitter_s > 0 or self.loss > 0

    def describe(self) -> str:
        return (f"delay {self.delay_s * 1e3:g} ms, jitter "
                f"{self.jitter_s * 1e3:g} ms, loss {self.loss:g}, "
                f"seed {self.seed}")


@dataclass
class NetemCounters:
    lost_up: int = 0      # blocks to the black box dropped by the network
    lost_down: int = 0    # blocks from the black box dropped by the network


class NetemLink:
    """Wraps a Link (already constructed, opened with this wrapper)."""

    def __init__(self, inner: Link, config: NetemConfig) -> None:
        self.inner = inner
        self.config = config
        self.name = f"{inner.name} over net ({config.describe()})"
        self.counters = NetemCounters()
        self._rng = random.Random(config.seed)
        self._up: deque[tuple[float, bytes, float]] = deque()
        self._down: deque[tuple[float, bytes, float, Exchange]] = deque()
        self._last_up_due = 0.0
        self._last_down_due = 0.0
        self._last_up_delay = 0.0
        self._exchange = Exchange()
        self.virtual = False
        self.sent_delay: float | None = None     # virtual: the last block sent (None: lost)
        self.received_delay = 0.0                # virtual: the last block received
        self._vclock = StepClock()               # virtual, plant: the box's time

    def set_virtual(self, on: bool = True) -> None:
        """Delays in simulated time (see the module docstring)."""
        self.virtual = on

    def _now(self) -> float:
        if self.virtual:
            return self._vclock.ns / NS_PER_S
        return time.perf_counter()

    def _lost(self) -> bool:
        return self.config.loss > 0 and self._rng.random() < self.config.loss

    def _delay(self) -> float:
        c = self.config
        jitter = self._rng.uniform(-c.jitter_s, c.jitter_s) if c.jitter_s else 0.0
        return max(0.0, c.delay_s + jitter)

    def open(self) -> None:
        self.inner.open()

    @property
    def plant(self) -> bool:
        return supports_plant(self.inner)

    def plant_step(self, dt_s: float, sample: SensorSample) -> ActuatorReadback:
        self._deliver_up(self._now())
        readback = self.inner.plant_step(dt_s, sample)  # type: ignore[attr-defined]
        if self.virtual:
            self._vclock.advance(dt_s, self.name)
            self._pull_kept()
        return readback

    def set_sensors(self, sample: SensorSample) -> None:
        self.inner.set_sensors(sample)

    def send(self, block: bytes) -> None:
        if self._lost():
            self.counters.lost_up += 1
            self.sent_delay = None
            return
        delay = self._delay()
        self.sent_delay = delay
        if self.virtual and not self.plant:
            self.inner.send(block)
            return
        due = max(self._now() + delay, self._last_up_due)
        self._last_up_due = due
        self._up.append((due, block, delay))
        self._deliver_up(self._now())

    def _deliver_up(self, now: float) -> None:
        while self._up and self._up[0][0] <= now:
            _, block, delay = self._up.popleft()
            self._last_up_delay = delay
            self.inner.send(block)

    def receive(self, timeout_s: float) -> bytes | None:
        if self.virtual:
            return self._receive_virtual(timeout_s)
        deadline = time.perf_counter() + max(0.0, timeout_s)
        while True:
            now = time.perf_counter()
            self._deliver_up(now)
            if self.plant:
                self._pull_kept()
            if self._down and self._down[0][0] <= now:
                _, block, down_delay, inner = self._down.popleft()
                latency = None
                if inner.latency_s is not None:
                    latency = inner.latency_s + down_delay + self._last_up_delay
                self._exchange = Exchange(latency, inner.cycles, inner.actuators)
                return block
            if now >= deadline:
                return None
            wake = deadline
            if self._up:
                wake = min(wake, self._up[0][0])
            if self._down:
                wake = min(wake, self._down[0][0])
            if self.plant:
                # Nothing new can come from a plant box between steps.
                time.sleep(max(0.0, wake - now))
                continue
            self._queue_down(self.inner.receive(max(0.0, wake - now)))

    def _receive_virtual(self, timeout_s: float) -> bytes | None:
        """Virtual mode: on a plant link, a block due on the box's clock;
        elsewhere the next block of the link underneath, waited for only
        when the last block sent went through (a lost DATA gets no answer,
        and after a lost answer only what is already there is read)."""
        if self.plant:
            self._pull_kept()
            if self._down and self._down[0][0] <= self._now():
                _, block, delay, inner = self._down.popleft()
                self.received_delay = delay
                self._exchange = inner
                return block
            return None
        wait = timeout_s if self.sent_delay is not None else 0.0
        while True:
            block = self.inner.receive(max(0.0, wait))
            if block is None:
                return None
            if self._lost():
                self.counters.lost_down += 1
                wait = 0.0
                continue
            self.received_delay = self._delay()
            self._exchange = self.inner.last_exchange()
            return block

    def _pull_kept(self) -> None:
        """A plant link's blocks from its last steps, onto the network."""
        while (block := self.inner.receive(0.0)) is not None:
            self._queue_down(block)

    def _queue_down(self, block: bytes | None) -> None:
        if block is None:
            return
        if self._lost():
            self.counters.lost_down += 1
            return
        delay = self._delay()
        due = max(self._now() + delay, self._last_down_due)
        self._last_down_due = due
        self._down.append((due, block, delay, self.inner.last_exchange()))

    def last_exchange(self) -> Exchange:
        return self._exchange

    def close(self) -> None:
        self.inner.close()

    def __getattr__(self, name: str):
        # counters of the link underneath (splitter counts) stay reachable
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


__all__ = ["NetemConfig", "NetemCounters", "NetemLink", "LinkError"]
