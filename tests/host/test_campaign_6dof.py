"""A campaign run of the 6-DOF mission (the launcher law's C in process, the
rigid body) has its stages' impact points in its row, as the 3-DOF runs do."""
from __future__ import annotations

import pathlib

import pytest

from moonloop import debris
from moonloop.campaign.runs import CampaignSpec, fly_run
from moonloop.mission import load_mission, with_changes

ROOT = pathlib.Path(__file__).resolve().parents[2]
MISSION_6DOF = ROOT / "missions" / "wikilauncher-6dof.toml"


@pytest.fixture(scope="module")
def rows():
    """Run 0 of seed 1, cut at 255 s (stage 1 separates at 248 s: its fall
    is flown on from there), by the rigid body over `inprocess` (the
    launcher firmware's valves) and by the point mass with the Python
    guidance law: the same draws, the same dispersed vehicle."""
    mission = with_changes(load_mission(MISSION_6DOF), time_limit_s=255.0)
    six = fly_run(0, CampaignSpec(mission, 1, 1, link="inprocess", model="6dof"))
    three = fly_run(0, CampaignSpec(mission, 1, 1, link="python", model="3dof"))
    return six, three


def test_a_6dof_run_has_its_stage_impact_in_the_row(rows):
    six, three = rows
    assert six["outcome"] == "time-limit", six["traceback"]
    assert six["link"] == "inprocess:launcher" and six["not_applied"] == ""
    assert six["stage1_fate"] == "impact"
    assert six["stage2_fate"] == "attached"          # still burning at 255 s
    for key in ("lat_deg", "lon_deg", "t_s", "speed_m_s"):
        assert six[f"stage1_impact_{key}"] == six[f"stage1_impact_{key}"]   # not NaN
    assert six["stage1_impact_t_s"] > 255.0


def test_its_stage_falls_near_the_point_masss(rows):
    # The two models fly the same program with the same vehicle; the rigid
    # body follows it through its valves, within its attitude error. Their
    # stage 1 impacts differ by the model, far less than the campaign's own
    # along-track spread of stage 1 (44 km per sigma, docs/campaigns.md):
    # within a quarter of it.
    six, three = rows
    assert three["stage1_fate"] == "impact"
    apart = debris.ground_distance_m(six["stage1_impact_lat_deg"], six["stage1_impact_lon_deg"],
                                     three["stage1_impact_lat_deg"], three["stage1_impact_lon_deg"])
    assert apart < 11e3
