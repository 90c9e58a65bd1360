"""Links to a black box: sil, inprocess, simavr, serial, tcp, tcp-listen, and
the network impairment wrapper. All implement transports.base.Link.

make_link("serial:/dev/ttyUSB0@115200", LinkOptions()) builds a link from the
spelling the CLI takes (see LINK_SPECS). `sil:launcher` and `simavr:launcher`
(or LinkOptions(app="launcher")) pick the launcher application's binaries,
`sil:satellite` and `simavr:satellite` the satellite's
(`inprocess[:APP]`: the same firmware as a shared library in this process);
LinkOptions(plant=True) builds sil, inprocess and simavr in plant mode (one plant_step
per physics step, transports.base.PlantLink); serial and tcp never are."""
from __future__ import annotations

from dataclasses import dataclass, field
import importlib
import re
from typing import Any, Callable, Sequence

from .base import (ActuatorReadback, Exchange, Link, LinkError, PlantLink, SensorSample,
                   supports_plant)
from .netem import NetemConfig, NetemLink

LINK_SPECS = ("sil[:APP]", "inprocess[:APP]", "simavr[:APP]", "serial:PORT[@BAUD][:8N1|:8E1]", "tcp:HOST:PORT",
              "tcp-listen:PORT", "tcp-listen:HOST:PORT")
# The firmware applications a build can carry (docs/physical-loop.md,
# "Builds of the firmware"); the first is the default.
APPS = ("guidance", "launcher", "satellite")
# The links that run moonloop's own firmware, spelled KIND[:APP].
FIRMWARE_KINDS = ("sil", "inprocess", "simavr")
# Serial frames the firmware builds offer (docs/hardware.md): 8 data bits,
# no parity or even parity, 1 stop bit; the first is the default.
SERIAL_FRAMES = ("8N1", "8E1")


class LinkSpecError(ValueError):
    """A link spelled wrong; the message shows the accepted spellings."""


@dataclass(frozen=True)
class LinkSpec:
    kind: str                 # sil, inprocess, simavr, serial, tcp, tcp-listen
    host: str = ""
    port: int = 0
    path: str = ""            # serial device
    baud: int = 0
    frame: str = ""           # serial: one of SERIAL_FRAMES
    app: str = ""             # FIRMWARE_KINDS: "guidance" or "launcher"; "" = not given


def _port_number(text: str, spec: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise LinkSpecError(f"link {spec!r}: port {text!r} is not a number "
                            "0..65535")
    return int(text)


_FRAME_SHAPE = re.compile(r"[5-9][NEOMSneoms][12]")


def _serial_spec(rest: str, spec: str, accepted: str) -> LinkSpec:
    """PORT[@BAUD][:FRAME]. A port may hold colons (/dev/serial/by-path/
    names do): only a last part shaped like a frame (8N1, 7E2...) is one."""
    frame = SERIAL_FRAMES[0]
    head, colon, tail = rest.rpartition(":")
    if colon and _FRAME_SHAPE.fullmatch(tail):
        if tail.upper() not in SERIAL_FRAMES:
            raise LinkSpecError(f"link {spec!r}: frame {tail!r} is not offered; "
                                "expected " + " or ".join(SERIAL_FRAMES))
        frame, rest = tail.upper(), head
    path, at, baud = rest.partition("@")
    if not path:
        raise LinkSpecError(f"link {spec!r}: no port ({accepted})")
    if at and not (baud.isdigit() and int(baud) > 0):
        raise LinkSpecError(f"link {spec!r}: baud {baud!r} is not a "
                            "positive number")
    return LinkSpec("serial", path=path, baud=int(baud) if at else 115200, frame=frame)


def parse_link_spec(spec: str) -> LinkSpec:
    """'sil[:APP]', 'inprocess[:APP]', 'simavr[:APP]', 'serial:PORT[@BAUD][:FRAME]',
    'tcp:HOST:PORT', 'tcp-listen:[HOST:]PORT'."""
    accepted = "expected one of " + ", ".join(LINK_SPECS)
    if spec in FIRMWARE_KINDS:
        return LinkSpec(spec)
    kind, sep, rest = spec.partition(":")
    if kind in FIRMWARE_KINDS and sep:
        if rest not in APPS:
            raise LinkSpecError(f"link {spec!r}: unknown application {rest!r}; "
                                f"expected {kind}:" + f" or {kind}:".join(APPS))
        return LinkSpec(kind, app=rest)
    if not sep or not rest:
        raise LinkSpecError(f"link {spec!r}: {accepted}")
    if kind == "serial":
        return _serial_spec(rest, spec, accepted)
    if kind == "tcp":
        host, colon, port = rest.rpartition(":")
        if not colon or not host:
            raise LinkSpecError(f"link {spec!r}: expected tcp:HOST:PORT")
        return LinkSpec("tcp", host=host, port=_port_number(port, spec))
    if kind == "tcp-listen":
        host, _, port = rest.rpartition(":")
        return LinkSpec("tcp-listen", host=host or "127.0.0.1",
                        port=_port_number(port, spec))
    raise LinkSpecError(f"link {spec!r}: unknown kind {kind!r}; {accepted}")


@dataclass
class LinkOptions:
    """What the CLI can tune per link kind (defaults suit `make run`)."""
    blackbox: Sequence[str] | None = None     # sil: program and arguments
    # sil: feed the simulator's sensor samples as SENS lines (--sensors fd:N).
    # Off by default: the firmware computes CTRL from DATA alone and reads its
    # sensors after replying, so they show only in DIAG; each line costs a
    # pipe write and a wake-up of the black box per step.
    sil_sensors: bool = False
    # sil: how long the box polls its input before it sleeps (--spin-us;
    # None: the box's default, 300 us). 0 where several runs share the
    # cores (a campaign's workers): a polling box takes a core from another
    # run's host, and a pool of two ran slower than one run at a time.
    sil_spin_us: int | None = None
    simavr: dict[str, Any] = field(default_factory=dict)  # simavr.BoardConfig fields
    settle_s: float | None = None             # serial: wait after opening (board reset)
    connect_timeout_s: float = 10.0           # tcp
    accept_timeout_s: float = 60.0            # tcp-listen
    on_listening: Callable[[str, int], None] | None = None
    net: NetemConfig | None = None
    # inprocess: the shared library (default build/native/libblackbox-APP.so)
    library: str | None = None
    # sil, inprocess, simavr: which firmware application ("guidance",
    # "launcher", "satellite"); None
    # = the spec's, else guidance. An explicit blackbox / simavr["elf"] wins.
    app: str | None = None
    # sil, inprocess, simavr: plant mode, the box on the host's physics clock.
    plant: bool = False


def _app(parsed: LinkSpec, options: LinkOptions, spec: str) -> str:
    """The application the spec and the options ask for (they must agree)."""
    if options.app is not None and options.app not in APPS:
        raise LinkSpecError(f"application {options.app!r}: expected one of "
                            + ", ".join(APPS))
    if parsed.app and options.app and parsed.app != options.app:
        raise LinkSpecError(f"link {spec!r} asks for the {parsed.app} application "
                            f"but the options ask for {options.app}")
    return parsed.app or options.app or APPS[0]


def _sil_link(app: str, options: LinkOptions) -> Link:
    from .sil import DEFAULT_BLACKBOX, LAUNCHER_BLACKBOX, SATELLITE_BLACKBOX, SilLink
    program = {"launcher": LAUNCHER_BLACKBOX,
               "satellite": SATELLITE_BLACKBOX}.get(app, DEFAULT_BLACKBOX)
    command = list(options.blackbox or [str(program)])
    if options.sil_spin_us is not None and not options.blackbox:
        command += ["--spin-us", str(int(options.sil_spin_us))]
    return SilLink(command, sensors=options.sil_sensors, plant=options.plant)


def _inprocess_link(app: str, options: LinkOptions) -> Link:
    """The firmware as a shared library in this process (transports/inprocess.py);
    sil_sensors feeds its sensors as on sil."""
    from .inprocess import InProcessLink
    return InProcessLink(app, library=options.library, sensors=options.sil_sensors,
                         plant=options.plant)


def _simavr_link(app: str, options: LinkOptions) -> Link:
    """transports/simavr.py's SimavrLink (the simavr-board engineer's), with
    the board options the CLI took (elf, moonbox, mcu, freq_hz, ...)."""
    try:
        module = importlib.import_module(".simavr", __name__)
    except ImportError as e:
        raise LinkError(f"simavr: the simavr link is not available ({e})") from None
    board = dict(options.simavr)
    if app == "launcher":
        board.setdefault("elf", module.LAUNCHER_ELF)
    elif app == "satellite":
        board.setdefault("elf", module.SATELLITE_ELF)
    try:
        config = module.BoardConfig(**board)
    except TypeError as e:
        raise LinkError(f"simavr: bad board option ({e})") from None
    return module.SimavrLink(config=config, plant=options.plant)


def make_link(spec: str, options: LinkOptions | None = None) -> Link:
    """The link a CLI spelling names, wrapped in the network emulation when
    options.net asks for it. Not opened yet."""
    options = options or LinkOptions()
    parsed = parse_link_spec(spec)
    link: Link
    if parsed.kind == "sil":
        link = _sil_link(_app(parsed, options, spec), options)
    elif parsed.kind == "inprocess":
        link = _inprocess_link(_app(parsed, options, spec), options)
    elif parsed.kind == "simavr":
        link = _simavr_link(_app(parsed, options, spec), options)
    elif parsed.kind == "serial":
        from .serialport import SerialLink
        link = SerialLink(parsed.path, parsed.baud, settle_s=options.settle_s,
                          frame=parsed.frame)
    elif parsed.kind == "tcp":
        from .tcp import TcpLink
        link = TcpLink(parsed.host, parsed.port, options.connect_timeout_s)
    else:
        from .tcp import TcpListenLink
        link = TcpListenLink(parsed.port, parsed.host, options.accept_timeout_s,
                             on_listening=options.on_listening)
    if options.net is not None and options.net.active:
        link = NetemLink(link, options.net)
    return link


__all__ = ["APPS", "FIRMWARE_KINDS", "ActuatorReadback", "Exchange", "Link", "LinkError", "LinkOptions",
           "LinkSpec", "LinkSpecError", "LINK_SPECS", "NetemConfig", "NetemLink",
           "PlantLink", "SensorSample", "make_link", "parse_link_spec", "supports_plant"]
