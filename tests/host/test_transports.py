"""Links against real peers on 127.0.0.1, a pty pair for serial, and child
processes for sil; every failure a LinkError naming the link."""
from __future__ import annotations

import math
import os
import pathlib
import socket
import subprocess
import termios
import sys
import threading
import time

import pytest

from moonloop import protocol
from moonloop.transports import (LinkOptions, LinkSpecError, NetemConfig,
                                 NetemLink, make_link, parse_link_spec)
from moonloop.transports.base import LinkError
from moonloop.transports.serialport import ParityUnmarker, SerialLink
from moonloop.transports.sil import SilLink
from moonloop.transports.tcp import TcpLink, TcpListenLink

HERE = pathlib.Path(__file__).parent
FAKE = [sys.executable, str(HERE / "fake_blackbox.py")]
sys.path.insert(0, str(HERE))
import fake_blackbox  # noqa: E402

from moon2_documented import DOC_DATA, DOC_VECTOR  # noqa: E402


def data_at(t: float) -> bytes:
    fields = DOC_DATA.split(",")
    fields[1] = " " + protocol.format_number(t)
    return ",".join(fields).encode() + b"\x00"


def exchange(link, t: float = 0.0, timeout: float = 5.0) -> protocol.Ctrl:
    link.send(data_at(t))
    block = link.receive(timeout)
    assert block is not None, f"{link.name}: no answer"
    return protocol.parse_ctrl(block)


def assert_documented_answer(ctrl: protocol.Ctrl, t_text: str = "0") -> None:
    assert ctrl.tt_text == t_text
    for got, want in zip((ctrl.Ut, ctrl.Vt, ctrl.Wt), DOC_VECTOR):
        assert got == pytest.approx(want, abs=1e-12)


# ---- link spellings -------------------------------------------------------------
@pytest.mark.parametrize("spec, kind, fields", [
    ("sil", "sil", {}), ("simavr", "simavr", {}),
    ("serial:/dev/ttyUSB0", "serial", {"path": "/dev/ttyUSB0", "baud": 115200}),
    ("serial:/dev/ttyUSB0@57600", "serial", {"path": "/dev/ttyUSB0", "baud": 57600,
                                             "frame": "8N1"}),
    ("serial:/dev/ttyUSB0@250000:8E1", "serial", {"path": "/dev/ttyUSB0", "baud": 250000,
                                                  "frame": "8E1"}),
    ("serial:/dev/ttyUSB0:8e1", "serial", {"path": "/dev/ttyUSB0", "baud": 115200,
                                           "frame": "8E1"}),
    ("serial:/dev/ttyUSB0@9600:8N1", "serial", {"path": "/dev/ttyUSB0", "baud": 9600,
                                                "frame": "8N1"}),
    # by-path names hold colons: only a frame-shaped last part is a frame
    ("serial:/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0@57600:8E1", "serial",
     {"path": "/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0", "baud": 57600,
      "frame": "8E1"}),
    ("tcp:localhost:5000", "tcp", {"host": "localhost", "port": 5000}),
    ("tcp-listen:5000", "tcp-listen", {"host": "127.0.0.1", "port": 5000}),
    ("tcp-listen:0.0.0.0:5000", "tcp-listen", {"host": "0.0.0.0", "port": 5000}),
])
def test_link_spellings(spec, kind, fields):
    parsed = parse_link_spec(spec)
    assert parsed.kind == kind
    for k, v in fields.items():
        assert getattr(parsed, k) == v


@pytest.mark.parametrize("spec, words", [
    ("usb", ["'usb'", "expected one of"]), ("serial:", ["'serial:'"]),
    ("serial:/dev/x@fast", ["baud", "'fast'"]), ("tcp:5000", ["tcp:HOST:PORT"]),
    ("tcp:host:99999", ["port", "'99999'"]), ("tcp-listen:abc", ["port", "'abc'"]),
    ("udp:1:2", ["unknown kind", "'udp'"]),
    ("serial:/dev/ttyUSB0@115200:7E1", ["frame", "'7E1'", "8N1 or 8E1"]),
    ("serial:/dev/ttyUSB0@115200:8O1", ["frame", "'8O1'", "8N1 or 8E1"]),
])
def test_bad_link_spellings_say_what_is_expected(spec, words):
    with pytest.raises(LinkSpecError) as err:
        parse_link_spec(spec)
    for w in words:
        assert w in str(err.value)


# ---- sil ---------------------------------------------------------------------
def test_sil_exchange_with_a_child_process():
    with SilLink(FAKE) as link:
        assert_documented_answer(exchange(link))
        assert link.last_exchange().latency_s > 0
        # time stamp echoed verbatim, any number of steps
        for k in range(1, 50):
            ctrl = exchange(link, k * 0.05)
            assert ctrl.tt_text == protocol.format_number(k * 0.05)


def test_sil_missing_program_is_a_clear_error():
    link = SilLink(["build/nowhere/blackbox"])
    with pytest.raises(LinkError, match=r"sil: build/nowhere/blackbox not found.*make native"):
        link.open()


def test_sil_process_that_dies_is_a_link_error_with_its_exit_code():
    with SilLink(FAKE + ["--mode", "die:2"]) as link:
        exchange(link, 0.0)
        exchange(link, 0.05)
        link.send(data_at(0.1))
        with pytest.raises(LinkError, match=r"sil: .*exited with code 3"):
            link.receive(5.0)


def test_sil_silent_black_box_times_out_without_hanging():
    with SilLink(FAKE + ["--mode", "silent"]) as link:
        link.send(data_at(0.0))
        start = time.monotonic()
        assert link.receive(0.3) is None
        assert 0.25 < time.monotonic() - start < 2.0


def test_sil_garbage_is_counted_and_the_answer_still_arrives():
    with SilLink(FAKE + ["--mode", "garbage"]) as link:
        link.send(data_at(0.0))
        blocks = []
        while (b := link.receive(2.0)) is not None:
            blocks.append(b)
            if b.startswith(b"CTRL,0,"):
                break
        assert_documented_answer(protocol.parse_ctrl(blocks[-1]))
        assert link.counters.garbage_bytes == len(b"\x07\xffnoise!!")
        assert link.counters.too_long == 1


@pytest.mark.parametrize("terminator", ["nul", "semicolon", "cr", "lf"])
def test_sil_every_reply_terminator(terminator):
    with SilLink(FAKE + ["--terminator", terminator]) as link:
        assert_documented_answer(exchange(link))


# ---- tcp -------------------------------------------------------------------
def _serve_fake(tmp_path, *args) -> tuple[subprocess.Popen, int]:
    port_file = tmp_path / "port"
    proc = subprocess.Popen(FAKE + ["--tcp", "0", "--port-file", str(port_file),
                                    "--lifetime", "20", *args])
    deadline = time.monotonic() + 10
    while not port_file.exists():
        assert time.monotonic() < deadline, "fake black box did not start"
        assert proc.poll() is None
        time.sleep(0.02)
    return proc, int(port_file.read_text())


def test_tcp_connect_exchange_and_peer_closing(tmp_path):
    proc, port = _serve_fake(tmp_path, "--mode", "die:3")
    try:
        with TcpLink("127.0.0.1", port, connect_timeout_s=5) as link:
            for k in range(3):
                ctrl = exchange(link, k * 0.05)
                assert ctrl.tt_text == protocol.format_number(k * 0.05)
            link.send(data_at(1.0))
            with pytest.raises(LinkError, match=rf"tcp:127.0.0.1:{port}: .*closed"):
                link.receive(5.0)
    finally:
        proc.wait(timeout=10)


def test_tcp_connect_refused_names_the_link():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                       # nothing listens there now
    link = TcpLink("127.0.0.1", port, connect_timeout_s=0.3)
    start = time.monotonic()
    with pytest.raises(LinkError, match=rf"tcp:127.0.0.1:{port}: cannot connect within 0.3 s"):
        link.open()
    assert time.monotonic() - start < 3


def test_tcp_listen_accepts_a_black_box_on_localhost():
    link = TcpListenLink(0, accept_timeout_s=10)
    port = link.listen()
    assert link._server.getsockname()[0] == "127.0.0.1"
    proc = subprocess.Popen(FAKE + ["--connect", str(port), "--lifetime", "20"])
    try:
        link.open()
        assert link.name == f"tcp-listen:127.0.0.1:{port}"
        assert_documented_answer(exchange(link))
    finally:
        link.close()
        proc.wait(timeout=10)


def test_tcp_listen_without_a_black_box_times_out_clearly():
    link = TcpListenLink(0, accept_timeout_s=0.3)
    with pytest.raises(LinkError, match=r"tcp-listen:127.0.0.1:\d+: no black box connected within 0.3 s"):
        link.open()
    link.close()


# ---- serial over a pty pair ---------------------------------------------------
class PtyBlackBox:
    """The fake black box on the master side of a pty, in a thread."""

    def __init__(self, mode: str = "vertical") -> None:
        self.master, self.slave = os.openpty()
        self.path = os.ttyname(self.slave)
        self._stop = False
        self.thread = threading.Thread(target=self._run, args=(mode,), daemon=True)
        self.thread.start()

    def _read(self) -> bytes:
        import select
        while not self._stop:
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if ready:
                try:
                    return os.read(self.master, 4096)
                except OSError:
                    return b""
        return b""

    def _run(self, mode: str) -> None:
        fake_blackbox.serve(self._read, lambda b: os.write(self.master, b), mode, b"\r\n")

    def vanish(self) -> None:
        self._stop = True
        self.thread.join(timeout=5)
        os.close(self.master)
        os.close(self.slave)


def test_serial_over_a_pty():
    box = PtyBlackBox()
    try:
        link = SerialLink(box.path, 115200)
        assert link.settle_s == 0.0          # a pty has no bootloader to wait for
        with link:
            assert link.name == f"serial:{box.path}@115200"
            assert_documented_answer(exchange(link))
            assert_documented_answer(exchange(link, 0.05), ".05")
    finally:
        box.vanish()


def test_serial_port_that_vanishes_is_a_link_error():
    box = PtyBlackBox()
    link = SerialLink(box.path, 115200)
    link.open()
    try:
        exchange(link)
        box.vanish()
        with pytest.raises(LinkError, match=rf"serial:{box.path}@115200: the port went away"):
            link.send(data_at(0.05))
            link.receive(2.0)
    finally:
        link.close()


def _line_settings(fd: int) -> dict[str, bool]:
    """The tty's settings a pty keeps (not PARENB/PARODD: see below)."""
    iflag, _, cflag, _, _, _, _ = termios.tcgetattr(fd)
    return {"eight_bits": cflag & termios.CSIZE == termios.CS8,
            "two_stop": bool(cflag & termios.CSTOPB),
            "check_input": bool(iflag & termios.INPCK), "mark": bool(iflag & termios.PARMRK),
            "ignore_errors": bool(iflag & termios.IGNPAR), "strip": bool(iflag & termios.ISTRIP)}


# A pty passes bytes through and has no line: it cannot show that a UART
# sends parity bits or flags a damaged byte. Linux's pty driver even clears
# PARENB from c_cflag whatever is asked (it forces CS8 without parity), so
# on a pty only what pyserial was asked for and the tty's input flags
# (INPCK, PARMRK) can be checked; PARENB/PARODD need a real port.
def test_serial_8e1_opens_pyserial_with_even_parity():
    box = PtyBlackBox()
    try:
        link = make_link(f"serial:{box.path}@115200:8E1", LinkOptions())
        with link:
            assert link.name == f"serial:{box.path}@115200:8E1"
            asked = link.line_settings()
            assert (asked["bytesize"], asked["parity"], asked["stopbits"]) == (8, "E", 1)
            settings = _line_settings(box.slave)
            assert settings["check_input"] and settings["mark"]
            assert not settings["ignore_errors"] and not settings["strip"]
            assert settings["eight_bits"] and not settings["two_stop"]
            assert_documented_answer(exchange(link))
            assert link.parity_errors == 0
    finally:
        box.vanish()


def test_serial_8n1_leaves_parity_off():
    box = PtyBlackBox()
    try:
        with SerialLink(box.path, 115200) as link:
            asked = link.line_settings()
            assert (asked["bytesize"], asked["parity"], asked["stopbits"]) == (8, "N", 1)
            assert not _line_settings(box.slave)["check_input"]
            assert link.frame == "8N1" and link.parity_errors == 0
    finally:
        box.vanish()


def test_serial_refuses_a_frame_it_does_not_offer():
    with pytest.raises(LinkError, match=r"frame '7E1' is not offered"):
        SerialLink("/dev/ttyUSB0", 115200, frame="7E1")


# termios(3), PARMRK: a byte with a parity or framing error is read as
# \377 \0 BYTE, a real \377 as \377 \377.
@pytest.mark.parametrize("chunks, want, errors", [
    ([b"CTRL,1,2"], b"CTRL,1,2", 0),
    ([b"CTRL,1\xff\x00" + b"5,2"], b"CTRL,1\xff,2", 1),
    ([b"A\xff\xffB"], b"A\xffB", 0),
    ([b"CTRL,1\xff", b"\x00", b"5,2"], b"CTRL,1\xff,2", 1),   # a mark split across reads
    ([b"\xff\x00;\xff\x00\x00"], b"\xff\xff", 2),              # terminators damaged too
])
def test_parity_marks_become_a_byte_no_ctrl_accepts(chunks, want, errors):
    unmarker = ParityUnmarker()
    got = b"".join(unmarker.feed(c) for c in chunks)
    assert got == want and unmarker.errors == errors
    if errors:
        with pytest.raises(protocol.ProtocolError):
            protocol.parse_ctrl(got + b",3,4,5,0,0,1")


def test_serial_port_that_does_not_exist():
    with pytest.raises(LinkError, match=r"serial:/dev/ttyNOPE9@9600: cannot open"):
        SerialLink("/dev/ttyNOPE9", 9600).open()


# ---- network impairment -----------------------------------------------------------
def _netem_trial(config: NetemConfig, steps: int) -> tuple[list[bool], NetemLink]:
    """Which exchanges got through; each waits until its reply is either
    delivered or lost, so the draws come in the same order every time."""
    link = NetemLink(SilLink(FAKE), config)
    answered = []
    link.open()
    try:
        for k in range(steps):
            lost_before = link.counters.lost_up + link.counters.lost_down
            link.send(data_at(k * 0.05))
            got = False
            deadline = time.monotonic() + 5
            while link.counters.lost_up + link.counters.lost_down == lost_before:
                assert time.monotonic() < deadline, "reply neither delivered nor lost"
                if link.receive(0.01) is not None:
                    got = True
                    break
            answered.append(got)
    finally:
        link.close()
    return answered, link


def test_netem_loss_is_reproducible_with_a_seed():
    cfg = NetemConfig(loss=0.3, seed=7)
    a, link_a = _netem_trial(cfg, 30)
    b, link_b = _netem_trial(cfg, 30)
    assert a == b
    lost = link_a.counters.lost_up + link_a.counters.lost_down
    assert 0 < lost < 30 and a.count(False) == lost
    c, _ = _netem_trial(NetemConfig(loss=0.3, seed=8), 30)
    assert c != a


def test_netem_delay_and_jitter_bound_the_latency():
    delay, jitter = 0.02, 0.005
    link = NetemLink(SilLink(FAKE), NetemConfig(delay_s=delay, jitter_s=jitter, seed=1))
    link.open()
    try:
        for k in range(10):
            start = time.perf_counter()
            link.send(data_at(k * 0.05))
            block = link.receive(2.0)
            wall = time.perf_counter() - start
            assert block is not None
            latency = link.last_exchange().latency_s
            # two crossings, each delay +- jitter, on top of the box's own
            # time (the link underneath measured it): exact, whatever the
            # machine's load, which only the wall time's upper end shows
            added = latency - link.inner.last_exchange().latency_s
            assert 2 * (delay - jitter) - 1e-9 <= added <= 2 * (delay + jitter) + 1e-9
            assert wall >= 2 * (delay - jitter)
    finally:
        link.close()
    assert "over net" in link.name and "delay 20 ms" in link.name


def test_netem_config_rejects_nonsense():
    with pytest.raises(ValueError, match="probability"):
        NetemConfig(loss=1.5)
    with pytest.raises(ValueError, match=">= 0"):
        NetemConfig(delay_s=-1)


def test_make_link_wraps_in_netem_only_when_asked():
    assert isinstance(make_link("sil", LinkOptions(blackbox=FAKE)), SilLink)
    wrapped = make_link("sil", LinkOptions(blackbox=FAKE, net=NetemConfig(delay_s=0.001)))
    assert isinstance(wrapped, NetemLink)
