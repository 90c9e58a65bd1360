"""The one interface every link implements."""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Protocol, runtime_checkable

from ..signals import ActuatorReadback, SensorSample

__all__ = ["ActuatorReadback", "Exchange", "Link", "LinkError", "PlantLink",
           "SensorSample", "StepClock", "supports_plant"]


class LinkError(RuntimeError):
    """A link failed for good (process died, port vanished); the message
    names the link."""


@dataclass
class Exchange:
    """What a link measured about the last reply (where it can tell)."""
    latency_s: float | None = None           # wall clock or emulated
    cycles: dict[str, int] = field(default_factory=dict)      # simavr stamps
    actuators: dict[str, float] = field(default_factory=dict)  # simavr readback


class Link(Protocol):
    name: str                      # e.g. "sil", "simavr", "serial:/dev/ttyUSB0@115200"
    # True when this link, as built, takes plant_step (PlantLink): the host
    # feeds the box's sensors and reads its actuators once per physics step.
    # False on real boards (serial, tcp): their sensors and valves are their
    # own, so the simulated truth can only be logged.
    plant: bool

    def open(self) -> None: ...

    def send(self, block: bytes) -> None:
        """Send one whole block, terminator included."""

    def receive(self, timeout_s: float) -> bytes | None:
        """The next complete block received (terminator stripped), or None
        when none came within timeout_s."""

    def set_sensors(self, sample: SensorSample) -> None:
        """Sensor values for the coming exchange; links with no virtual
        sensors ignore them."""

    def last_exchange(self) -> Exchange: ...

    def close(self) -> None: ...


@runtime_checkable
class PlantLink(Protocol):
    """A link whose box runs on the host's physics clock (docs/physical-loop.md,
    "The plant contract")."""
    plant: bool

    def plant_step(self, dt_s: float, sample: SensorSample) -> ActuatorReadback:
        """The sensors show `sample` for the next dt_s of the box's own time;
        the box runs through it (timers, inner loop, bytes queued by send);
        returns what its outputs show at the end. Blocks the box sent on the
        way are kept for receive()."""


def supports_plant(link: object) -> bool:
    """Whether the runner may call link.plant_step (the link says so)."""
    return bool(getattr(link, "plant", False)) and callable(getattr(link, "plant_step", None))


class SplitPlantLink(PlantLink, Protocol):
    """A plant link whose step can be started and finished apart:
    plant_begin(dt_s, sample) hands the step to the box and returns at once,
    plant_end() waits for it and returns what plant_step would have. The
    host may compute meanwhile (its physics step, while the box runs its
    own: runner.Runner's plant loop). plant_step is begin then end."""

    def plant_begin(self, dt_s: float, sample: SensorSample) -> None:
        """Starts the step; at most one step is in flight."""

    def plant_end(self) -> ActuatorReadback:
        """The readback of the step in flight."""


def supports_split_plant(link: object) -> bool:
    """Whether the runner may overlap its physics with the box's step."""
    return (supports_plant(link) and callable(getattr(link, "plant_begin", None))
            and callable(getattr(link, "plant_end", None)))


NS_PER_S = 1_000_000_000


class StepClock:
    """The box's time as the sum of physics steps, kept in integer
    nanoseconds so that 12,000 steps of 5 ms end at exactly 60 s (a float sum
    would drift); each step is rounded to the nanosecond once."""

    def __init__(self) -> None:
        self.ns = 0

    def advance(self, dt_s: float, link_name: str) -> int:
        """Adds one step; returns the new total in nanoseconds."""
        dt_ns = round(dt_s * NS_PER_S) if math.isfinite(dt_s) else 0
        if dt_ns <= 0:
            raise ValueError(f"{link_name}: plant step of {dt_s!r} s: expected a "
                             "positive step of at least 1 ns")
        self.ns += dt_ns
        return self.ns

    def cycles(self, freq_hz: int) -> int:
        """Whole clock cycles elapsed at freq_hz (the remainder carries)."""
        return self.ns * freq_hz // NS_PER_S

    @property
    def us(self) -> int:
        """Whole microseconds elapsed."""
        return self.ns // 1000
