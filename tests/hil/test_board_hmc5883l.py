"""The virtual HMC5883L (hil/mb_hmc5883l.c) against its datasheet, through
the plain I2C test program (tests/hil/fixtures/i2c_probe.c, 400 kHz TWI).

Expected values come from the Honeywell HMC5883L datasheet (Rev E): 7-bit
address 0x1E; identification 'H' '4' '3' at 10..12; data X, Z, Y at 3..8,
MSB first, two's complement -2048..2047, -4096 on overflow; gain of
configuration B's GN bits 1370, 1090, 820, 660, 440, 390, 330, 230 LSb per
gauss; the mode register's 00 continuous, 01 single (then idle). Not from
the board's code. The part answers only while the host gives it a field."""
from __future__ import annotations

import pytest

from moonloop.transports.base import SensorSample

from test_board_parts import Probe, be16
from conftest import FIXTURES

MAG = 0x1E
GAINS = (1370, 1090, 820, 660, 440, 390, 330, 230)


@pytest.fixture
def probe(board_factory):
    board = board_factory(FIXTURES / "i2c_probe.elf", "--terminator", "0a")
    return Probe(board)


def field(probe, b_T):
    probe.board.sensors(SensorSample((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 20.0, b_T))


def counts(b_T: float, gain: int) -> int:
    c = round(b_T * 1e4 * gain)
    return c if -2048 <= c <= 2047 else -4096


def xyz(data: bytes) -> tuple[int, int, int]:
    """The burst 3..8 is X, Z, Y."""
    return be16(data, 0), be16(data, 4), be16(data, 2)


def test_without_a_field_there_is_no_magnetometer(probe):
    assert probe.read(MAG, 0x0A, 3).statuses == [0x08, 0x20]   # SLA+W not acknowledged
    field(probe, (1e-5, 0.0, 0.0))
    assert probe.read(MAG, 0x0A, 3).data == b"H43"
    probe.board.sensors(SensorSample())                         # no field again
    assert probe.read(MAG, 0x0A, 3).statuses == [0x08, 0x20]


def test_power_on_registers(probe):
    field(probe, (0.0, 0.0, 0.0))
    assert probe.read(MAG, 0x00, 3).data == bytes([0x10, 0x20, 0x01])


@pytest.mark.parametrize("gn", range(8))
def test_continuous_mode_scales_by_the_gain_and_orders_x_z_y(probe, gn):
    field(probe, (0.0, 0.0, 0.0))
    probe.write(MAG, 0x01, gn << 5)
    probe.write(MAG, 0x02, 0x00)                 # continuous
    b = (2.5e-5, -4.1e-5, 1.2e-5)                # 0.25, -0.41, 0.12 gauss
    field(probe, b)
    t = probe.read(MAG, 0x03, 6)
    assert xyz(t.data) == tuple(counts(v, GAINS[gn]) for v in b)


def test_overflow_reads_minus_4096(probe):
    field(probe, (0.0, 0.0, 0.0))
    probe.write(MAG, 0x01, 0x00)                 # +-0.88 Ga
    probe.write(MAG, 0x02, 0x00)
    field(probe, (1.6e-4, -0.5e-4, 0.0))         # 1.6 Ga = 2192 counts: past 2047
    x, y, z = xyz(probe.read(MAG, 0x03, 6).data)
    assert x == -4096
    assert y == round(-0.5 * 1370) and z == 0


def test_pointer_rolls_from_8_back_to_3(probe):
    field(probe, (0.0, 0.0, 0.0))
    probe.write(MAG, 0x02, 0x00)
    field(probe, (1e-5, 2e-5, 3e-5))
    t = probe.read(MAG, 0x03, 12)                # two whole sets in one read
    assert t.data[:6] == t.data[6:]


def test_single_mode_measures_once_and_goes_idle(probe):
    field(probe, (1e-5, 0.0, 0.0))
    probe.write(MAG, 0x02, 0x01)                 # single measurement
    field(probe, (3e-5, 0.0, 0.0))               # later field: not measured
    assert xyz(probe.read(MAG, 0x03, 6).data)[0] == counts(1e-5, 1090)
    assert probe.read(MAG, 0x02, 1).data[0] & 0x03 in (0x02, 0x03)   # idle


def test_a_partial_read_locks_the_data(probe):
    field(probe, (0.0, 0.0, 0.0))
    probe.write(MAG, 0x02, 0x00)
    field(probe, (1e-5, 0.0, 0.0))
    probe.read(MAG, 0x03, 2)                     # X only: LOCK
    assert probe.read(MAG, 0x09, 1).data[0] & 0x02
    field(probe, (2e-5, 0.0, 0.0))               # not placed while locked
    rest = probe.read(MAG, 0x05, 4)
    assert len(rest.data) == 4
    assert xyz(probe.read(MAG, 0x03, 6).data)[0] == counts(2e-5, 1090)  # unlocked: the new field
