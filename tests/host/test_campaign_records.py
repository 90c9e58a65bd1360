"""A campaign run makes no state row per step on the 3-DOF model (nothing
reads them): what it gives must be what the same flight gives with every
row kept, the recorded flight being the second implementation."""
from __future__ import annotations

import json
import pathlib

import pytest

from moonloop.flight import fly_mission
from moonloop.mission import load_mission

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("link", ["python", "inprocess"])
def test_a_flight_without_step_rows_gives_what_it_gives_with_them(link):
    mission = load_mission(ROOT / "missions" / "wikilauncher.toml")
    kept = fly_mission(mission, link=link, keep_states=True)
    bare = fly_mission(mission, link=link, keep_states=False)
    assert kept.summary["outcome"] == "orbit"
    assert len(kept.rows) == kept.steps + 1 and bare.rows == []
    assert bare.steps == kept.steps
    assert json.dumps(bare.summary, sort_keys=True, default=str) == json.dumps(
        kept.summary, sort_keys=True, default=str)
    assert bare.final == kept.final == kept.rows[-1]
    assert bare.impacts == kept.impacts and len(bare.impacts) == 2
    assert bare.error_stats == kept.error_stats == {}      # the 3-DOF rows have none
