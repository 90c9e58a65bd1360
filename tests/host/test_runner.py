"""The runner's loop against small fake black boxes: the time-out path
(PAUSE, resend, stop naming the link and the last good step), stray CTRLs
classified, garbage counted and not fatal, records flushed every step."""
from __future__ import annotations

import io
import math
import pathlib
import sys
import time

import pytest

from moonloop import protocol
from moonloop.reports import RunRecorder, read_states
from moonloop.runner import RunOptions, Runner, latency_summary
from moonloop.transcript import read_transcript
from moonloop.transports.base import SensorSample
from moonloop.transports.sil import SilLink

HERE = pathlib.Path(__file__).parent
FAKE = [sys.executable, str(HERE / "fake_blackbox.py"), "--lifetime", "60"]
sys.path.insert(0, str(HERE))
from moon2_documented import DOC_INIT  # noqa: E402
from moon2_documented import DOC_DATA as DOC_DATA_TEXT  # noqa: E402

DOC_DATA = protocol.parse_data(DOC_DATA_TEXT)


class ClockSim:
    """A simulator that only keeps time: N steps of dt, the documented DATA
    with T changed. Enough to exercise the runner's loop."""

    def __init__(self, steps: int, dt: float = 0.05, sensors: bool = False) -> None:
        self.init = protocol.parse_init(DOC_INIT.replace(" .05,", f" {dt},", 1))
        self.steps, self.dt = steps, dt
        self.k = 0
        self.applied: list[protocol.Ctrl] = []
        self.sensor_calls = 0

    @property
    def finished(self) -> bool:
        return self.k >= self.steps

    def data(self) -> protocol.Data:
        return protocol.Data(**{**DOC_DATA.__dict__, "T": self.k * self.dt})

    def apply(self, ctrl: protocol.Ctrl) -> None:
        self.applied.append(ctrl)

    def step(self) -> None:
        self.k += 1

    def sensors(self) -> SensorSample:
        self.sensor_calls += 1
        return SensorSample((0.1 * self.k, 0.0, 0.0), (0.0, 0.0, 9.80665), 21.5)

    def state_row(self) -> dict[str, float]:
        return {"t": self.k * self.dt, "altitude": 10.0 * self.k}

    def summary(self) -> dict:
        return {"outcome": "duration" if self.finished else "running", "events": []}


def fly(tmp_path, sim, command, **options) -> tuple:
    recorder = RunRecorder(tmp_path, {"run": "test"}, b"\x00")
    link = SilLink(command)
    # The fake box is a foreign one (no DIAG): the INIT check has its own tests.
    result = Runner(sim, link, recorder, RunOptions(**{"check_init": False, **options})).run()
    recorder.close()
    entries = list(read_transcript(tmp_path / "transcript.txt"))
    return result, entries, read_states(tmp_path / "states.csv")


def test_every_step_answered_and_recorded_in_order(tmp_path):
    sim = ClockSim(40)
    result, entries, states = fly(tmp_path, sim, FAKE)
    assert result.aborted is None
    assert result.stats.steps == 40 and result.stats.timeouts == 0
    assert len(sim.applied) == 40
    # each CTRL echoes the DATA it answers; the vector is the local vertical
    for k, ctrl in enumerate(sim.applied):
        assert float(ctrl.tt_text) == pytest.approx(k * 0.05, abs=1e-12)
        assert ctrl.Ut == pytest.approx(-DOC_DATA.eX / DOC_DATA.eH, abs=1e-12)
    # transcript: INIT, then DATA/CTRL alternating, times non-decreasing
    kinds = [(e.kind, e.wire[:4]) for e in entries if e.kind in "<>"]
    assert kinds[0] == (">", b"INIT")
    assert kinds[1:] == [(">", b"DATA"), ("<", b"CTRL")] * 40
    times = [e.t for e in entries]
    assert times == sorted(times)
    sent = [e.wire for e in entries if e.kind == ">"]
    assert sent[0] == DOC_INIT.encode() + b"\x00"      # as on the wire, terminator included
    assert sent[1] == protocol.format_data(sim.data().__class__(**{**DOC_DATA.__dict__, "T": 0.0})).encode() + b"\x00"
    # states: one row per step plus the final state
    assert len(states["t"]) == 41
    assert states["ctrl_Rt"][:40].tolist() == [1.0] * 40
    assert math.isnan(states["ctrl_Rt"][40])
    assert all(states["latency_ms"][:40] > 0)
    lat = latency_summary(result.stats.latencies_s)
    assert 0 < lat["min_ms"] <= lat["median_ms"] <= lat["p99_ms"] <= lat["max_ms"]


def test_a_black_box_that_never_answers_ends_by_the_timeout_path(tmp_path):
    sim = ClockSim(10)
    start = time.monotonic()
    result, entries, states = fly(tmp_path, sim, FAKE + ["--mode", "silent"],
                                  timeout_s=0.2, retries=2)
    elapsed = time.monotonic() - start
    assert result.aborted is not None
    assert "sil: no CTRL for DATA T=0 after 2 resends (0.2 s each)" in result.aborted
    assert "last good step 0 (T=none)" in result.aborted
    assert result.stats.timeouts == 3 and result.stats.resends == 2
    assert 0.55 < elapsed < 5.0
    notes = [e.wire.decode() for e in entries if e.kind == "!"]
    assert sum(n.startswith("PAUSE sil: no CTRL for DATA T=0 within 0.2 s") for n in notes) == 3
    assert any(n.startswith("ABORT") for n in notes)
    assert len([e for e in entries if e.kind == ">" and e.wire.startswith(b"DATA")]) == 3


def test_the_last_good_step_is_named_when_the_black_box_stops(tmp_path):
    sim = ClockSim(10)
    result, entries, states = fly(tmp_path, sim, FAKE + ["--mode", "die:4"],
                                  timeout_s=0.5, retries=1)
    assert result.stats.steps == 4
    assert "sil:" in result.aborted and "exited with code 3" in result.aborted
    assert result.last_good_t == pytest.approx(0.15)
    assert len(states["t"]) == 5               # 4 steps and the state where it stopped


def test_a_lost_answer_is_resent_and_the_run_goes_on(tmp_path):
    # A timeout far above the fake box's answer time (milliseconds), so that
    # only the dropped answer times out, however loaded the machine.
    sim = ClockSim(5)
    result, entries, _ = fly(tmp_path, sim, FAKE + ["--mode", "drop:1"],
                             timeout_s=1.0, retries=3)
    assert result.aborted is None and result.stats.steps == 5
    assert result.stats.timeouts == 1 and result.stats.resends == 1
    assert result.stats.data_sent == 6


def test_garbage_is_counted_not_fatal(tmp_path):
    sim = ClockSim(10)
    result, entries, _ = fly(tmp_path, sim, FAKE + ["--mode", "garbage"])
    s = result.stats
    assert result.aborted is None and s.steps == 10
    assert s.malformed == 10 and s.foreign == 10
    assert s.malformed_reasons == {"CTRL field Nt": 10}
    notes = [e.wire.decode() for e in entries if e.kind == "!"]
    assert sum("discarded foreign CTRL Tt=987654.5" in n for n in notes) == 10


def test_a_flood_of_foreign_ctrls_is_counted_not_written(tmp_path):
    from moonloop.runner import STRAY_LOG_LIMIT
    result, entries, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "flood:2000"])
    s = result.stats
    assert result.aborted is None and s.steps == 3 and s.foreign == 6000
    written = [e for e in entries if e.kind == "<" and b"987654.5" in e.wire]
    assert len(written) == 3 * STRAY_LOG_LIMIT
    assert s.unlogged == 6000 - 3 * STRAY_LOG_LIMIT
    notes = [e.wire.decode() for e in entries if e.kind == "!"]
    assert sum("stray blocks counted, not written" in n for n in notes) == 3


def test_the_abort_says_ctrls_came_with_the_wrong_time_stamp(tmp_path):
    result, _, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "stamp"],
                       timeout_s=1.0, retries=1)  # each wrong answer well inside its wait
    assert result.stats.steps == 0 and result.stats.foreign == 2
    assert "no CTRL for DATA T=0" in result.aborted
    assert "but 1 CTRL with other time stamps came (1 foreign)" in result.aborted


def test_an_init_the_box_accepted_is_confirmed_by_diag(tmp_path):
    result, entries, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "diag"], check_init=True)
    assert result.aborted is None and result.stats.init_confirmed is True
    assert result.stats.init_resends == 0 and result.stats.steps == 3


def test_a_lost_init_is_detected_and_resent(tmp_path):
    # As a bootloader after a reset: the first INIT never reaches the firmware.
    result, entries, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "eatinit"],
                             check_init=True, timeout_s=0.3)
    assert result.aborted is None and result.stats.init_confirmed is True
    assert result.stats.init_resends == 1
    inits = [e for e in entries if e.kind == ">" and e.wire.startswith(b"INIT,")]
    assert len(inits) == 2


def test_a_box_that_never_takes_init_stops_the_run(tmp_path):
    result, _, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "noinit"],
                       check_init=True, timeout_s=0.3, retries=2)
    assert result.stats.steps == 0 and result.stats.init_confirmed is False
    assert "did not accept INIT after 2 resends" in result.aborted


def test_a_foreign_box_is_warned_about_not_stopped(tmp_path):
    result, entries, _ = fly(tmp_path, ClockSim(3), FAKE, check_init=True, timeout_s=0.2)
    assert result.aborted is None and result.stats.steps == 3
    assert result.stats.init_confirmed is None
    notes = [e.wire.decode() for e in entries if e.kind == "!"]
    assert any("cannot confirm that it accepted INIT" in n for n in notes)


def test_a_box_that_lost_init_during_the_run_is_not_completed(tmp_path):
    # It accepted INIT, then (a reset) holds none at the end: DIAG inits = 0.
    result, _, _ = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "noinit"], diag=True)
    assert result.stats.steps == 3
    assert "no longer holds the mission's INIT" in result.aborted


def test_stray_answers_are_late_or_duplicate(tmp_path):
    # 'late' mode answers every DATA twice, the second time after the next
    # DATA: more answers than requests for that time stamp -> duplicate
    result, _, _ = fly(tmp_path, ClockSim(6), FAKE + ["--mode", "late"])
    assert result.stats.duplicate == 5 and result.stats.late == 0
    assert result.stats.steps == 6


def test_an_answer_after_the_timeout_is_late(tmp_path):
    # The first DATA is answered after 1.2 s: the runner resends at 0.45 s;
    # the slow answer is accepted (same T), the answer to the resend then
    # arrives during the next step: it answers a DATA that was sent -> late.
    # (Wide margins: a loaded machine must not turn a prompt answer late.)
    result, _, _ = fly(tmp_path, ClockSim(4), FAKE + ["--mode", "slow:1200"],
                       timeout_s=0.45, retries=5)
    s = result.stats
    assert result.aborted is None and s.steps == 4
    assert s.resends >= 1
    assert s.late == s.resends and s.duplicate == 0 and s.foreign == 0


def test_a_non_unit_vector_is_counted(tmp_path):
    result, _, states = fly(tmp_path, ClockSim(3), FAKE + ["--mode", "zero"])
    assert result.stats.not_unit == 3
    assert all(states["unit_error"][:3] == 1.0)


def test_realtime_paces_steps_to_the_wall_clock(tmp_path):
    start = time.monotonic()
    result, _, _ = fly(tmp_path, ClockSim(11, dt=0.03), FAKE, realtime=True)
    assert result.stats.steps == 11
    assert time.monotonic() - start >= 0.3          # 10 intervals of 30 ms


def test_sensor_samples_are_logged_for_links_with_sensors(tmp_path):
    sim = ClockSim(3)
    recorder = RunRecorder(tmp_path, {}, b"\x00")

    class SensingLink:
        """A link with virtual sensors (like simavr's) around the fake."""
        uses_sensors = True

        def __init__(self) -> None:
            self.inner = SilLink(FAKE)
            self.name = "sensing"
            self.got: list[SensorSample] = []

        def set_sensors(self, sample: SensorSample) -> None:
            self.got.append(sample)

        def __getattr__(self, name):
            return getattr(self.inner, name)
    link = SensingLink()
    Runner(sim, link, recorder, RunOptions(check_init=False)).run()
    recorder.close()
    entries = list(read_transcript(tmp_path / "transcript.txt"))
    logged = [e.sensors for e in entries if e.kind == "s"]
    assert logged == link.got and len(logged) == 3
    # the sample precedes the DATA it belongs to
    kinds = [e.kind for e in entries if e.kind in "s>"]
    assert kinds == [">", "s", ">", "s", ">", "s", ">"]


def test_transcript_escapes_round_trip():
    from moonloop.transcript import escape, unescape
    wire = bytes(range(256)) + b"\\0\\n"
    assert unescape(escape(wire)) == wire
    assert escape(b"CTRL,0,2\x00") == "CTRL,0,2\\0"


def test_a_state_that_cannot_be_sent_stops_the_run_with_a_message(tmp_path):
    class BrokenSim(ClockSim):
        def data(self) -> protocol.Data:
            d = super().data()
            return protocol.Data(**{**d.__dict__, "eG": math.inf}) if self.k == 3 else d
    result, entries, states = fly(tmp_path, BrokenSim(10), FAKE)
    assert result.stats.steps == 3
    assert "step 3 (T=.1)" in result.aborted and "DATA field eG" in result.aborted
    assert len(states["t"]) == 4
