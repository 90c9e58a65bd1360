"""`moonloop montecarlo`: a thin shell over campaign/ (and the Python API's
moonloop.montecarlo). Imported only when the command runs.

    moonloop montecarlo MISSION --runs N [--seed S] [--workers K | --dask tcp://HOST:8786]
                        [--out DIR] [--link LINK] [--model auto|3dof|6dof]
    moonloop montecarlo report DIR
"""
from __future__ import annotations

import argparse
import pathlib
import sys
from typing import Any

HELP = "Monte Carlo campaign of a mission's [dispersions]; `montecarlo report DIR`"


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Registers the command (argparse only: nothing heavy is imported)."""
    p = sub.add_parser(
        "montecarlo", parents=[common], help=HELP,
        description="Fly MISSION --runs times, each run with its own draws of the mission's "
                    "[dispersions] (run i from a generator seeded by (SEED, i), so the table "
                    "is the same for any worker count or engine), into DIR/campaign.parquet "
                    "(resumable: a restart skips the runs already there), then write the "
                    "report. `moonloop montecarlo report DIR` writes the report of a campaign "
                    "folder again. See docs/campaigns.md.")
    p.add_argument("target", metavar="MISSION|report",
                   help="the mission (TOML), or `report` followed by a campaign folder")
    p.add_argument("folder", nargs="?", metavar="DIR", help="report: the campaign folder")
    p.add_argument("--runs", type=int, metavar="N", help="runs in the campaign")
    p.add_argument("--seed", type=int, metavar="S", default=0, help="the campaign's seed (default 0)")
    engine = p.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, metavar="K", default=None,
                        help="local process pool of K workers (default: one per core; "
                             "1: in this process)")
    engine.add_argument("--dask", metavar="ADDRESS", default=None,
                        help="send the runs to a dask.distributed scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="campaign folder (default out/montecarlo-MISSION-seedS)")
    p.add_argument("--link", metavar="LINK", default=None,
                   help="the link each run flies over (default inprocess; every `run --link` "
                        "spelling, or python: the Python reference of the guidance law)")
    p.add_argument("--model", choices=("auto", "3dof", "6dof"), default="auto",
                   help="the vehicle model (as `moonloop run --model`)")
    p.add_argument("--no-plots", action="store_true", help="do not draw the report's plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no report lines")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..cli import EXIT_ABORTED, EXIT_OK, UserError
    from .engine import CampaignError
    if args.target == "report":
        if not args.folder:
            raise UserError("report: give the campaign folder (moonloop montecarlo report DIR)")
        return _report(pathlib.Path(args.folder), args)
    if args.folder:
        raise UserError(f"unexpected {args.folder!r} after the mission (did you mean "
                        "`montecarlo report DIR`?)")
    if args.runs is None:
        raise UserError("--runs N is needed (how many runs)")
    if args.runs < 1:
        raise UserError(f"--runs must be >= 1, got {args.runs}")
    if args.seed < 0:
        raise UserError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be >= 1, got {args.workers}")
    from ..api import montecarlo
    from ..flight import FlightError
    from ..mission import MissionError
    out = pathlib.Path(args.out) if args.out else None
    _stop_on_sigterm()
    try:
        result = montecarlo(args.target, runs=args.runs, seed=args.seed, workers=args.workers,
                            dask=args.dask, out=out, link=args.link, model=args.model,
                            progress=not args.quiet and sys.stderr.isatty(),
                            plots=not args.no_plots, result=True)
    except (MissionError, FlightError, CampaignError, ValueError) as e:
        raise UserError(str(e)) from None
    except OSError as e:
        raise UserError(f"{args.target}: {e.strerror or e}") from None
    if not args.quiet:
        from .report import text
        print("\n".join(text(result.report)))
        print(f"  table: {result.out / 'campaign.parquet'}; report: {result.out / 'report.txt'}")
    return EXIT_ABORTED if result.report["errors"] else EXIT_OK


def _report(folder: pathlib.Path, args: argparse.Namespace) -> int:
    from ..cli import EXIT_OK, UserError
    from .engine import CampaignError
    from .report import text, write_report
    if not folder.is_dir():
        raise UserError(f"{folder}: no such campaign folder")
    try:
        report = write_report(folder, plots=not args.no_plots)
    except CampaignError as e:
        raise UserError(str(e)) from None
    if not args.quiet:
        print("\n".join(text(report)))
        for path in report.get("plots", []):
            print(f"  {path}")
    return EXIT_OK


def _stop_on_sigterm() -> None:
    """SIGTERM (and SIGINT, which a shell's background job ignores) stop a
    campaign as Ctrl-C does: the table is written, a restart resumes."""
    import signal

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
