"""Running a campaign: the runs not yet in the table go to an engine (a local
process pool by default, in this process with workers=1, or a
dask.distributed cluster), each finished run goes into the table, and the
table is saved as it grows, so a campaign stopped half way resumes where
it was: a restart skips the runs already in the table.

The table (campaign.parquet, pyarrow) has one row per run, in run order
whatever order the runs finished in; its schema metadata and
campaign.json say which campaign it is (mission, seed, runs, link), and a
restart with another seed, mission or link is refused rather than mixed in.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

from .runs import CampaignSpec, fly_run

# Runs a dask task carries at most (_chunks).
CHUNK_MAX = 8

TABLE = "campaign.parquet"
META = "campaign.json"
META_KEY = b"moonloop.campaign"
SAVE_EVERY_S = 2.0              # the table is rewritten at most this often (and at the end)
TABLE_VERSION = 1


class CampaignError(ValueError):
    """A campaign that cannot run (bad folder, a table of another campaign)."""


@dataclass(frozen=True)
class Engine:
    """Where the runs go: workers (None: the machine's cores; 1: this
    process, no pool) or a Dask scheduler's address, or a Dask Client."""
    workers: int | None = None
    dask: str | None = None
    client: Any = None

    def describe(self) -> str:
        if self.dask:
            return f"dask {self.dask}"
        if self.client is not None:
            return "dask client"
        return "this process" if self.workers == 1 else f"process pool ({self.workers or 'all'} workers)"


def identity(spec: CampaignSpec) -> dict[str, Any]:
    """What makes two tables the same campaign (the mission's file may be
    named another way from another directory: its name and its dispersions
    are compared, not its path)."""
    m = spec.mission
    return {"version": TABLE_VERSION, "mission": m.name, "seed": spec.seed, "link": spec.link,
            "model": spec.model, "dispersions": list(spec.dispersions.names)}


# ---- the table ---------------------------------------------------------------------
def read_table(out_dir: pathlib.Path) -> tuple[Any, dict[str, Any]]:
    """(DataFrame, its metadata) of a campaign folder; (None, {}) if empty."""
    import pyarrow.parquet as pq
    path = out_dir / TABLE
    if not path.exists():
        return None, {}
    try:
        table = pq.read_table(path)
    except Exception as e:            # pyarrow raises several kinds
        raise CampaignError(f"{path}: not a readable campaign table ({e})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    meta = json.loads(raw) if raw else {}
    return table.to_pandas(), meta


def write_table(out_dir: pathlib.Path, rows: Iterable[dict[str, Any]], meta: dict[str, Any]) -> Any:
    """Rows (any order) as campaign.parquet, sorted by run; atomically."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq
    frame = pd.DataFrame(list(rows))
    if len(frame):
        frame = frame.sort_values("run", kind="stable").reset_index(drop=True)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           META_KEY: json.dumps(meta).encode()})
    tmp = out_dir / (TABLE + ".tmp")
    pq.write_table(table, tmp)
    tmp.replace(out_dir / TABLE)
    return frame


# ---- running -------------------------------------------------------------------------
def run_campaign(spec: CampaignSpec, out_dir: pathlib.Path, engine: Engine | None = None,
                 progress: bool = False, on_row: Callable[[dict], None] | None = None) -> Any:
    """Fly every run of `spec` not yet in out_dir's table; return the whole
    table (a pandas DataFrame, one row per run, in run order)."""
    engine = engine or Engine()
    out_dir = pathlib.Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CampaignError(f"cannot make {out_dir}: {e.strerror}") from None
    meta = identity(spec)
    old, old_meta = read_table(out_dir)
    rows: dict[int, dict[str, Any]] = {}
    if old is not None and len(old):
        mismatch = {k: (old_meta.get(k), v) for k, v in meta.items() if old_meta.get(k) != v}
        if mismatch:
            said = "; ".join(f"{k} {a!r} there, {b!r} now" for k, (a, b) in mismatch.items())
            raise CampaignError(f"{out_dir} holds another campaign ({said}): give another --out")
        rows = {int(r["run"]): r for r in old.to_dict("records") if int(r["run"]) < spec.runs}
    todo = [i for i in range(spec.runs) if i not in rows]
    area = getattr(spec.mission, "safe_area", None)
    (out_dir / META).write_text(json.dumps({
        **meta, "source": str(getattr(spec.mission, "source", "")), "runs": spec.runs,
        "engine": engine.describe(),
        "site": [spec.mission.init.lat_deg, spec.mission.init.lon_deg],
        "safe_area": dataclasses.asdict(area) if area is not None else None},
        indent=2) + "\n")
    bar = _bar(spec.runs, len(rows), rows.values()) if progress else None
    last_save = time.perf_counter()
    runs = _execute(spec, todo, engine)
    try:
        for row in runs:
            rows[int(row["run"])] = row
            if on_row is not None:
                on_row(row)
            if bar is not None:
                bar.add(row)
            if time.perf_counter() - last_save >= SAVE_EVERY_S:
                write_table(out_dir, rows.values(), meta)
                last_save = time.perf_counter()
    finally:
        close = getattr(runs, "close", None)
        if close is not None:          # stop the engine's workers first
            close()
        if bar is not None:
            bar.close()
        frame = write_table(out_dir, rows.values(), meta)
    return frame


def _execute(spec: CampaignSpec, todo: list[int], engine: Engine) -> Iterator[dict[str, Any]]:
    if not todo:
        return iter(())
    if engine.client is not None or engine.dask:
        return _dask(spec, todo, engine)
    if engine.workers == 1:
        return (fly_run(i, spec) for i in todo)
    return _pool(spec, todo, engine.workers)


def _worker_start() -> None:
    """A pool worker leaves Ctrl-C to the campaign (which stops the pool):
    a run it interrupted would go into the table as a failure."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pool(spec: CampaignSpec, todo: list[int], workers: int | None) -> Iterator[dict[str, Any]]:
    from concurrent.futures import ProcessPoolExecutor, as_completed
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_start)
    finished = False
    try:
        futures = [pool.submit(fly_run, i, spec, True) for i in todo]
        for future in as_completed(futures):
            yield future.result()
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:                      # stopped: the runs under way are lost, not waited for
            processes = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()


def fly_runs(indices: list[int], spec: CampaignSpec) -> list[dict[str, Any]]:
    """Several runs in one task: a scheduler's cost per task (a few ms of
    its CPU and the worker's) is then shared by the runs it carries."""
    return [fly_run(i, spec, shared_cores=True) for i in indices]


def _chunks(todo: list[int], workers: int) -> list[list[int]]:
    """The runs in tasks of up to CHUNK_MAX runs, with at least 8 tasks a
    worker where there are enough runs, so the load still balances and
    the table still fills as the campaign goes."""
    size = max(1, min(CHUNK_MAX, len(todo) // (8 * max(1, workers))))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _dask(spec: CampaignSpec, todo: list[int], engine: Engine) -> Iterator[dict[str, Any]]:
    from distributed import Client, as_completed
    own = engine.client is None
    try:
        client = engine.client or Client(engine.dask, timeout=10)
    except (OSError, TimeoutError) as e:
        raise CampaignError(f"--dask {engine.dask}: no scheduler there ({e})") from None
    try:
        shared = client.scatter(spec, broadcast=True)
        chunks = _chunks(todo, sum(client.nthreads().values()))
        futures = client.map(fly_runs, chunks, spec=shared, pure=False)
        try:
            for future in as_completed(futures):
                yield from future.result()
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


class _Bar:
    """tqdm: runs done, failures (errors and aborted runs), in orbit, ETA."""

    def __init__(self, total: int, done: int, rows: Iterable[dict[str, Any]]) -> None:
        import sys
        from tqdm import tqdm
        self.failures = sum(1 for r in rows if _failed(r))
        self.orbits = sum(1 for r in rows if r.get("orbit"))
        self.bar = tqdm(total=total, initial=done, unit="run", desc="campaign",
                        file=sys.stderr, mininterval=0.5, dynamic_ncols=True)
        self._post()

    def _post(self) -> None:
        self.bar.set_postfix(failures=self.failures, orbit=self.orbits, refresh=False)

    def add(self, row: dict[str, Any]) -> None:
        self.failures += _failed(row)
        self.orbits += bool(row.get("orbit"))
        self._post()
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def _bar(total: int, done: int, rows: Iterable[dict[str, Any]]) -> _Bar:
    return _Bar(total, done, list(rows))


def _failed(row: dict[str, Any]) -> bool:
    """A run that did not fly to its end: a bug (outcome "error") or a link
    that gave up (error set)."""
    return row.get("outcome") == "error" or bool(row.get("error"))
