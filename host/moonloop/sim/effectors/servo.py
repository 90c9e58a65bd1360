"""The valve servos: the pulse width read back from the board sets the
commanded opening linearly (1000 us closed, 2000 us fully open, clamped);
the hose delays it by a dead time; the valve follows the delayed command
at no more than its rate limit (a hobby servo's slew)."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

CLOSED_US = 1000.0
OPEN_US = 2000.0


def opening_of_pulse(pulse_us: float) -> float:
    """The commanded opening 0..1 of a servo pulse width."""
    if not pulse_us == pulse_us:          # NaN: no pulse seen, closed
        return 0.0
    x = (pulse_us - CLOSED_US) / (OPEN_US - CLOSED_US)
    return 0.0 if x < 0.0 else 1.0 if x > 1.0 else x


def rate_limited(current: float, target: float, max_rate: float, dt: float) -> float:
    """`current` moved towards `target` by at most max_rate x dt."""
    step = max_rate * max(0.0, dt)
    if target > current + step:
        return current + step
    if target < current - step:
        return current - step
    return target


@dataclass(frozen=True)
class ServoSpec:
    dead_time_s: float = 0.02       # pulse change to valve motion (the hose)
    rate_per_s: float = 8.0         # full stroke in 1/rate s


@dataclass
class Servo:
    """One valve's servo: commands time-stamped into a delay line, the
    opening rate-limited towards the delayed command."""
    spec: ServoSpec
    opening: float = 0.0
    _pending: deque = field(default_factory=deque)   # (t, command), oldest first
    _delayed: float = 0.0
    _last: float | None = None                       # the last command given
    _max_pending: int = 4096                         # bounded: a dead time is short

    def command(self, t: float, pulse_us: float) -> None:
        """The board drives this pulse width from time t on. A repeat of the
        last command changes nothing, whether or not it has reached the
        valve yet (so a command given after advance() over a step shorter
        than the dead time has the same effect as one given before it)."""
        c = opening_of_pulse(pulse_us)
        if c == self._last:
            return
        self._last = c
        if len(self._pending) >= self._max_pending:
            self._pending.popleft()
        self._pending.append((t, c))

    def lags(self, dt: float) -> bool:
        """Whether a command given now cannot move the valve within the next
        dt (the dead time is longer)."""
        return self.spec.dead_time_s > dt + 1e-9

    def advance(self, t0: float, dt: float) -> float:
        """Move from t0 to t0 + dt; returns the opening at t0 + dt. A command
        issued at t reaches the valve at t + dead time."""
        if not self._pending and self.opening == self._delayed:
            return self.opening             # at rest on the last command
        t1 = t0 + dt
        t = t0
        for _ in range(len(self._pending) + 1):
            due = self._pending[0][0] + self.spec.dead_time_s if self._pending else None
            if due is None or due > t1 + 1e-12:
                break
            if due > t:
                self.opening = rate_limited(self.opening, self._delayed, self.spec.rate_per_s, due - t)
                t = due
            self._delayed = self._pending.popleft()[1]
        self.opening = rate_limited(self.opening, self._delayed, self.spec.rate_per_s, max(0.0, t1 - t))
        return self.opening
