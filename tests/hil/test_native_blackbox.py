"""The native black box (build/native/blackbox) as a user meets it: the
documented INIT and DATA give the documented CTRL, bad input is survived,
and its command line behaves."""
from __future__ import annotations

import math
import socket
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLACKBOX = ROOT / "build" / "native" / "blackbox"

INIT_DOC = ("INIT, .05,2007-06-26,12:09:00, 28.2,-16.6, 0, 409.895238938115, 87.2, 15, 88, "
            "15000, 91000, 4, 34.7, 2, 31.212, 3.1212, 567.151258333333, 121, 3.468, .3468, "
            "57.0093253333333, 3, .02")
DATA_DOC = ("DATA, 0, 34.7, 34.7, 6.6092, 0, .222435897435897, 9.80060472243182, 6378137, "
            "-968534.704408334, -6278974.38685793, -563074.387898972, 9.31322574615479E-10, "
            "9.31322574615479E-10, 409.895238938115, -403.764758270368, 64.7999721286988, "
            "-28.0907546200786, 1.43754951773129E-12, -5.04984942750752E-13, "
            "-1.22130777713281E-12, 5.65637814364806E-13")
# The reference's documented reply.
CTRL_DOC = (2.0, 1.0, 1.0, .151852289219914, .984452730767299, 8.82819525355084E-02)


@pytest.fixture(scope="module")
def blackbox() -> Path:
    assert BLACKBOX.exists(), f"{BLACKBOX} is missing: run `make native` first"
    return BLACKBOX


def run_box(box: Path, stdin: bytes, *args: str) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([str(box), *args], input=stdin, capture_output=True, timeout=20)


def ctrl_fields(line: str) -> tuple[str, list[float]]:
    head, tt, *rest = line.split(",")
    assert head == "CTRL"
    return tt, [float(x) for x in rest]


def test_documented_exchange(blackbox: Path) -> None:
    out = run_box(blackbox, f"{INIT_DOC}\n{DATA_DOC}\n".encode())
    assert out.returncode == 0
    lines = out.stdout.decode().splitlines()
    assert len(lines) == 1, "INIT gets no answer; DATA gets one CTRL line"
    tt, values = ctrl_fields(lines[0])
    assert tt == "0"
    assert values[:3] == list(CTRL_DOC[:3])
    for got, want in zip(values[3:], CTRL_DOC[3:]):
        assert abs(got - want) < 1e-5
    assert abs(math.fsum(v * v for v in values[3:]) - 1.0) < 1e-6


def test_time_stamp_echoed_verbatim(blackbox: Path) -> None:
    rest = DATA_DOC[DATA_DOC.index(",", 6):]
    stamps = ["0.05", "1.23456789012345", "+7E+01", "9.31322574615479E-10"]
    blocks = "".join(f"DATA, {t}{rest}\n" for t in stamps)
    out = run_box(blackbox, (INIT_DOC + "\n" + blocks).encode())
    got = [ctrl_fields(line)[0] for line in out.stdout.decode().splitlines()]
    assert got == stamps


def test_garbage_is_dropped_and_counted(blackbox: Path) -> None:
    rest = DATA_DOC[DATA_DOC.index(",", 6):]
    stream = (b"\xff\xfe garbage\x00" + b"DATA,1,2,3\n" + b"DATA,2," + b"9" * 700 + b"\n"
              + f"DATA,3{rest};".encode() + b"DIAG\n")
    out = run_box(blackbox, stream)
    assert out.returncode == 0
    lines = out.stdout.decode().splitlines()
    assert ctrl_fields(lines[0])[0] == "3"
    diag = lines[1].split(",")
    assert diag[0] == "DIAG" and diag[1] == "2"
    blocks_ok, dropped, too_long, bad_number, field_count = map(int, diag[2:7])
    assert (blocks_ok, dropped, too_long, field_count) == (2, 2, 1, 1)  # DATA 3 and the DIAG
    assert int(diag[15]) == 0                   # inits: no INIT in this stream
    assert bad_number == 0
    sensor_status = int(diag[13])
    assert sensor_status & 0x4, "without a sensor source the readings are flagged as placeholders"


def _connect(port: int) -> socket.socket:
    deadline = time.monotonic() + 10
    while True:
        try:
            return socket.create_connection(("127.0.0.1", port), timeout=5)
        except OSError:
            assert time.monotonic() < deadline, "the black box did not listen"
            time.sleep(0.05)


def _documented_exchange(conn: socket.socket) -> None:
    conn.sendall(f"{INIT_DOC}\0{DATA_DOC}\0".encode())
    reply = b""
    while not reply.endswith(b"\n"):
        chunk = conn.recv(512)
        assert chunk, "connection closed before the CTRL"
        reply += chunk
    tt, values = ctrl_fields(reply.decode().strip())
    assert tt == "0"
    assert abs(values[3] - CTRL_DOC[3]) < 1e-5


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_tcp_mode(blackbox: Path) -> None:
    port = _free_port()
    proc = subprocess.Popen([str(blackbox), "--tcp", str(port)], stderr=subprocess.PIPE)
    try:
        with _connect(port) as conn:
            _documented_exchange(conn)
    finally:
        proc.terminate()
        assert proc.wait(timeout=10) == 0


def test_an_idle_tcp_client_does_not_hold_the_box(blackbox: Path) -> None:
    # A forgotten connection that never sends: the next client is served.
    port = _free_port()
    proc = subprocess.Popen([str(blackbox), "--tcp", str(port)], stderr=subprocess.PIPE)
    try:
        idle = _connect(port)
        time.sleep(0.2)                 # the box is serving the idle client now
        with _connect(port) as conn:
            conn.settimeout(3)
            _documented_exchange(conn)
        idle.settimeout(3)
        assert idle.recv(64) == b"", "the superseded client is closed"
        idle.close()
    finally:
        proc.terminate()
        assert proc.wait(timeout=10) == 0


def test_command_line(blackbox: Path) -> None:
    help_out = run_box(blackbox, b"", "--help")
    assert help_out.returncode == 0 and b"--tcp" in help_out.stdout
    bad = run_box(blackbox, b"", "--frobnicate")
    assert bad.returncode == 2
    assert b"--frobnicate" in bad.stderr
    missing = run_box(blackbox, b"", "--tcp")
    assert missing.returncode == 2


@pytest.mark.parametrize("spin", ["0", "100000"])
def test_spin_setting_keeps_the_answers(blackbox: Path, spin: str) -> None:
    """--spin-us changes only how the box waits: the documented exchange
    gives the documented CTRL at either end of the range."""
    out = run_box(blackbox, f"{INIT_DOC}\n{DATA_DOC}\n".encode(), "--spin-us", spin)
    assert out.returncode == 0
    tt, values = ctrl_fields(out.stdout.decode().splitlines()[0])
    assert values[:3] == list(CTRL_DOC[:3])


@pytest.mark.parametrize("spin", ["-1", "100001", "3x", ""])
def test_a_bad_spin_setting_is_refused(blackbox: Path, spin: str) -> None:
    bad = run_box(blackbox, b"", "--spin-us", spin)
    assert bad.returncode == 2
    assert b"--spin-us" in bad.stderr and b"0..100000" in bad.stderr


def test_moon2_wire_format(blackbox: Path) -> None:
    """As Moon2.0 reads them: NUL-terminated blocks padded to 512 bytes."""
    out = run_box(blackbox, f"{INIT_DOC}\n{DATA_DOC}\n{DATA_DOC}\n".encode(),
                  "--terminator", "nul", "--pad")
    assert out.returncode == 0
    assert len(out.stdout) == 1024
    for block in (out.stdout[:512], out.stdout[512:]):
        text, _, padding = block.partition(b"\0")
        assert ctrl_fields(text.decode())[0] == "0"
        assert set(padding) == {ord("A")}
    bad = run_box(blackbox, b"", "--terminator", "tab")
    assert bad.returncode == 2 and b"tab" in bad.stderr
