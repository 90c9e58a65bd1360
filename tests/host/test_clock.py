"""The deadline clock (clock.py and the runner's deadline loops): a CTRL
applies at the simulated time it arrives; late and lost ones hold the last
command. The truths: the fake box's own lateness (it answers N DATA blocks
late, so N x TimeStep), netem's configured delays, and the step grid."""
from __future__ import annotations

import math
import pathlib
import sys

import pytest

from moonloop import protocol
from moonloop.clock import ClockError, ClockSettings, CommandBook, link_clock
from moonloop.reports import RunRecorder, read_states
from moonloop.runner import RunOptions, Runner
from moonloop.transports.netem import NetemConfig, NetemLink
from moonloop.transports.sil import SilLink

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from test_runner import FAKE, ClockSim  # noqa: E402

DT = 0.05
DEADLINE = ClockSettings("deadline")


def fly(tmp_path, sim, link, **options):
    recorder = RunRecorder(tmp_path, {"run": "test"}, b"\x00")
    # A box that skips a DATA costs one wait of timeout_s (wall): long enough
    # for a loaded machine to start the fake box and answer the first DATA.
    opts = {"check_init": False, "clock": DEADLINE, "timeout_s": 2.0, **options}
    result = Runner(sim, link, recorder, RunOptions(**opts)).run()
    recorder.close()
    table = read_states(tmp_path / "states.csv")
    rows = [{k: float(v[i]) for k, v in table.items()} for i in range(len(table["t"]))]
    return result, [r for r in rows if not math.isnan(r.get("cmd_held", math.nan))]


# ---- the book on its own -----------------------------------------------------------
def test_book_applies_at_the_first_step_start_after_arrival():
    book: CommandBook[str] = CommandBook(DEADLINE, DT)
    book.sent(0.0, 0.0)
    book.arrived(0.0, 0.035, "c0")          # 35 ms: inside the first step
    assert book.take_effect(0.0) == []       # not yet at T = 0
    applied = book.take_effect(0.05)
    assert [a.ctrl for a in applied] == ["c0"]
    cols = book.columns(0.05, applied)
    assert cols["cmd_age_ms"] == pytest.approx(50.0)
    assert cols["cmd_latency_ms"] == pytest.approx(35.0)
    assert cols["cmd_late"] == 0.0 and cols["cmd_held"] == 0.0


def test_book_late_policies():
    for late, applied_count in (("apply", 1), ("drop", 0)):
        book: CommandBook[str] = CommandBook(ClockSettings("deadline", late=late), DT)
        book.sent(0.0, 0.0)
        book.arrived(0.0, 0.051, "late one")    # 51 ms > one TimeStep
        assert len(book.take_effect(0.1)) == applied_count
        s = book.summary("ideal")
        assert s["late"] == 1 and s["late_dropped"] == 1 - applied_count


def test_book_never_goes_back_to_an_older_answer():
    book: CommandBook[str] = CommandBook(DEADLINE, DT)
    book.sent(0.0, 0.0)
    book.sent(0.05, 0.05)
    book.arrived(0.05, 0.06, "new")
    book.arrived(0.0, 0.07, "old")
    applied = book.take_effect(0.1)
    assert [a.ctrl for a in applied] == ["new"]
    assert book.counts.superseded == 1 and book.current.ctrl == "new"


def test_settings_are_checked():
    with pytest.raises(ClockError, match="clock 'fast'"):
        ClockSettings("fast")
    with pytest.raises(ClockError, match="late CTRL policy"):
        ClockSettings("deadline", late="keep")
    with pytest.raises(ClockError, match="deadline"):
        ClockSettings("deadline", deadline_s=0.0)


def test_link_clocks():
    assert link_clock(SilLink(FAKE)) == "ideal"
    assert link_clock(NetemLink(SilLink(FAKE), NetemConfig(0.01))) == "ideal"
    from moonloop.transports.simavr import SimavrLink
    from moonloop.transports.tcp import TcpLink
    assert link_clock(SimavrLink()) == "emulated"
    assert link_clock(TcpLink("127.0.0.1", 1)) == "wall"


# ---- the runner with fake boxes ----------------------------------------------------------
@pytest.mark.parametrize("n", [1, 3])
def test_a_box_n_steps_late_makes_the_command_n_steps_old(tmp_path, n):
    sim = ClockSim(12, DT)
    result, rows = fly(tmp_path, sim, SilLink(FAKE + ["--mode", f"defer:{n}"]))
    assert result.aborted is None
    assert len(rows) == 12
    for k, row in enumerate(rows):
        if k < n:                       # nothing has come yet: the initial command
            assert math.isnan(row["cmd_age_ms"]) and row["cmd_held"] == 1.0
            continue
        assert row["cmd_age_ms"] == pytest.approx(n * DT * 1e3, abs=1e-6)
        assert row["cmd_latency_ms"] == pytest.approx(n * DT * 1e3, abs=1e-6)
        assert row["cmd_held"] == 0.0
        assert row["cmd_late"] == (1.0 if n > 1 else 0.0)   # the deadline: one TimeStep
        assert float(row["ctrl_Ut"]) == pytest.approx(sim.applied[k - n].Ut)
    clock = result.clock
    assert clock["late"] == (12 - n if n > 1 else 0)
    # the last n were never answered: still on their way at the end
    assert clock["lost"] == 0 and clock["in_flight_at_end"] == n
    assert clock["latency"]["median_ms"] == pytest.approx(n * DT * 1e3)


def test_dropping_late_commands_holds_the_initial_one(tmp_path):
    sim = ClockSim(8, DT)
    result, rows = fly(tmp_path, sim, SilLink(FAKE + ["--mode", "defer:2"]),
                       clock=ClockSettings("deadline", late="drop"))
    assert sim.applied == []
    assert all(r["cmd_held"] == 1.0 for r in rows)
    assert result.clock["late_dropped"] == 6 and result.clock["on_time"] == 0


def test_a_box_answering_every_other_block_holds_on_the_others(tmp_path):
    sim = ClockSim(6, DT)
    result, rows = fly(tmp_path, sim, SilLink(FAKE + ["--mode", "every:2"]))
    assert result.aborted is None
    held = [r["cmd_held"] for r in rows]
    assert held == [0.0, 1.0] * 3
    ages = [r["cmd_age_ms"] for r in rows]
    assert ages == pytest.approx([0.0, DT * 1e3] * 3, abs=1e-6)
    assert result.clock["held_steps"] == 3
    assert result.clock["lost"] + result.clock["in_flight_at_end"] == 3
    assert result.clock["worst_held_age_ms"] == pytest.approx(DT * 1e3)
    assert len(sim.applied) == 3


def test_netem_delay_in_simulated_time(tmp_path):
    """40 ms each way: the CTRL arrives 80 ms after its DATA (late against a
    50 ms deadline) and applies at the next step start, 100 ms after."""
    sim = ClockSim(10, DT)
    link = NetemLink(SilLink(FAKE), NetemConfig(delay_s=0.04))
    result, rows = fly(tmp_path, sim, link)
    for k, row in enumerate(rows):
        if k < 2:
            assert row["cmd_held"] == 1.0
            continue
        assert row["cmd_latency_ms"] == pytest.approx(80.0, abs=1e-6)
        assert row["cmd_age_ms"] == pytest.approx(100.0, abs=1e-6)
        assert row["cmd_late"] == 1.0
    # no wall-clock sleep: 10 steps of 80 ms would take 0.8 s in lockstep
    assert result.stats.timeouts == 0


def test_netem_loss_holds_and_is_counted(tmp_path):
    sim = ClockSim(200, DT)
    link = NetemLink(SilLink(FAKE), NetemConfig(loss=0.2, seed=3))
    result, rows = fly(tmp_path, sim, link)
    lost = link.counters.lost_up + link.counters.lost_down
    assert lost > 0
    assert result.clock["lost"] + result.clock["in_flight_at_end"] == lost
    assert result.clock["held_steps"] == lost      # no delay: each loss holds one step
    assert sum(r["cmd_held"] for r in rows) == lost


def test_lockstep_is_still_the_default(tmp_path):
    assert RunOptions().clock.mode == "lockstep"
    sim = ClockSim(5, DT)
    recorder = RunRecorder(tmp_path, {"run": "test"}, b"\x00")
    result = Runner(sim, SilLink(FAKE), recorder, RunOptions(check_init=False)).run()
    recorder.close()
    assert result.clock == {"mode": "lockstep"}
    assert "cmd_held" not in read_states(tmp_path / "states.csv")


def test_mission_clock_table(tmp_path):
    from moonloop.mission import MissionError, load_mission
    root = pathlib.Path(__file__).resolve().parents[2]
    text = (root / "missions" / "wikilauncher.toml").read_text()
    path = tmp_path / "m.toml"
    path.write_text(text + '\n[clock]\nmode = "deadline"\ndeadline_ms = 80\nlate = "drop"\n')
    m = load_mission(path)
    assert m.clock == ClockSettings("deadline", 0.08, "drop")
    path.write_text(text + '\n[clock]\nmode = "wall"\n')
    with pytest.raises(MissionError, match="clock.mode must be lockstep or deadline"):
        load_mission(path)


# ---- a real board: the wall clock ----------------------------------------------------
def _session(tmp_path, sim, link, options):
    from types import SimpleNamespace

    from moonloop.session import SessionConfig, run_session, short_report
    mission = SimpleNamespace(name="clock-test", init=sim.init, source="")
    result = run_session(mission, sim, link, SessionConfig(
        out_dir=tmp_path, run_id="r", plots=False, options=options))
    return result.summary, short_report(result.summary, result.run_dir)


def test_realtime_overruns_are_flagged(tmp_path):
    """A box that stalls 400 ms on the first DATA: the steps after it start
    late on the wall clock (by more than half a step), and the run says so."""
    sim = ClockSim(12, DT)
    summary, lines = _session(tmp_path, sim, SilLink(FAKE + ["--mode", "slow:400"]),
                              RunOptions(check_init=False, realtime=True, diag=False))
    pacing = summary["pacing"]
    assert pacing["paced"] and pacing["flagged"]
    assert pacing["overruns"] >= 3           # 400 ms behind, 50 ms steps: 7 late before catching up
    assert any(line.startswith("  REAL TIME NOT KEPT") for line in lines)


def test_deadline_over_tcp_runs_on_the_wall_clock(tmp_path):
    from test_transports import _serve_fake

    from moonloop.transports.tcp import TcpLink
    proc, port = _serve_fake(tmp_path)
    try:
        sim = ClockSim(10, DT)
        summary, lines = _session(tmp_path, sim, TcpLink("127.0.0.1", port, 5.0),
                                  RunOptions(check_init=False, diag=False, clock=DEADLINE))
    finally:
        proc.kill()
        proc.wait(timeout=10)
    clock = summary["clock"]
    assert clock["link_clock"] == "wall" and summary["pacing"]["paced"]
    assert summary["pacing"]["steps"] == 10
    assert (clock["ctrl_arrived"] + clock["lost"] + clock["in_flight_at_end"]
            == clock["data_sent"] == 10)
    assert clock["on_time"] + clock["late_applied"] <= clock["ctrl_arrived"]
    assert clock["latency"]["min_ms"] >= 0.0
    assert any(line.startswith("  clock deadline (wall") for line in lines)


# ---- the command line ------------------------------------------------------------------
MISSION = str(pathlib.Path(__file__).resolve().parents[2] / "missions" / "wikilauncher.toml")


@pytest.mark.parametrize("argv, message", [
    (["run", MISSION, "--link", "sil", "--clock", "deadline", "--deadline", "0"],
     "deadline 0.0 s: expected a positive time"),
    (["study", "link", MISSION, "--link", "tcp:127.0.0.1:1"], "the study flies sil or simavr"),
    (["study", "link", MISSION, "--delay", "10,x"], "--delay '10,x': expected numbers"),
    (["study", "link", MISSION, "--delay", "-5"], "expected numbers >= 0"),
    (["study", "link", MISSION, "--loss", "0,1"], "each probability must be < 1"),
    (["study", "link", MISSION, "--deadline", "0"], "deadline 0.0 s"),
])
def test_bad_clock_and_study_options_are_named(capsys, tmp_path, argv, message):
    from moonloop.cli import EXIT_BAD_INPUT, main
    assert main(argv + ["--out", str(tmp_path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())        # nothing was flown
