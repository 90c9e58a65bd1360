"""The board's `step` command and the simavr link's plant mode: one round
trip per physics step (docs/hil.md, docs/physical-loop.md)."""
from __future__ import annotations

import pytest

from moonloop.signals import SensorSample
from moonloop.transports.simavr import BoardConfig, BoardError, SimavrLink

from conftest import FIXTURES, FREQ, MOONBOX
from test_board_uart import ECHO_FRAME_CYCLES
from test_firmware_board import (ACCEL_LSB_M_S2, DIAG_FIELDS, GYRO_LSB_RAD_S, TEMP_LSB_C,
                                 TRANSCRIPT, ctrl_fields)

STEP_5MS = FREQ // 200          # 80,000 cycles
# The core stops between instructions: at most one instruction (4 cycles) or
# one interrupt entry (4 cycles plus the jump) after the target.
MAX_OVERSHOOT = 8
QUIET = SensorSample()


def test_step_advances_exactly_cycles_and_overshoot_never_adds_up(firmware_board):
    start = firmware_board.state()["cycle"]
    sizes = [STEP_5MS, 12_345, 1, 7, STEP_5MS * 3, 999_983] + [STEP_5MS] * 200
    total, replies = 0, []
    for n in sizes:
        reply = firmware_board.step(n, QUIET)
        replies.append(reply)
        total += n
        assert reply["target"] == start + total
        assert 0 <= reply["cycle"] - reply["target"] <= MAX_OVERSHOOT
    # The firmware's own clock agrees: its servo frame is 20 ms of Timer1
    # (docs/hardware.md), so the last 200 steps (1 s) hold 50 frames.
    first, last = replies[5]["acts"]["servo_pulses"], replies[-1]["acts"]["servo_pulses"]
    assert [b - a for a, b in zip(first, last)] == [50] * 4
    # Another command that runs time starts the next step from the core's cycle.
    run_end = firmware_board.run(1000)["cycle"]
    assert firmware_board.step(500, QUIET)["target"] == run_end + 500


def test_bytes_queued_by_step_are_fed_at_the_line_rate_across_steps(board_factory):
    """100 bytes take 100 frames (1360 cycles each at 115200 baud with U2X,
    per the datasheet); fed through 10,000-cycle steps they arrive whole, in
    order, and the last one is readable 99 frames after the first, as over
    xfer."""
    echo = board_factory(FIXTURES / "uart_echo.elf")
    echo.xfer(b"\0", 200_000)                       # the echo has set RXEN
    data = bytes(range(1, 100)) + b"\0"
    out, first, last, steps = b"", 0, 0, 0
    reply = echo.step(10_000, QUIET, data)
    while True:
        steps += 1
        out += bytes.fromhex(reply["out"])
        first = first or reply["rx_first"]
        last = reply["rx_last"] or last
        if reply["counters"]["uart_rx_pending"] == 0 and out.endswith(b"\0"):
            break
        assert steps < 30, "the bytes should be through within 14 steps"
        reply = echo.step(10_000, QUIET)
    assert out == data
    assert steps >= len(data) * ECHO_FRAME_CYCLES // 10_000
    assert last - first == (len(data) - 1) * ECHO_FRAME_CYCLES


def diag_by_steps(link: SimavrLink, sample: SensorSample) -> dict[str, float]:
    link.send(b"DIAG\0")
    for _ in range(40):
        link.plant_step(0.001, sample)
        block = link.receive(0.0)
        if block is not None:
            text = block.decode()
            assert text.startswith("DIAG,"), text
            return dict(zip(DIAG_FIELDS, (float(v) for v in text.split(",")[1:])))
    pytest.fail("no DIAG answer within 40 ms")


@pytest.fixture
def plant_link(firmware_elf):
    link = SimavrLink(BoardConfig(elf=firmware_elf, moonbox=MOONBOX), plant=True)
    link.open()
    yield link
    link.close()


def test_sensors_set_by_step_read_back_within_one_lsb(plant_link):
    sample = SensorSample(rates_rad_s=(0.5, -1.25, 2.0),
                          specific_force_m_s2=(1.5, -3.0, 9.80665), temperature_c=31.5)
    d = diag_by_steps(plant_link, sample)
    assert int(d["sensor_status"]) & 0b11 == 0
    for got, want in zip((d["gx"], d["gy"], d["gz"]), sample.rates_rad_s):
        assert abs(got - want) <= GYRO_LSB_RAD_S
    for got, want in zip((d["ax"], d["ay"], d["az"]), sample.specific_force_m_s2):
        assert abs(got - want) <= ACCEL_LSB_M_S2
    assert abs(d["temp_c"] - sample.temperature_c) <= TEMP_LSB_C + 0.01


def test_servo_and_coil_readback_after_acts_through_steps(plant_link):
    pulses, duties = (1100, 1250, 1750, 1900), (0.5, -0.25)
    plant_link.send(("ACTS," + ",".join(map(str, pulses + duties))).encode() + b"\0")
    readbacks = [plant_link.plant_step(0.005, QUIET) for _ in range(14)]  # 70 ms
    answer = plant_link.receive(0.0)
    assert answer is not None and answer.startswith(b"ACTS,")
    last = readbacks[-1]
    assert last.valve_us is not None and last.coil_duty is not None
    for got, want in zip(last.valve_us, pulses):
        assert abs(got - want) <= 1.0
    for got, want in zip(last.coil_duty, duties):
        assert abs(got - want) <= 0.005
    # The readback's time is the board's cycle: 14 steps of exactly 80,000.
    cycles = [r.t_s * FREQ for r in readbacks]
    for k in range(1, len(cycles)):
        assert abs(cycles[k] - cycles[k - 1] - STEP_5MS) <= MAX_OVERSHOOT


def test_data_sent_is_answered_across_steps_as_over_xfer(firmware_elf, board_factory):
    """Physics at 5 ms, DATA every 50 ms (the transcript's TimeStep): each
    DATA takes several steps to cross the line at 115200 baud, and the
    answers are the ones the exchange (xfer) path gives."""
    lines = TRANSCRIPT.read_text().splitlines()[:31]
    board = board_factory(firmware_elf)
    board.exchange(lines[0].encode() + b"\0", replies=0)
    by_xfer = [ctrl_fields(board.exchange(l.encode() + b"\0")[0].rstrip(b"\0"))
               for l in lines[1:]]

    link = SimavrLink(BoardConfig(elf=firmware_elf, moonbox=MOONBOX), plant=True)
    link.open()
    by_steps, steps_to_answer = [], []
    try:
        for line in lines:
            link.send(line.encode() + b"\0")
            answered_at = None
            for k in range(10):
                link.plant_step(0.005, QUIET)
                block = link.receive(0.0)
                if block is not None:
                    by_steps.append(ctrl_fields(block))
                    answered_at = k + 1
            if line.startswith("DATA"):
                steps_to_answer.append(answered_at)
    finally:
        link.close()
    assert by_steps == by_xfer
    assert all(n is not None and n >= 2 for n in steps_to_answer), steps_to_answer
    assert link.last_exchange().latency_s is not None


def test_receive_in_plant_mode_never_runs_the_mcu(plant_link):
    before = plant_link._require().state()["cycle"]
    plant_link.send(b"DIAG\0")
    assert plant_link.receive(1.0) is None
    assert plant_link._require().state()["cycle"] == before


@pytest.mark.parametrize("line, words", [
    ("step 80000 0 0 0 0 0 0", "usage: step CYCLES"),
    ("step 0 0 0 0 0 0 0 20 -", "cycle count must be"),
    ("step 80000 0 0 zero 0 0 0 20 -", "'zero' is not a number"),
    ("step 80000 0 0 0 0 0 0 20 4G", "hex digit pairs"),
    ("step 80000 0 0 0 0 0 0 20 " + "41" * 8193, "receive queue"),
])
def test_bad_steps_get_clear_errors_and_leave_time_alone(firmware_board, line, words):
    before = firmware_board.state()["cycle"]
    with pytest.raises(BoardError, match=words):
        firmware_board.command(line, 0.0)
    assert firmware_board.state()["cycle"] == before


def test_a_plant_step_started_apart_is_the_same_step(plant_link):
    """plant_begin sends the step and returns at once (the host integrates
    meanwhile); plant_end reads its answer. Split or whole, the steps keep
    exact time, and a second begin or a lone end is refused by name."""
    plant_link.plant_begin(0.005, QUIET)
    with pytest.raises(Exception, match="already in flight"):
        plant_link.plant_begin(0.005, QUIET)
    split = plant_link.plant_end()
    with pytest.raises(Exception, match="no plant step in flight"):
        plant_link.plant_end()
    whole = plant_link.plant_step(0.005, QUIET)
    assert 0 <= round((whole.t_s - split.t_s) * FREQ) - STEP_5MS <= MAX_OVERSHOOT


def test_pstep_is_step_with_a_brief_answer_between_blocks(board_factory, firmware_elf):
    """`pstep` runs the same step as `step` (two boards fed the same INIT,
    DATA and samples end every step on the same cycle with the same bytes
    out and the same readback); its answer is the full one in the steps
    where the firmware ended a block, and stops after the readback in the
    others."""
    lines = TRANSCRIPT.read_text().splitlines()
    full, brief = board_factory(firmware_elf), board_factory(firmware_elf)
    blocks = [lines[0].encode() + b"\0"] + [l.encode() + b"\0" for l in lines[1:6]]
    ended = 0
    for k in range(120):                                  # 0.6 s: INIT and five DATA answered
        data = blocks[k // 20] if k % 20 == 0 and k // 20 < len(blocks) else b""
        sample = SensorSample((0.01 * k, -0.02, 0.03), (0.1, 0.2, 9.8), 24.0)
        a = full.step(STEP_5MS, sample, data)
        full_cycle = a["cycle"]
        brief.step_begin(STEP_5MS, sample, data, brief=True)
        b = brief.answer()
        for key in ("answered", "out", "rx_first", "rx_last", "tx_first", "tx_last", "replies",
                    "target", "cycle", "freq"):
            assert a[key] == b[key], (k, key)
        assert a["acts"]["servo_us"] == b["acts"]["servo_us"]
        assert a["acts"]["coil_duty"] == b["acts"]["coil_duty"]
        assert full_cycle == b["cycle"]
        if a["replies"]:
            ended += 1
            assert b == {**a}, k                          # a block ended: the full answer
        else:
            assert "counters" not in b and set(b["acts"]) == {"servo_us", "coil_duty"}
    assert ended >= 5                                     # the CTRLs: the full answers were seen
