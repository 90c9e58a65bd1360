"""The board's UART bridge, checked with a plain echo program
(tests/hil/fixtures/uart_echo.c: 115200 baud, U2X, UBRR0 = 16, 8N1)."""
from __future__ import annotations

import subprocess

import pytest

from moonloop.transports.simavr import BoardError

from conftest import FIXTURES, MOONBOX

# ATmega328P datasheet, USART0: with U2X0 one bit takes 8 (UBRR0 + 1) CPU
# cycles; an 8N1 frame is 10 bits.
ECHO_FRAME_CYCLES = 8 * (16 + 1) * 10


@pytest.fixture
def echo(board_factory):
    return board_factory(FIXTURES / "uart_echo.elf")


def test_bytes_enter_at_the_line_rate_and_come_back(echo):
    data = bytes(range(1, 100)) + b"\0"
    out, reply = echo.exchange(data)
    assert out == data
    assert reply["frame_cycles"] == ECHO_FRAME_CYCLES
    assert reply["rx_last"] - reply["rx_first"] == (len(data) - 1) * ECHO_FRAME_CYCLES
    # The echo cannot leave faster than the line either.
    assert reply["tx_last"] - reply["tx_first"] >= (len(data) - 1) * ECHO_FRAME_CYCLES
    assert reply["counters"]["uart_rx"] == len(data)


def test_each_byte_is_readable_at_its_stop_bit(echo):
    """Real hardware raises RXC when the stop bit ends, so the echo of the
    first byte leaves within an ISR's time of it, not one frame later."""
    out, reply = echo.exchange(b"A\0")
    assert out == b"A\0"
    assert 0 < reply["tx_first"] - reply["rx_first"] < ECHO_FRAME_CYCLES // 4


def test_a_reader_that_keeps_up_loses_nothing(echo):
    out, reply = echo.exchange(bytes(range(1, 200)) + b"\0")
    assert reply["counters"]["uart_rx_chip_overruns"] == 0


def test_the_receive_buffer_holds_two_bytes_as_the_chip_does(board_factory):
    """ATmega328P datasheet, USART0, "Receiver Error Flags": the receive
    buffer holds two frames; a third waits in the shift register and is
    lost when the next start bit comes (Data OverRun, DOR0 set). A program
    that leaves UDR0 unread while a 9-byte message arrives reads the first
    two bytes, then the last (no start bit came after it), flagged DOR0."""
    reader = board_factory(FIXTURES / "uart_slow_reader.elf")
    out, reply = reader.exchange(b"abcdefgh\0")
    assert out == b"ab!\0"
    assert reply["counters"]["uart_rx_chip_overruns"] == 6  # c to h


def test_bytes_are_held_until_the_receiver_is_enabled(echo):
    """simavr drops bytes sent before RXEN0; the board waits for it."""
    out, reply = echo.exchange(b"xyz\0")
    assert out == b"xyz\0"
    assert reply["counters"]["rxen_waits"] > 0


def test_same_inputs_give_the_same_cycles(board_factory):
    runs = []
    for _ in range(2):
        board = board_factory(FIXTURES / "uart_echo.elf")
        runs.append([board.exchange(b"hello\0")[1], board.exchange(b"again\0")[1]])
    assert runs[0] == runs[1]


def test_bad_commands_get_clear_errors(echo):
    with pytest.raises(BoardError, match="hex"):
        echo.command("xfer 4G 1000", 0.0)
    with pytest.raises(BoardError, match="unknown command"):
        echo.command("fly", 0.0)
    with pytest.raises(BoardError, match="not a number"):
        echo.command("sensors 1 2 3 4 5 six 7", 0.0)
    with pytest.raises(BoardError, match="cycle count"):
        echo.command("run 0", 0.0)
    with pytest.raises(BoardError, match="no part"):
        echo.command("fault radio absent", 0.0)
    assert echo.exchange(b"ok\0")[0] == b"ok\0"  # still serving


def test_missing_image_is_named(tmp_path):
    missing = tmp_path / "nothing.elf"
    proc = subprocess.run([str(MOONBOX), "--elf", str(missing)], capture_output=True,
                          text=True, timeout=10)
    assert proc.returncode == 2
    assert str(missing) in proc.stderr


def test_unknown_mcu_is_named():
    proc = subprocess.run([str(MOONBOX), "--mcu", "atmega9000", "--elf",
                           str(FIXTURES / "uart_echo.elf")], capture_output=True,
                          text=True, timeout=10)
    assert proc.returncode == 2
    assert "atmega9000" in proc.stderr
