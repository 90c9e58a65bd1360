"""The plant path of the links (docs/physical-loop.md, "The plant contract"):
SIL against a fake box that speaks TICK/ACT (tests/host/fake_plant_box.py,
written from the contract, not from the link), the network wrapper passing
steps through, the capability flag, and the application spellings."""
from __future__ import annotations

import pathlib
import sys
import time

import pytest

from moonloop.signals import ActuatorReadback, SensorSample
from moonloop.transports import (LinkOptions, LinkSpecError, NetemConfig, make_link,
                                 parse_link_spec, supports_plant)
from moonloop.transports.base import supports_split_plant
from moonloop.transports.base import LinkError, PlantLink, StepClock
from moonloop.transports.sil import LAUNCHER_BLACKBOX, SATELLITE_BLACKBOX, SilLink, tick_line
from moonloop.transports.simavr import LAUNCHER_ELF, SATELLITE_ELF, SimavrLink, sensor_words

HERE = pathlib.Path(__file__).parent
FAKE_PLANT = [sys.executable, str(HERE / "fake_plant_box.py")]
SAMPLE = SensorSample(rates_rad_s=(0.25, -1.5, 3.0),
                      specific_force_m_s2=(2.0, -4.5, 9.80665), temperature_c=21.5)


def plant_link(tmp_path: pathlib.Path, mode: str = "normal") -> SilLink:
    link = SilLink(FAKE_PLANT + ["--log", str(tmp_path / "ticks.log"), "--mode", mode],
                   name="sil-fake", plant=True, plant_timeout_s=2.0)
    link.open()
    return link


def logged_ticks(tmp_path: pathlib.Path) -> list[list[str]]:
    return [l.split(",") for l in (tmp_path / "ticks.log").read_text().splitlines()]


def test_tick_times_accumulate_exactly(tmp_path):
    """12,000 steps of 5 ms end at 60 s to the microsecond; 3,000 steps of
    1/3 ms end at 1 s within the nanosecond rounding of one step (a float
    sum of dt would drift by many ulps)."""
    link = plant_link(tmp_path)
    try:
        for _ in range(2000):
            link.plant_step(0.005, SAMPLE)
    finally:
        link.close()
    times = [int(f[1]) for f in logged_ticks(tmp_path)]
    assert times == [5000 * (k + 1) for k in range(2000)]
    clock = StepClock()
    for _ in range(12_000):
        clock.advance(0.005, "test")
    assert clock.us == 60_000_000 and clock.cycles(16_000_000) == 960_000_000
    third = StepClock()
    for _ in range(3000):
        third.advance(1e-3 / 3, "test")
    assert abs(third.ns - 1_000_000_000) <= 3000 * 1   # 333,333 ns a step


def test_tick_carries_the_sample_and_act_is_parsed(tmp_path):
    link = plant_link(tmp_path)
    try:
        readback = link.plant_step(0.0025, SAMPLE)
    finally:
        link.close()
    (tick,) = logged_ticks(tmp_path)
    assert tick[:2] == ["TICK", "2500"]
    assert [float(v) for v in tick[2:]] == [0.25, -1.5, 3.0, 2.0, -4.5, 9.80665, 21.5]
    # The fake box's rule: 1000 + 100 x (gx, gy, gz, ax); (ay, az) / 10 clamped.
    assert readback == ActuatorReadback(t_s=0.0025, valve_us=(1025.0, 850.0, 1300.0, 1200.0),
                                        coil_duty=(-0.45, 0.980665))


def test_a_data_sent_is_answered_during_the_next_step(tmp_path):
    link = plant_link(tmp_path)
    try:
        link.send(b"DATA, 1.5, 2, 3\x00")
        start = time.perf_counter()
        assert link.receive(5.0) is None           # the box's clock has not moved,
        assert time.perf_counter() - start < 1.0   # and receive does not wait for it
        link.plant_step(0.005, SAMPLE)
        assert link.receive(0.0) == b"CTRL,1.5,ok"  # written before the ACT
    finally:
        link.close()


def test_a_dying_box_gives_a_link_error_with_its_reason(tmp_path):
    link = plant_link(tmp_path, "die:3")
    try:
        link.plant_step(0.005, SAMPLE)
        link.plant_step(0.005, SAMPLE)
        with pytest.raises(LinkError) as err:
            link.plant_step(0.005, SAMPLE)
    finally:
        link.close()
    text = str(err.value)
    assert "sil-fake" in text and "exited with code 3" in text
    assert "valve driver fault" in text


@pytest.mark.parametrize("mode, words", [
    ("garbage:2", ["TICK,10000", "ACT,what?", "expected ACT,10000"]),
    ("stale:2", ["TICK,10000", "ACT,5000", "expected ACT,10000"]),
    ("silent:2", ["did not answer TICK,10000", "within 2 s"]),
])
def test_a_box_answering_garbage_or_nothing_is_named(tmp_path, mode, words):
    link = plant_link(tmp_path, mode)
    try:
        link.plant_step(0.005, SAMPLE)
        with pytest.raises(LinkError) as err:
            link.plant_step(0.005, SAMPLE)
    finally:
        link.close()
    assert "sil-fake" in str(err.value)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("dt", [0.0, -0.005, float("nan"), float("inf"), 1e-12])
def test_nonsense_steps_are_refused(tmp_path, dt):
    link = plant_link(tmp_path)
    try:
        with pytest.raises(ValueError, match="plant step"):
            link.plant_step(dt, SAMPLE)
    finally:
        link.close()


def test_a_step_started_apart_is_the_same_step(tmp_path):
    """plant_begin then plant_end (the runner computes in between) is
    plant_step; a second begin before the end, or an end without a begin,
    is refused by name and leaves the link usable."""
    link = plant_link(tmp_path)
    try:
        assert supports_split_plant(link)
        link.plant_begin(0.005, SAMPLE)
        with pytest.raises(LinkError, match="already in flight"):
            link.plant_begin(0.005, SAMPLE)
        split = link.plant_end()
        with pytest.raises(LinkError, match="no plant step in flight"):
            link.plant_end()
        whole = link.plant_step(0.005, SAMPLE)
    finally:
        link.close()
    assert [f[1] for f in logged_ticks(tmp_path)] == ["5000", "10000"]
    assert split.t_s == 0.005 and whole.t_s == 0.01
    assert split.valve_us == whole.valve_us == (1025.0, 850.0, 1300.0, 1200.0)


def test_plant_step_outside_plant_mode_is_a_clear_error():
    link = SilLink([sys.executable, str(HERE / "fake_blackbox.py")], name="sil")
    link.open()
    try:
        assert not supports_plant(link)
        with pytest.raises(LinkError, match="plant mode"):
            link.plant_step(0.005, SAMPLE)
    finally:
        link.close()


def test_netem_passes_plant_steps_through(tmp_path):
    net = NetemConfig(delay_s=0.002, seed=1)
    link = make_link("sil", LinkOptions(blackbox=FAKE_PLANT + ["--log", str(tmp_path / "ticks.log")],
                                        plant=True, net=net))
    link.open()
    try:
        assert supports_plant(link)
        link.send(b"DATA, 7, 1\x00")
        readback = link.plant_step(0.004, SAMPLE)   # the block is still on the network
        assert readback.t_s == 0.004
        assert link.receive(0.0) is None
        assert link.receive(0.05) is None           # delivered now, the box has not run
        link.plant_step(0.004, SAMPLE)
        assert link.receive(1.0) == b"CTRL,7,ok"
    finally:
        link.close()
    assert [f[1] for f in logged_ticks(tmp_path)] == ["4000", "8000"]


def test_the_capability_per_link_kind():
    assert supports_plant(make_link("sil", LinkOptions(plant=True)))
    assert supports_plant(make_link("simavr", LinkOptions(plant=True)))
    assert isinstance(make_link("simavr", LinkOptions(plant=True)), PlantLink)
    for spec in ("sil", "simavr", "serial:/dev/null", "tcp:127.0.0.1:9"):
        assert not supports_plant(make_link(spec, LinkOptions()))
    for spec in ("serial:/dev/null", "tcp:127.0.0.1:9", "tcp-listen:0"):
        assert not supports_plant(make_link(spec, LinkOptions(plant=True)))


def test_application_spellings_pick_the_binaries():
    assert parse_link_spec("sil:launcher").app == "launcher"
    assert parse_link_spec("simavr:guidance").app == "guidance"
    assert parse_link_spec("sil").app == ""
    sil = make_link("sil:launcher")
    assert isinstance(sil, SilLink) and sil.command == [str(LAUNCHER_BLACKBOX)]
    assert make_link("sil", LinkOptions(app="launcher")).command == [str(LAUNCHER_BLACKBOX)]
    simavr = make_link("simavr:launcher")
    assert isinstance(simavr, SimavrLink) and simavr.config.elf == LAUNCHER_ELF
    explicit = make_link("simavr:launcher", LinkOptions(simavr={"elf": "x.elf"}))
    assert explicit.config.elf == "x.elf"           # an explicit image wins
    sat = make_link("sil:satellite")
    assert isinstance(sat, SilLink) and sat.command == [str(SATELLITE_BLACKBOX)]
    assert make_link("simavr:satellite").config.elf == SATELLITE_ELF


@pytest.mark.parametrize("spec, options, words", [
    ("sil:rover", LinkOptions(), ["'rover'", "sil:guidance or sil:launcher or sil:satellite"]),
    ("simavr:", LinkOptions(), ["''", "simavr:launcher"]),
    ("sil:launcher", LinkOptions(app="guidance"), ["launcher", "guidance"]),
    ("sil", LinkOptions(app="rover"), ["'rover'", "guidance, launcher"]),
])
def test_bad_application_spellings_say_what_is_expected(spec, options, words):
    with pytest.raises(LinkSpecError) as err:
        make_link(spec, options)
    for w in words:
        assert w in str(err.value)


# ---- the magnetometer field on the links (the satellite, issue 9) -----------
def test_tick_line_carries_the_field_only_when_there_is_one():
    """TICK,t_us,gx,gy,gz,ax,ay,az,temp_c[,bx,by,bz] (docs/physical-loop.md):
    nine significant digits hold a float32 exactly."""
    plain = SensorSample((0.1, 0.2, 0.3), (1.0, 2.0, 3.0), 20.0)
    assert tick_line(5, plain) == b"TICK,5,0.1,0.2,0.3,1,2,3,20\n"
    with_field = SensorSample((0.1, 0.2, 0.3), (1.0, 2.0, 3.0), 20.0, (2e-5, -3.5e-5, 1.25e-6))
    assert tick_line(5, with_field) == b"TICK,5,0.1,0.2,0.3,1,2,3,20,2e-05,-3.5e-05,1.25e-06\n"


def test_simavr_sensor_words_carry_the_field_only_when_there_is_one():
    plain = SensorSample((0.1, 0.0, 0.0), (0.0, 0.0, 9.5), 21.0)
    assert sensor_words(plain).split() == ["0.1", "0.0", "0.0", "0.0", "0.0", "9.5", "21.0"]
    with_field = SensorSample((0.1, 0.0, 0.0), (0.0, 0.0, 9.5), 21.0, (2e-5, 0.0, -1e-6))
    assert sensor_words(with_field).split()[7:] == ["2e-05", "0.0", "-1e-06"]
