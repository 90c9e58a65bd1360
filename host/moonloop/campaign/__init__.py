"""Monte Carlo campaigns (docs/campaigns.md): the mission's [dispersions]
and [safe_area] (dispersions.py, safearea.py), one run as a table row
(runs.py), the engines and the resumable Parquet table (engine.py), the
statistics (stats.py) and the report (report.py)."""
