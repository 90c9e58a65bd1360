"""The Python API for scripts and notebooks (docs/campaigns.md):

    import moonloop
    flight = moonloop.fly("missions/wikilauncher.toml", link="sil", stage1_thrust=1.02)
    flight.summary["outcome"], flight.states[["t", "altitude"]]
    table = moonloop.montecarlo("missions/wikilauncher.toml", runs=50, seed=1, workers=2)

`moonloop` imports this module only when one of them is first used, so
`import moonloop` stays cheap. The binaries the links run (the native
black box, the simavr board) are found from the package's place in the
repository, not from the current directory.
"""
from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass, field
from typing import Any

from .campaign.runs import DEFAULT_LINK


@dataclass
class FlightResult:
    """One flight: the simulator's summary, the states (one row per step),
    the jettisoned stages' falls (debris.Impact), and how it went."""
    summary: dict
    states: Any                        # pandas.DataFrame
    impacts: list = field(default_factory=list)
    aborted: str | None = None         # why the link stopped early, if it did
    link: str = ""
    wall_s: float = 0.0

    @property
    def outcome(self) -> str:
        return str(self.summary.get("outcome"))

    @property
    def orbit(self) -> dict | None:
        return self.summary.get("orbit")


def _mission(mission: Any) -> Any:
    """A Mission, or a path / INIT string loaded as `moonloop run` does."""
    from .mission import Mission, load_mission
    if isinstance(mission, Mission):
        return mission
    if isinstance(mission, (str, pathlib.Path)):
        text = str(mission)
        return load_mission(text if text.lstrip().upper().startswith("INIT")
                            else pathlib.Path(text))
    raise TypeError(f"mission must be a Mission, a path or an INIT string, not "
                    f"{type(mission).__name__}")


def fly(mission: Any, link: str = DEFAULT_LINK, model: str = "auto",
        duration: float | None = None, **overrides: Any) -> FlightResult:
    """Fly one mission over `link` ("sil", "simavr", "python", any `moonloop
    run --link` spelling). `overrides` are dispersion parameters given as
    values (stage1_thrust=1.02, launch_time_s=600, link_delay_ms=5, ...:
    docs/campaigns.md) or Mission fields (time_limit_s=..., held_on_pad=...).
    Nothing is written to disk."""
    import pandas as pd
    from .campaign.dispersions import apply, parameters
    from .flight import fly_mission, six_dof_of
    from .mission import with_changes
    m = _mission(mission)
    known = parameters(len(m.vehicle.stages))
    fields = {f.name for f in dataclasses.fields(m)}
    drawn = {k: float(v) for k, v in overrides.items() if k in known}
    plain = {k: v for k, v in overrides.items() if k not in known}
    for key in plain:
        if key not in fields:
            raise TypeError(f"fly(): unknown override {key!r} (a dispersion parameter: "
                            f"{', '.join(sorted(known))}; or a Mission field: "
                            f"{', '.join(sorted(fields))})")
    if plain:
        m = with_changes(m, **plain)
    applied = apply(m, drawn, six_dof_of(m, model))
    flight = fly_mission(applied.mission, link=link, model=model, keep_states=True,
                         end_time=duration, link_delay_s=applied.link_delay_s,
                         link_loss=applied.link_loss)
    return FlightResult(flight.summary, pd.DataFrame(flight.rows), flight.impacts,
                        flight.aborted, flight.link, flight.wall_s)


@dataclass
class CampaignResult:
    table: Any                    # pandas.DataFrame, one row per run
    report: dict
    out: pathlib.Path


def default_out(mission: Any, seed: int) -> pathlib.Path:
    return pathlib.Path("out") / f"montecarlo-{mission.name}-seed{seed}"


def montecarlo(mission: Any, runs: int, seed: int = 0, workers: int | None = None,
               dask: str | None = None, client: Any = None, out: Any = None,
               link: str | None = None, model: str = "auto", progress: bool = False,
               plots: bool = True, result: bool = False) -> Any:
    """Fly a campaign of `runs` runs of the mission's [dispersions] (run i
    seeded by (seed, i)) on a local process pool of `workers` (default one
    per core; 1: in this process), or on a dask.distributed scheduler
    (`dask="tcp://HOST:8786"` or a `client`). Writes `out` (default
    out/montecarlo-NAME-seedS): campaign.parquet, resumed if it is there,
    and the report. Returns the table (a pandas DataFrame), or with
    result=True a CampaignResult with the report too."""
    from .campaign.engine import Engine, run_campaign
    from .campaign.report import write_report
    from .campaign.runs import CampaignSpec
    m = _mission(mission)
    if (dask is not None or client is not None) and workers is not None:
        raise ValueError("give workers (a local pool) or dask/client, not both")
    spec = CampaignSpec(m, runs, seed, link or DEFAULT_LINK, model)
    folder = pathlib.Path(out) if out is not None else default_out(m, seed)
    table = run_campaign(spec, folder, Engine(workers, dask, client), progress=progress)
    if not result:
        write_report(folder, plots=plots)
        return table
    return CampaignResult(table, write_report(folder, plots=plots), folder)
