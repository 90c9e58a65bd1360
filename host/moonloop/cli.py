"""`moonloop`: run a mission against a black box, replay a transcript, draw a
run's plots, analyze. A thin shell over the library (session, replay,
reports, analysis); every user error is one line on stderr and a non-zero
exit status, never a traceback.

Exit status: 0 done; 1 replay found differences; 2 bad input (mission,
option, file); 3 the run stopped early (link lost, black box not answering);
4 the run ended otherwise than `run --expect` said.
"""
from __future__ import annotations

import argparse
import logging
import pathlib
import sys
from typing import Any, Sequence

EXIT_OK, EXIT_DIFFERENT, EXIT_BAD_INPUT, EXIT_ABORTED, EXIT_UNEXPECTED = 0, 1, 2, 3, 4
TERMINATORS = {"nul": b"\x00", "semicolon": b";", "cr": b"\r", "lf": b"\n",
               "crlf": b"\r\n"}


class UserError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


def _common() -> argparse.ArgumentParser:
    """Options taken before or after the sub-command (`moonloop run -v ...`).
    SUPPRESS: a sub-command that does not see -v leaves the main one's value."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="debug logging")
    return common


# ---- shared options ---------------------------------------------------------------
def _add_link_options(p: argparse.ArgumentParser, required: bool = True) -> None:
    g = p.add_argument_group("link")
    g.add_argument("--link", required=required, metavar="LINK",
                   help="sil | inprocess | simavr | serial:PORT[@BAUD][:8E1] | tcp:HOST:PORT | "
                        "tcp-listen:[HOST:]PORT (listens on 127.0.0.1 unless HOST is given)")
    g.add_argument("--blackbox", metavar="PROGRAM", default=None,
                   help="sil: the black box program (default build/native/blackbox); "
                        "arguments may follow, separated by spaces")
    g.add_argument("--sil-sensors", action="store_true",
                   help="sil, inprocess: feed the simulated gyro and accelerometer values to "
                        "the black box (its --sensors fd:N); they show in its DIAG")
    g.add_argument("--elf", metavar="FILE", default=None,
                   help="simavr: the firmware ELF (default build/avr/blackbox.elf)")
    g.add_argument("--moonbox", metavar="PROGRAM", default=None,
                   help="simavr: the board program (default build/hil/moonbox)")
    g.add_argument("--mcu", metavar="MCU", default=None,
                   help="simavr: atmega328p (default) or atmega168")
    g.add_argument("--freq", type=int, metavar="HZ", default=None,
                   help="simavr: the MCU clock (default 16000000)")
    g.add_argument("--terminator", choices=sorted(TERMINATORS), default=None,
                   help="what ends each block sent (run: default nul, as Moon2.0; "
                        "replay: default as recorded)")
    g.add_argument("--timeout", type=float, metavar="S", default=None,
                   help="seconds to wait for each CTRL (default: the mission's [link] timeout_s)")
    g.add_argument("--retries", type=int, metavar="N", default=None,
                   help="resends of the same DATA after a time-out before the run stops "
                        "(default: the mission's [link] retries)")
    g.add_argument("--settle", type=float, metavar="S", default=None,
                   help="serial: wait after opening the port for the board's reset "
                        "(default 2 s, 0 for a pty)")
    g.add_argument("--connect-timeout", type=float, metavar="S", default=10.0,
                   help="tcp: how long to keep trying to connect (default 10 s)")
    g.add_argument("--accept-timeout", type=float, metavar="S", default=60.0,
                   help="tcp-listen: how long to wait for the black box to connect (default 60 s)")
    n = p.add_argument_group("network on the loop (reproducible)")
    n.add_argument("--net-delay", type=float, metavar="MS", default=0.0,
                   help="one-way delay of each block, ms")
    n.add_argument("--net-jitter", type=float, metavar="MS", default=0.0,
                   help="uniform jitter added to the delay, +- ms")
    n.add_argument("--net-loss", type=float, metavar="P", default=0.0,
                   help="probability that a block is lost, each way (0..1)")
    n.add_argument("--net-seed", type=int, metavar="N", default=0,
                   help="seed of the delay and loss draws (default 0)")


def _add_clock_options(g: Any) -> None:
    g.add_argument("--clock", choices=("lockstep", "deadline"), default=None,
                   help="lockstep: the simulator waits for every CTRL (default; the "
                        "mission's [clock] mode); deadline: it flies on, each CTRL applies at "
                        "the simulated time it arrives, late and lost ones hold the last "
                        "command (docs/host.md, \"Clocks\")")
    g.add_argument("--deadline", type=float, metavar="MS", default=None,
                   help="deadline clock: a CTRL later than this is late (default one TimeStep)")
    g.add_argument("--late", choices=("apply", "drop"), default=None,
                   help="deadline clock: a late CTRL applies on arrival (default) or is dropped")


def _clock_settings(args: argparse.Namespace, mission: Any) -> Any:
    """The mission's [clock], with what the command line changes."""
    from .clock import ClockError, ClockSettings
    base = getattr(mission, "clock", None) or ClockSettings()
    try:
        return ClockSettings(
            args.clock or base.mode,
            args.deadline / 1e3 if args.deadline is not None else base.deadline_s,
            args.late or base.late)
    except ClockError as e:
        raise UserError(str(e)) from None


def _stages_the_box_takes(mission: Any, kind: str) -> None:
    """moonloop's firmware drops an INIT with more stages than it holds and
    would fly the default guidance: refuse such a mission on the links that
    run it. Elsewhere the box may be another; the INIT check asks it."""
    from .protocol import FIRMWARE_MAX_STAGES
    n = len(mission.init.stages)
    if kind in ("sil", "inprocess", "simavr") and n > FIRMWARE_MAX_STAGES:
        raise UserError(f"mission: INIT has {n} stages; moonloop's firmware takes at most "
                        f"{FIRMWARE_MAX_STAGES} (it would drop the INIT and fly without it)")


def _six_dof(args: argparse.Namespace, mission: Any) -> bool:
    """Fly the rigid-body launcher? The mission's [rigid] table says so,
    unless --model 3dof asks for the point mass."""
    model = getattr(args, "model", "auto")
    has_rigid = getattr(mission, "rigid", None) is not None
    if model == "6dof" and not has_rigid:
        raise UserError("--model 6dof: the mission has no [rigid] table (the vehicle's "
                        "geometry, nozzles and sensors; see docs/models.md)")
    return has_rigid and model != "3dof"


def _satellite(args: argparse.Namespace, mission: Any) -> bool:
    """Fly the satellite in orbit? The mission's [satellite] table says so."""
    model = getattr(args, "model", "auto")
    has = getattr(mission, "satellite", None) is not None
    if model == "satellite" and not has:
        raise UserError("--model satellite: the mission has no [satellite] table "
                        "(see docs/satellite.md)")
    if getattr(args, "from_run", None) and not (has and model in ("auto", "satellite")):
        raise UserError("--from: only a satellite mission (a [satellite] table) starts "
                        "from a launch run")
    return has and model in ("auto", "satellite")


def _build_satellite(mission: Any, args: argparse.Namespace) -> tuple[Any, Any]:
    """(mission, plant): from the mission's elements, or --from a launch run."""
    from .sim.satellite import SatellitePlant, StartError, start_from_run
    start = None
    try:
        if args.from_run:
            mission, start = start_from_run(pathlib.Path(args.from_run), mission)
        return mission, SatellitePlant(mission, end_time=args.duration, start=start)
    except (StartError, ValueError) as e:
        raise UserError(f"mission: {e}") from None


def _build_simulator(mission: Any, six_dof: bool, end_time: float | None) -> Any:
    from .flight import FlightError, build_simulator
    try:
        return build_simulator(mission, six_dof, end_time)
    except FlightError as e:
        raise UserError(str(e)) from None


def _link_options(args: argparse.Namespace, quiet: bool, six_dof: bool = False,
                  app: str | None = None) -> Any:
    from .transports import LinkOptions, NetemConfig
    try:
        net = NetemConfig(args.net_delay / 1e3, args.net_jitter / 1e3,
                          args.net_loss, args.net_seed)
    except ValueError as e:
        raise UserError(str(e)) from None
    simavr: dict[str, Any] = {}
    if args.elf:
        simavr["elf"] = pathlib.Path(args.elf)
    if args.moonbox:
        simavr["moonbox"] = pathlib.Path(args.moonbox)
    if args.mcu:
        simavr["mcu"] = args.mcu
    if args.freq:
        simavr["freq_hz"] = args.freq

    def announce(host: str, port: int) -> None:
        if not quiet:
            print(f"waiting for a black box to connect to {host}:{port} "
                  f"(up to {args.accept_timeout:g} s)", file=sys.stderr, flush=True)
    return LinkOptions(blackbox=args.blackbox.split() if args.blackbox else None,
                       sil_sensors=args.sil_sensors, simavr=simavr, settle_s=args.settle,
                       connect_timeout_s=args.connect_timeout,
                       accept_timeout_s=args.accept_timeout,
                       on_listening=announce, net=net, plant=six_dof,
                       # the 6-DOF vehicle flies the vector-control firmware
                       # unless the link names an application (sil:guidance)
                       app=app if app is not None else (
                           "launcher" if six_dof and args.link in ("sil", "inprocess", "simavr")
                           else None))


def _make_link(args: argparse.Namespace, quiet: bool, six_dof: bool = False,
               satellite: bool = False) -> Any:
    from .transports import LinkSpecError, make_link
    # the satellite flies the satellite firmware unless the link names one
    # (sil:satellite) or --blackbox gives the program
    app = ("satellite" if satellite and args.link in ("sil", "inprocess", "simavr") and not args.blackbox
           else None)
    try:
        return make_link(args.link, _link_options(args, quiet, six_dof or satellite, app))
    except LinkSpecError as e:
        raise UserError(str(e)) from None


def _positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise UserError(f"{name} must be > 0, got {value:g}")


def _timeout(value: float | None) -> None:
    from .mission import TIMEOUT_RANGE_S, out_of_range
    _positive("--timeout", value)
    if value is not None and out_of_range(value, TIMEOUT_RANGE_S):
        raise UserError(f"--timeout must be within {TIMEOUT_RANGE_S[0]:g}.."
                        f"{TIMEOUT_RANGE_S[1]:g} s, got {value:g}")


def _run_id(value: str | None) -> None:
    from .reports import ReportError, check_run_id
    try:
        check_run_id(value)
    except ReportError as e:
        raise UserError(str(e)) from None


def _serial_port(link: str) -> None:
    """A serial port that is not there is bad input, found before the run
    folder is made (pyserial would only say so when the run opens it)."""
    from .transports import LinkSpecError, parse_link_spec
    try:
        spec = parse_link_spec(link)
    except LinkSpecError as e:
        raise UserError(str(e)) from None
    if spec.kind == "serial" and not spec.path.startswith(("rfc2217:", "socket:", "loop:")) \
            and not pathlib.Path(spec.path).exists():
        raise UserError(f"link {link!r}: no serial port {spec.path}")


# ---- run --------------------------------------------------------------------------
def _add_run(sub: Any) -> None:
    p = sub.add_parser(
        "run", parents=[_common()], help="fly a mission against a black box over a link",
        description="Fly MISSION (a TOML file, a file holding an INIT line, or an "
                    "\"INIT,...\" string) against a black box. Writes "
                    "OUT/<run-id>/: transcript.txt, states.csv, summary.json and plots.")
    p.add_argument("mission", nargs="?", metavar="MISSION",
                   help="missions/NAME.toml, a file with an INIT line, or \"INIT,...\"")
    p.add_argument("--init", metavar="INIT", default=None,
                   help="the mission as an INIT line (instead of MISSION)")
    _add_link_options(p)
    r = p.add_argument_group("run")
    r.add_argument("--duration", type=float, metavar="S", default=None,
                   help="end the run after S simulated seconds")
    r.add_argument("--model", choices=("auto", "3dof", "6dof", "satellite"), default="auto",
                   help="the vehicle model: 6dof, the rigid body flown by the box's own "
                        "valves (a mission with a [rigid] table, the launcher firmware on "
                        "sil/simavr); 3dof, the point mass that points where CTRL says; "
                        "satellite, the satellite in orbit on its coils (a [satellite] "
                        "table, the satellite firmware); auto (default): satellite when "
                        "the mission has [satellite], else 6dof when it has [rigid]")
    r.add_argument("--from", dest="from_run", metavar="RUN", default=None,
                   help="a satellite mission: start from the final state of the launch "
                        "run out/RUN (its folder)")
    r.add_argument("--out", metavar="DIR", default="out",
                   help="folder for the run's folder (default out)")
    r.add_argument("--run-id", metavar="ID", default=None,
                   help="name of the run's folder (default MISSION-LINK-UTCTIME)")
    r.add_argument("--realtime", action="store_true",
                   help="pace steps to the wall clock (real boards); default: as fast as the link allows")
    _add_clock_options(r)
    r.add_argument("--no-plots", action="store_true", help="do not draw PNG plots")
    r.add_argument("--diag", action=argparse.BooleanOptionalAction, default=None,
                   help="ask the black box for its DIAG counters at the end; a box "
                        "that no longer holds INIT then fails the run (default: on)")
    r.add_argument("--init-check", action=argparse.BooleanOptionalAction, default=True,
                   help="after INIT, ask DIAG whether the box accepted it and resend it "
                        "when not; a box that does not answer DIAG is warned about "
                        "(default: on)")
    r.add_argument("--quiet", action="store_true",
                   help="no progress bar and no summary; errors only")
    r.add_argument("--expect", metavar="OUTCOME", choices=_outcomes(), default=None,
                   help="exit status 4 unless the run ends so (" + "|".join(_outcomes())
                        + "), for scripts")
    p.set_defaults(func=_cmd_run)


def _outcomes() -> tuple[str, ...]:
    # simulator.OUTCOMES, without importing numpy for --help
    return ("orbit", "landed", "crashed", "duration", "time-limit", "no-liftoff",
            "orbits", "reentry", "diverged")


def _load_mission(args: argparse.Namespace) -> Any:
    from .mission import MissionError, load_mission
    if args.mission and args.init:
        raise UserError("give either MISSION or --init, not both")
    source = args.init or args.mission
    if not source:
        raise UserError("no mission: give MISSION (a TOML file, a file with an INIT line, "
                        "or \"INIT,...\") or --init")
    try:
        return load_mission(source if source.lstrip().startswith("INIT")
                            else pathlib.Path(source))
    except MissionError as e:
        raise UserError(f"mission: {e}") from None
    except OSError as e:
        raise UserError(f"mission {source}: {e.strerror}") from None


def _progress_factory(quiet: bool) -> Any:
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    def make(total: float | None) -> Any:
        fmt = ("{desc} {n:.0f}/{total:.0f} s {bar} {elapsed}<{remaining}" if total
               else "{desc} {n:.0f} s, {elapsed} wall")
        bar = tqdm(total=total, unit="s", desc="simulated", mininterval=0.5,
                   leave=False, file=sys.stderr, bar_format=fmt)

        class Progress:
            def __call__(self, t: float) -> None:
                bar.update(max(0.0, min(t, total or t) - bar.n))

            def close(self) -> None:
                bar.close()
        return Progress()
    return make


def _cmd_run(args: argparse.Namespace) -> int:
    from .runner import RunOptions
    from .session import SessionConfig, run_session, short_report
    from .transports.base import LinkError
    _positive("--duration", args.duration)
    _timeout(args.timeout)
    _run_id(args.run_id)
    if args.retries is not None and args.retries < 0:
        raise UserError(f"--retries must be >= 0, got {args.retries}")
    mission = _load_mission(args)
    _serial_port(args.link)
    satellite = _satellite(args, mission)
    six_dof = not satellite and _six_dof(args, mission)
    if satellite:
        mission, sim = _build_satellite(mission, args)
    link = _make_link(args, args.quiet, six_dof, satellite)
    kind = args.link.split(":")[0]
    _stages_the_box_takes(mission, kind)
    # DIAG at the end tells whether the box still held INIT; a box that does
    # not answer it costs one short wait.
    diag = args.diag if args.diag is not None else True
    options = RunOptions(
        timeout_s=args.timeout if args.timeout is not None else mission.timeout_s,
        retries=args.retries if args.retries is not None else mission.retries,
        terminator=TERMINATORS[args.terminator or "nul"], realtime=args.realtime,
        diag=diag, check_init=args.init_check, clock=_clock_settings(args, mission))
    if not satellite:
        sim = _build_simulator(mission, six_dof, args.duration)
    config = SessionConfig(out_dir=pathlib.Path(args.out), run_id=args.run_id,
                           duration_s=args.duration, plots=not args.no_plots,
                           options=options,
                           progress_factory=_progress_factory(args.quiet))
    from .reports import ReportError
    try:
        result = run_session(mission, sim, link, config)
    except ReportError as e:
        raise UserError(str(e)) from None
    except LinkError as e:         # raised before the loop (e.g. while opening)
        print(f"moonloop run: {e}", file=sys.stderr)
        return EXIT_ABORTED
    if not args.quiet:
        print("\n".join(short_report(result.summary, result.run_dir)))
    if result.aborted:
        print(f"moonloop run: stopped early: {result.aborted} "
              f"(everything up to then is in {result.run_dir}/)", file=sys.stderr)
        return EXIT_ABORTED
    outcome = result.summary.get("outcome")
    if args.expect and outcome != args.expect:
        print(f"moonloop run: expected {args.expect}, the run ended {outcome}",
              file=sys.stderr)
        return EXIT_UNEXPECTED
    return EXIT_OK


# ---- replay -----------------------------------------------------------------------
def _add_replay(sub: Any) -> None:
    p = sub.add_parser(
        "replay", parents=[_common()], help="send a transcript's DATA to a black box and report differing CTRLs",
        description="Send the INIT and DATA blocks of TRANSCRIPT (a run's transcript.txt) "
                    "to a black box, in order, and report every CTRL that differs from "
                    "the recorded one. Exit status 1 if any differs.")
    p.add_argument("transcript", metavar="TRANSCRIPT", help="a run's transcript.txt")
    _add_link_options(p)
    p.add_argument("--ulps", type=float, default=None, metavar="N",
                   help="float32 ulps a CTRL number may differ by and count equal: Rt in "
                        "its own ulps, (Ut,Vt,Wt) in those of its largest component; St "
                        "and Nt exact (default 4, the AVR's libm against the host's; 0: exact)")
    p.add_argument("--tolerance", type=float, default=0.0, metavar="X",
                   help="an absolute difference also counted equal (default 0)")
    p.add_argument("--max-report", type=int, default=20, metavar="N",
                   help="differences printed in full (default 20)")
    p.add_argument("--quiet", action="store_true", help="only the final count")
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args: argparse.Namespace) -> int:
    from .replay import ReplayError, replay
    from .transcript import TranscriptError
    from .transports.base import LinkError
    _timeout(args.timeout)
    if not args.tolerance >= 0:
        raise UserError(f"--tolerance must be >= 0, got {args.tolerance:g}")
    if args.ulps is not None and not args.ulps >= 0:
        raise UserError(f"--ulps must be >= 0, got {args.ulps:g}")
    link = _make_link(args, args.quiet)
    try:
        result = replay(pathlib.Path(args.transcript), link,
                        timeout_s=args.timeout or 2.0, tolerance=args.tolerance,
                        **({} if args.ulps is None else {"ulps": args.ulps}),
                        terminator=TERMINATORS[args.terminator] if args.terminator else None)
    except (TranscriptError, ReplayError) as e:
        raise UserError(str(e)) from None
    except LinkError as e:
        print(f"moonloop replay: {e}", file=sys.stderr)
        return EXIT_ABORTED
    if not args.quiet:
        for line in result.report_lines(args.max_report):
            print(line)
    print(f"replay over {link.name}: {result.compared} CTRL compared, "
          f"{len(result.differences)} differ")
    if result.aborted:
        print(f"moonloop replay: stopped early: {result.aborted}", file=sys.stderr)
        return EXIT_ABORTED
    return EXIT_DIFFERENT if result.differences else EXIT_OK


# ---- plot -----------------------------------------------------------------------
def _add_plot(sub: Any) -> None:
    p = sub.add_parser("plot", parents=[_common()], help="draw (or redraw) a run folder's PNG plots",
                       description="Draw flight.png and ground_track.png from RUN_DIR/states.csv "
                                   "(also for a run that was killed half way).")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args: argparse.Namespace) -> int:
    from .reports import ReportError, plot_run
    run_dir = pathlib.Path(args.run_dir)
    if not (run_dir / "states.csv").is_file():
        raise UserError(f"{run_dir}: no states.csv (not a run folder)")
    try:
        written = plot_run(run_dir)
    except ReportError as e:
        raise UserError(str(e)) from None
    for path in written:
        print(path)
    return EXIT_OK


# ---- study ------------------------------------------------------------------------
def _add_study(sub: Any) -> None:
    p = sub.add_parser("study", parents=[_common()], help="fly a mission once per case of a sweep",
                       description="Studies that fly a mission many times.")
    studies = p.add_subparsers(dest="study", metavar="STUDY", required=True)
    s = studies.add_parser(
        "link", parents=[_common()], help="what the link's delay, loss and jitter do to the control",
        description="Fly MISSION once per combination of --delay, --loss and --jitter, under "
                    "the deadline clock with the network in simulated time (docs/host.md, "
                    "\"The link study\"). Writes OUT/<study-id>/: study.csv, study.md, "
                    "study.png and each case's run folder.")
    s.add_argument("mission", metavar="MISSION", help="missions/NAME.toml")
    s.add_argument("--delay", default="0,20,50,100,200", metavar="MS,...",
                   help="one-way network delays, ms (default 0,20,50,100,200)")
    s.add_argument("--loss", default="0", metavar="P,...",
                   help="block loss probabilities, each way (default 0)")
    s.add_argument("--jitter", default="0", metavar="MS,...",
                   help="uniform jitter, +- ms (default 0)")
    s.add_argument("--seed", type=int, default=1, metavar="N",
                   help="netem's seed, the same for every case (default 1)")
    s.add_argument("--link", default="sil", metavar="LINK",
                   help="sil (default) or simavr: the box under the network")
    s.add_argument("--model", choices=("auto", "3dof", "6dof"), default="auto",
                   help="as for run")
    s.add_argument("--duration", type=float, metavar="S", default=None,
                   help="end each run after S simulated seconds")
    s.add_argument("--deadline", type=float, metavar="MS", default=None,
                   help="a CTRL later than this is late (default one TimeStep)")
    s.add_argument("--late", choices=("apply", "drop"), default="apply",
                   help="a late CTRL applies on arrival (default) or is dropped")
    s.add_argument("--timeout", type=float, metavar="S", default=None,
                   help="wall seconds to wait for a CTRL that went out (default: the mission's)")
    s.add_argument("--out", metavar="DIR", default="out", help="default out")
    s.add_argument("--study-id", metavar="ID", default=None,
                   help="name of the study's folder (default study-link-MISSION-UTCTIME)")
    s.add_argument("--quiet", action="store_true", help="only the table's path")
    s.set_defaults(func=_cmd_study_link)


def _number_list(name: str, text: str, scale: float = 1.0) -> list[float]:
    import math
    try:
        values = [float(v) * scale for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"{name} {text!r}: expected numbers separated by commas") from None
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise UserError(f"{name} {text!r}: expected numbers >= 0 separated by commas")
    return values


def _cmd_study_link(args: argparse.Namespace) -> int:
    from .clock import ClockError, ClockSettings
    from .study import LinkStudy, StudyError, run_link_study
    from .transports.base import LinkError
    _positive("--duration", args.duration)
    _timeout(args.timeout)
    if args.link.split(":")[0] not in ("sil", "simavr"):
        raise UserError(f"--link {args.link}: the study flies sil or simavr (the network "
                        "in simulated time needs a box on the simulator's clock)")
    mission = _load_mission(argparse.Namespace(mission=args.mission, init=None))
    delays = _number_list("--delay", args.delay, 1e-3)
    losses = _number_list("--loss", args.loss)
    jitters = _number_list("--jitter", args.jitter, 1e-3)
    if any(p >= 1.0 for p in losses):
        raise UserError(f"--loss {args.loss}: each probability must be < 1")
    try:
        clock = ClockSettings("deadline", args.deadline / 1e3 if args.deadline is not None else None,
                              args.late)
    except ClockError as e:
        raise UserError(str(e)) from None
    six_dof = _six_dof(args, mission)
    study = LinkStudy(mission=mission, link=args.link, six_dof=six_dof, delays_s=delays,
                      losses=losses, jitters_s=jitters, seed=args.seed, clock=clock,
                      duration_s=args.duration, timeout_s=args.timeout,
                      out_dir=pathlib.Path(args.out), study_id=args.study_id)
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    try:
        result = run_link_study(study, progress=progress)
    except StudyError as e:
        raise UserError(str(e)) from None
    except LinkError as e:
        print(f"moonloop study: {e}", file=sys.stderr)
        return EXIT_ABORTED
    if not args.quiet:
        print(result.markdown)
    print(f"study: {result.study_dir}/ (study.csv, study.md, study.png)")
    return EXIT_OK


# ---- main -------------------------------------------------------------------------
ANALYZE_HELP = "mission analyses: inertia, camera, faulttree, pid, rotation"


def build_parser(analyze: bool = True) -> argparse.ArgumentParser:
    """The whole parser. analyze=False stands a placeholder in for `analyze`:
    its analyses import scipy and python-control (seconds), which no other
    command needs."""
    parser = argparse.ArgumentParser(
        prog="moonloop",
        description="Moon2.0-compatible launch simulator that closes the loop with a "
                    "black box (native build, simavr board, real board or network). "
                    "See docs/host.md.")
    from . import __version__
    parser.add_argument("--version", action="version", version=f"moonloop {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_run(sub)
    _add_replay(sub)
    _add_plot(sub)
    _add_study(sub)
    from .campaign import cli as campaign_cli    # argparse only; the rest on use
    campaign_cli.add_parser(sub, _common())
    if analyze:
        _register_analyze(sub)
    else:
        sub.add_parser("analyze", help=ANALYZE_HELP)
    return parser


def _register_analyze(sub: Any) -> None:
    from .analysis import cli as analysis_cli
    analyze = analysis_cli.register(sub)
    # -v after `analyze` and after each analysis' name, as for the others
    for parser in [analyze] + [choice for action in analyze._actions
                               if isinstance(action, argparse._SubParsersAction)
                               for choice in action.choices.values()]:
        parser.add_argument("-v", "--verbose", action="store_true",
                            default=argparse.SUPPRESS, help="debug logging")


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command named in argv: its first word that is not an option
    (the main parser's options take no value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(analyze=_command_of(argv) == "analyze")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="moonloop: %(message)s", stream=sys.stderr)
    if getattr(args, "quiet", False) and not args.verbose:
        logging.getLogger().setLevel(logging.ERROR)
    try:
        return int(args.func(args))
    except UserError as e:
        print(f"moonloop {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"moonloop {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
