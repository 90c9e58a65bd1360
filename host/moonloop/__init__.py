"""moonloop: a Moon2.0-compatible launch and orbit simulator that closes the
loop with a black box (real board, simavr board, native build or network).

The Python API (docs/campaigns.md), imported on first use so that
`import moonloop` stays cheap:
    moonloop.fly(mission, link="sil", **overrides)  -> FlightResult
    moonloop.montecarlo(mission, runs=N, seed=S)   -> the campaign table
    moonloop.load_mission(path)                    -> Mission
"""
from typing import Any

__version__ = "0.1.0"

_LAZY = {"fly": ("api", "fly"), "montecarlo": ("api", "montecarlo"),
         "FlightResult": ("api", "FlightResult"), "CampaignResult": ("api", "CampaignResult"),
         "load_mission": ("mission", "load_mission")}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'moonloop' has no attribute {name!r}")
    import importlib
    module, attr = _LAZY[name]
    value = getattr(importlib.import_module(f".{module}", __name__), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
