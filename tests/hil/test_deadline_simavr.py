"""The deadline clock under simavr: the latency of a CTRL is the emulated
time from its DATA's first byte to the CTRL's last, which is the UART's byte
time for every byte of DATA and CTRL plus what the firmware computes.

The byte time is the datasheet's: 10 bits per 8N1 frame at the baud the
firmware really sets, 16 MHz / (8 (UBRR0 + 1)) with U2X0 = 1 and UBRR0 = 16
(docs/hardware.md), so 8 x 17 x 10 = 1360 cycles per byte at 16 MHz."""
from __future__ import annotations

import math
import pathlib

import pytest

from moonloop.clock import ClockSettings
from moonloop.mission import load_mission
from moonloop.reports import RunRecorder, read_states
from moonloop.runner import RunOptions, Runner
from moonloop.simulator import Simulator
from moonloop.transcript import read_transcript
from moonloop.transports.simavr import BoardConfig, SimavrLink

from conftest import FREQ, MOONBOX, REPO

BYTE_CYCLES = 8 * (16 + 1) * 10


@pytest.fixture
def deadline_run(tmp_path, firmware_elf):
    mission = load_mission(REPO / "missions" / "wikilauncher.toml")
    sim = Simulator(mission, end_time=1.0)
    link = SimavrLink(config=BoardConfig(elf=firmware_elf, moonbox=MOONBOX))
    recorder = RunRecorder(tmp_path, {"run": "test"}, b"\x00")
    result = Runner(sim, link, recorder, RunOptions(
        clock=ClockSettings("deadline"), check_init=False)).run()
    recorder.close()
    return result, tmp_path


def test_latency_is_the_uart_time_of_data_and_ctrl_plus_the_firmware(deadline_run):
    result, run_dir = deadline_run
    assert result.aborted is None
    entries = list(read_transcript(run_dir / "transcript.txt"))
    sent = [e for e in entries if e.kind == ">" and e.wire.startswith(b"DATA,")]
    got = [e for e in entries if e.kind == "<" and e.wire.startswith(b"CTRL,")]
    states = read_states(run_dir / "states.csv")
    latencies = [v for v in states["cmd_latency_ms"] if not math.isnan(v)]
    assert len(sent) == 20 and len(got) == 20 and len(latencies) == 19
    byte_s = BYTE_CYCLES / FREQ
    # cycle stamps of each answer: where the firmware computed (rx_last to
    # tx_first, the last DATA byte readable to the first CTRL byte out)
    firmware = [states["cycles_tx_first"][i] - states["cycles_rx_last"][i]
                for i in range(len(states["t"])) if not math.isnan(states["cycles_rx_last"][i])]
    # the first DATA went out behind INIT (check_init off): from the second on
    for k, latency_ms in list(enumerate(latencies))[1:]:
        data_bytes = len(sent[k].wire.rstrip(b"\0")) + 1   # the NUL terminator
        ctrl_bytes = len(got[k].wire) + 1
        expected = (data_bytes + ctrl_bytes) * byte_s + firmware[k] / FREQ - byte_s
        assert latency_ms / 1e3 == pytest.approx(expected, abs=byte_s), k
    # 115200 baud: 230 to 350 bytes of DATA alone take 20 to 30 ms of the 50 ms step
    assert all(0.015 < v / 1e3 < 0.050 for v in latencies)


def test_under_simavr_every_command_applies_one_step_later(deadline_run):
    result, run_dir = deadline_run
    states = read_states(run_dir / "states.csv")
    ages = [v for v in states["cmd_age_ms"] if not math.isnan(v)]
    assert ages and all(a == pytest.approx(50.0, abs=1e-6) for a in ages)
    assert result.clock["late"] == 0 and result.clock["link_clock"] == "emulated"
