"""The in-process campaign's flight loop (sim/flight.c, pm_flight_fly) with
the firmware's law called on DATA's fields (inproc_law_step), against the
same flight over the text protocol.

The truths: the pipe-driven native black box (`--link sil`: the same law
behind its own parser, process and pipes) for whole flights, one by one and
as campaign rows for the same seed; the firmware's own number parser on the
text the host writes (protocol.format_number) for what the law is given."""
from __future__ import annotations

import math
import pathlib
import struct
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from moonloop import protocol
from moonloop.campaign.runs import WALL_COLUMNS, CampaignSpec, fly_run
from moonloop.flight import MemoryRecorder
from moonloop.mission import load_mission
from moonloop.models import pointmass
from moonloop.runner import Runner, RunOptions
from moonloop.simulator import Simulator
from moonloop.transports import LinkOptions, make_link
from moonloop.transports.inprocess import InProcessLink

REPO = pathlib.Path(__file__).resolve().parents[2]
DEFAULT = REPO / "missions" / "wikilauncher.toml"


@pytest.fixture(scope="module", autouse=True)
def libraries() -> None:
    subprocess.run(["make", "-s", "--no-print-directory", "native", "inprocess"],
                   cwd=REPO, check=True, timeout=600)


@pytest.fixture(scope="module")
def box():
    link = InProcessLink()
    link.open()
    yield link
    link.close()


def _f32(x: float) -> bytes:
    return struct.pack("<f", x)


# Every size a DATA field takes (metres, kilograms, metres per second, the
# tiny and huge values the text path writes in exponent form).
FIELDS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.floats(min_value=-1e7, max_value=1e7, allow_nan=False),
    st.floats(min_value=-1e-3, max_value=1e-3, allow_nan=False),
    st.floats(min_value=6.3e6, max_value=7.2e6))


@settings(max_examples=3000, deadline=None)
@given(FIELDS)
def test_the_law_is_given_what_the_text_would_give_it(box, x):
    """The field's text (15 significant digits) through the firmware's
    parser: the same float32 as protocol.format_number's text gives it."""
    want = box.parse_number(protocol.format_number(x))
    ffi = box._ffi
    text = ffi.new("char[64]")
    assert box._lib.inproc_field_format(x, text, 64)
    mine = ffi.string(text).decode("ascii")
    assert mine == ("0" if x == 0 else "%.15g" % x)
    got = box.parse_number(mine)
    assert want is not None and got is not None
    assert _f32(got) == _f32(want)


def test_non_numbers_are_refused_and_flown_by_the_text(box):
    ffi = box._ffi
    ctrl = ffi.new("double[6]")
    data = ffi.new("double[21]", [1.0] * 21)
    data[1] = math.nan                              # M, a field the law reads
    assert not box._lib.inproc_law_step(data, ctrl)
    data[1] = math.inf
    assert not box._lib.inproc_law_step(data, ctrl)


def _run(mission, spec: str, records: bool):
    sim = Simulator(mission)
    flown = []
    fly = sim.fly_law

    def spy(law, n):
        run = fly(law, n)
        flown.append(run.flown)
        return run
    sim.fly_law = spy                                # type: ignore[method-assign]
    result = Runner(sim, make_link(spec, LinkOptions()), MemoryRecorder(False),
                    RunOptions(timeout_s=mission.timeout_s, retries=mission.retries,
                               diag=True, step_records=records)).run()
    assert result.aborted is None, result.aborted
    return result, sum(flown)


def _flight(summary: dict) -> dict:
    return {k: summary[k] for k in ("outcome", "steps", "apogee_m", "events", "orbit", "final",
                                    "max_altitude_m", "max_speed_m_s", "max_q_pa", "counts")}


def test_the_loop_flies_the_ascent_the_pipes_fly():
    """The whole default ascent: nearly every step in the compiled loop,
    and the flight (every event, the orbit, the maxima) and the box's own
    counts the same as the native box's over pipes, to the bit."""
    mission = load_mission(DEFAULT)
    loop, in_loop = _run(mission, "inprocess", records=False)
    pipes, in_pipes = _run(mission, "sil", records=False)
    assert in_pipes == 0                             # sil has no law entry: the text
    assert loop.summary["outcome"] == "orbit" and loop.stats.steps > 7000
    assert in_loop >= 0.99 * loop.stats.steps        # the events' steps come back here
    assert _flight(loop.summary) == _flight(pipes.summary)
    assert loop.stats.steps == pipes.stats.steps == loop.stats.data_sent == pipes.stats.data_sent
    assert loop.stats.not_unit == pipes.stats.not_unit
    for key in ("blocks_ok", "held_commands", "inits"):
        assert loop.diag[key] == pipes.diag[key]


def test_campaign_runs_in_process_are_the_sil_runs_of_the_same_seed(monkeypatch):
    """fly_run over the default link (in process: the compiled loop flies
    nearly every step) and over sil: the same rows, dispersions applied."""
    mission = load_mission(DEFAULT)
    flown = []
    fly = Simulator.fly_law

    def spy(self, law, n):
        run = fly(self, law, n)
        flown.append(run.flown)
        return run
    monkeypatch.setattr(Simulator, "fly_law", spy)
    for index in range(3):
        flown.clear()
        rows = [fly_run(index, CampaignSpec(mission, runs=3, seed=1, link=link))
                for link in ("inprocess", "sil")]
        for row in rows:
            assert row["error"] == "", row["traceback"]
        assert sum(flown) >= 0.99 * rows[0]["steps"]
        here, pipes = ({k: v for k, v in r.items() if k not in WALL_COLUMNS + ("link",)}
                       for r in rows)
        assert here.keys() == pipes.keys()
        for key in here:
            a, b = here[key], pipes[key]
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), key


def test_the_steady_step_is_the_segment_path_of_the_simulator():
    """Simulator.step's compiled steady step against its own segment path
    (every step flown there, in Python around the compiled RK4): the same
    operations in the same order, so the same flight to the bit (every
    event, the maxima, the final state and the orbit)."""
    from moonloop.guidance import Guidance
    mission = load_mission(DEFAULT)
    sims = []
    for compiled in (True, False):
        sim = Simulator(mission)
        taken = []
        step = sim._flight.step
        if compiled:
            def spy(f, end, step=step, taken=taken):
                taken.append(step(f, end))
                return taken[-1]
        else:
            def spy(f, end, taken=taken):
                taken.append(0)
                return 0                            # every step by the segments
        sim._flight.step = spy
        law = Guidance(mission.init)
        for _ in range(20000):
            if sim.finished:
                break
            data = sim.data()
            sim.apply(law.command(data, protocol.format_number(data.T)))
            sim.step()
        sims.append((sim.summary(), sim.state_row(), sum(taken)))
    (fast, fast_row, compiled_steps), (slow, slow_row, _) = sims
    assert fast["outcome"] == "orbit" and compiled_steps > 0.99 * fast["steps"]
    assert fast == slow
    assert fast_row == slow_row


def test_the_library_checks_its_flight_struct():
    ffi, lib = pointmass.library()
    assert lib.pm_flight_size() == ffi.sizeof("pm_flight")


def test_a_copied_simulator_flies_the_compiled_step_of_its_own():
    """copy.deepcopy of a simulator mid-ascent: the copy's steady steps are
    compiled too (its own pm_flight, the same numbers) and the two fly on
    alike without disturbing each other."""
    import copy
    from moonloop.simulator import fly
    mission = load_mission(DEFAULT)
    sim = fly(mission, max_steps=600)
    twin = copy.deepcopy(sim)
    assert twin._flight.c != sim._flight.c
    taken = []
    step = twin._flight.step

    def spy(f, end):
        taken.append(step(f, end))
        return taken[-1]
    twin._flight.step = spy
    for _ in range(50):
        sim.step()
        twin.step()
    assert twin.state_row() == sim.state_row()
    assert sum(taken) >= 45


def test_only_a_law_without_inner_loop_offers_its_entry(box):
    """The guidance law offers it; the launcher law (ticks between DATA)
    and a box in plant mode do not: they stay on the text path."""
    subprocess.run(["make", "-s", "--no-print-directory", "inprocess", "APP=launcher"],
                   cwd=REPO, check=True, timeout=600)
    assert box.law_entry() is not None
    for link in (InProcessLink(app="launcher"), InProcessLink(plant=True)):
        link.open()
        try:
            assert link.law_entry() is None
        finally:
            link.close()
