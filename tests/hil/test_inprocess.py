"""The firmware run in this process (build/native/libblackbox-APP.so over
cffi, transports/inprocess.py) against the same firmware run as a process
on pipes (`--link sil`): for the same mission the box must give the same
bytes, so the flights are the same.

The truths: the pipe-driven native black box (a second way to run the same
C, through its own HAL, process and pipes) for the whole transcript, 3-DOF
and 6-DOF; the firmware's own DIAG counters for the independence of boxes
loaded side by side (each counts only the blocks it was sent)."""
from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

from moonloop import protocol
from moonloop.mission import load_mission
from moonloop.runner import RunOptions
from moonloop.session import SessionConfig, run_session
from moonloop.signals import SensorSample
from moonloop.simulator import Simulator
from moonloop.transports import LinkError, LinkOptions, LinkSpecError, make_link, parse_link_spec
from moonloop.transports.inprocess import InProcessLink, library_path

REPO = pathlib.Path(__file__).resolve().parents[2]
DEFAULT = REPO / "missions" / "wikilauncher.toml"
ASCENT_6DOF = REPO / "missions" / "wikilauncher-6dof.toml"


@pytest.fixture(scope="module", autouse=True)
def libraries() -> None:
    """Both applications, as a library and as the pipe-driven box."""
    for app in ("guidance", "launcher"):
        subprocess.run(["make", "-s", "--no-print-directory", "native", "inprocess", f"APP={app}"],
                       cwd=REPO, check=True, timeout=600)


def _fly(mission_path: pathlib.Path, spec: str, out: pathlib.Path, six_dof: bool = False,
         duration: float | None = None) -> tuple[dict, pathlib.Path]:
    mission = load_mission(mission_path)
    if six_dof:
        from moonloop.sim.launcher import RigidLauncher
        sim = RigidLauncher(mission, end_time=duration)
        options = LinkOptions(plant=True, app="launcher")
    else:
        sim = Simulator(mission, end_time=duration)
        options = LinkOptions()
    result = run_session(mission, sim, make_link(spec, options), SessionConfig(
        out_dir=out, run_id=spec.replace(":", "-"), plots=False, duration_s=duration,
        options=RunOptions(timeout_s=mission.timeout_s, retries=mission.retries, diag=True)))
    assert result.ok, result.aborted
    return result.summary, result.run_dir


def _received(run_dir: pathlib.Path) -> list[str]:
    """Every block the box sent, in order, without the host's clock."""
    lines = (run_dir / "transcript.txt").read_text().splitlines()
    return [line.split(" ", 1)[1] for line in lines if " < " in line]


def _flight(summary: dict) -> dict:
    return {k: summary[k] for k in ("outcome", "steps", "apogee_m", "events", "orbit", "final",
                                    "max_q_pa", "counts")}


def test_the_default_ascent_in_process_is_the_one_over_pipes(tmp_path):
    s_sil, d_sil = _fly(DEFAULT, "sil", tmp_path)
    s_in, d_in = _fly(DEFAULT, "inprocess", tmp_path)
    got, want = _received(d_in), _received(d_sil)
    assert sum(b.startswith("< CTRL,") for b in want) == s_sil["steps"] > 7000
    assert got == want                       # every CTRL and DIAG, byte for byte
    assert s_sil["outcome"] == "orbit"
    assert _flight(s_in) == _flight(s_sil)
    assert s_in["link"] == "inprocess"


def test_the_6dof_ascent_in_process_is_the_one_over_pipes(tmp_path):
    s_sil, d_sil = _fly(ASCENT_6DOF, "sil:launcher", tmp_path, six_dof=True, duration=20.0)
    s_in, d_in = _fly(ASCENT_6DOF, "inprocess:launcher", tmp_path, six_dof=True, duration=20.0)
    got, want = _received(d_in), _received(d_sil)
    assert sum(b.startswith("< CTRL,") for b in want) >= 390
    assert got == want
    # The plant saw the same valves at every physics step: the same states.
    assert (d_in / "states.csv").read_bytes() == (d_sil / "states.csv").read_bytes()
    assert s_in["blocks"] == s_sil["blocks"] and s_in["blocks"]["plant_steps"] > 3000


def _data_texts(n: int) -> list[str]:
    """The first n DATA blocks of the default mission (Python guidance)."""
    from moonloop.guidance import Guidance
    mission = load_mission(DEFAULT)
    sim, law = Simulator(mission), Guidance(mission.init)
    texts = []
    for _ in range(n):
        data = sim.data()
        texts.append(protocol.format_data(data))
        sim.apply(law.command(data))
        sim.step()
    return texts


def _answers(link: InProcessLink, text: str) -> bytes:
    link.send(protocol.frame(text))
    block = link.receive(0.0)
    assert block is not None, text[:40]
    assert link.receive(0.0) is None
    return block


def test_boxes_loaded_side_by_side_keep_their_own_state():
    init_a = protocol.format_init(load_mission(DEFAULT).init)
    texts = _data_texts(300)
    with InProcessLink() as a:
        a.send(protocol.frame(init_a))
        alone = [_answers(a, t) for t in texts]
    a, b = InProcessLink(), InProcessLink()
    a.open()
    b.open()
    try:
        a.send(protocol.frame(init_a))
        together = []
        for i, t in enumerate(texts):
            together.append(_answers(a, t))
            if i % 3 == 0:                      # B gets every third block only
                _answers(b, t)
        assert together == alone
        # B never had an INIT: its guidance flies the defaults, and its
        # counters are its own.
        diag_a = protocol.parse_diag(_answers(a, protocol.DIAG_REQUEST)).values
        diag_b = protocol.parse_diag(_answers(b, protocol.DIAG_REQUEST)).values
        assert (diag_a["inits"], diag_b["inits"]) == (1, 0)
        assert diag_a["blocks_ok"] == 1 + 300 + 1     # INIT, the DATAs, this DIAG
        assert diag_b["blocks_ok"] == 100 + 1
    finally:
        a.close()
        b.close()


def test_the_library_is_found_from_the_package_not_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert library_path("guidance") == REPO / "build" / "native" / "libblackbox-guidance.so"
    with make_link("inprocess", LinkOptions()) as link:
        link.send(protocol.frame(protocol.DIAG_REQUEST))
        assert link.receive(0.0).startswith(b"DIAG,2,")


def test_specs_and_options():
    assert parse_link_spec("inprocess").kind == "inprocess"
    assert parse_link_spec("inprocess:launcher").app == "launcher"
    with pytest.raises(LinkSpecError, match="inprocess:guidance or inprocess:launcher"):
        parse_link_spec("inprocess:rocket")
    link = make_link("inprocess:launcher", LinkOptions(plant=True))
    assert isinstance(link, InProcessLink) and link.plant and link.app == "launcher"
    assert link.name == "inprocess:launcher"
    with pytest.raises(LinkSpecError, match="asks for the launcher application"):
        make_link("inprocess:launcher", LinkOptions(app="guidance"))


def test_bad_libraries_and_misuse_are_named(tmp_path):
    missing = tmp_path / "libblackbox-guidance.so"
    with pytest.raises(LinkError, match=r"not found \(build it with `make inprocess APP=guidance`\)"):
        InProcessLink(library=missing).open()
    not_ours = tmp_path / "libm-copy.so"
    not_ours.write_bytes(pathlib.Path("/lib/x86_64-linux-gnu/libm.so.6").read_bytes()
                         if pathlib.Path("/lib/x86_64-linux-gnu/libm.so.6").is_file()
                         else b"\x7fELF not a library")
    with pytest.raises(LinkError, match="inprocess"):
        InProcessLink(library=not_ours).open()
    with pytest.raises(LinkError, match="holds the launcher application, not guidance"):
        InProcessLink("guidance", library=library_path("launcher")).open()
    with InProcessLink() as link:
        with pytest.raises(LinkError, match="plant_step needs the link opened in plant mode"):
            link.plant_step(0.001, SensorSample())
    with InProcessLink("launcher", plant=True) as link:
        with pytest.raises(LinkError, match="not finite"):
            link.plant_step(0.001, SensorSample(rates_rad_s=(float("nan"), 0.0, 0.0)))
        with pytest.raises(ValueError, match="positive step"):
            link.plant_step(0.0, SensorSample())
    with pytest.raises(LinkError, match="terminator"):
        InProcessLink(terminator=b"x")
    # No file is left behind by the private copies.
    leftovers = [p for p in pathlib.Path(os.environ.get("TMPDIR", "/tmp")).glob("moonloop-box-*")]
    assert leftovers == []


def test_the_plant_exchange_matches_the_act_lines():
    """Plant steps give what SilLink reads from the ACT lines of the same
    TICKs: the same times and valves, with a mission and a tilt that make
    the law drive them."""
    from moonloop.transports.sil import LAUNCHER_BLACKBOX, SilLink
    mission = load_mission(ASCENT_6DOF)
    init = protocol.frame(protocol.format_init(mission.init))
    samples = [SensorSample(rates_rad_s=(0.3 * (i % 7 - 3), -0.2, 0.05 * i),
                            specific_force_m_s2=(0.5, -0.25, 9.81 + 0.01 * i))
               for i in range(400)]
    runs = []
    for link in (SilLink([str(LAUNCHER_BLACKBOX)], plant=True),
                 InProcessLink("launcher", plant=True)):
        with link:
            link.send(init)
            runs.append([link.plant_step(0.0025, s) for s in samples])
    pipes, here = runs
    assert here == pipes
    assert here[-1].t_s == pytest.approx(1.0)
    assert len({r.valve_us for r in here}) > 1      # the law moved the valves


def test_summary_json_names_the_link(tmp_path):
    _, run_dir = _fly(DEFAULT, "inprocess", tmp_path, duration=2.0)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["link"] == "inprocess" and summary["steps"] == 40


def _without_wall_clock(summary: dict) -> dict:
    """summary.json less what the wall clock decides (and the run's name)."""
    drop = {"wall_time_s", "steps_per_s", "latency", "run_id", "started_utc"}
    return {k: v for k, v in summary.items() if k not in drop}


@pytest.mark.parametrize("mission_path, spec, six_dof, duration", [
    (DEFAULT, "inprocess", False, None),
    (ASCENT_6DOF, "inprocess:launcher", True, 10.0)])
def test_a_campaign_run_without_step_records_has_the_same_summary(tmp_path, mission_path, spec,
                                                                  six_dof, duration):
    """RunOptions(step_records=False): the transcript and states.csv lose
    their per-step lines, summary.json nothing."""
    mission = load_mission(mission_path)
    runs = {}
    for records in (True, False):
        if six_dof:
            from moonloop.sim.launcher import RigidLauncher
            sim = RigidLauncher(mission, end_time=duration)
        else:
            sim = Simulator(mission, end_time=duration)
        result = run_session(mission, sim, make_link(spec, LinkOptions(plant=six_dof)),
                             SessionConfig(out_dir=tmp_path, run_id=f"records-{records}",
                                           plots=False, duration_s=duration,
                                           options=RunOptions(diag=True, step_records=records)))
        assert result.ok, result.aborted
        runs[records] = result
    full, lean = runs[True], runs[False]
    assert _without_wall_clock(lean.summary) == _without_wall_clock(full.summary)
    lines = (lean.run_dir / "transcript.txt").read_text().splitlines()
    assert not any(" > DATA," in line or " < CTRL," in line for line in lines)
    assert any(" > INIT," in line for line in lines)
    assert any(" < DIAG," in line for line in lines) == (not six_dof)   # the launcher has none
    rows = (lean.run_dir / "states.csv").read_text().splitlines()
    assert len(rows) == 1 + 2                  # header, the first step, the final state
    full_rows = (full.run_dir / "states.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert header == full_rows[0].split(",")
    wall = header.index("latency_ms") if "latency_ms" in header else None

    def cells(row: str) -> list[str]:
        return [c for i, c in enumerate(row.split(",")) if i != wall]
    assert cells(rows[1]) == cells(full_rows[1]) and cells(rows[-1]) == cells(full_rows[-1])


def test_the_same_seed_loses_the_same_blocks_both_ways(tmp_path):
    """Network emulation with a seed (losses only: no wall-clock delays):
    the same blocks are lost and resent, and the box answers the same."""
    from moonloop.transports import NetemConfig
    mission = load_mission(DEFAULT)
    runs = {}
    for spec in ("sil", "inprocess"):
        link = make_link(spec, LinkOptions(net=NetemConfig(0.0, 0.0, 0.05, 4)))
        result = run_session(mission, Simulator(mission, end_time=10.0), link, SessionConfig(
            out_dir=tmp_path, run_id=spec, plots=False, duration_s=10.0,
            options=RunOptions(timeout_s=0.1, retries=3, diag=True)))
        assert result.ok, result.aborted
        runs[spec] = result
    a, b = runs["sil"], runs["inprocess"]
    assert a.summary["blocks"]["resends"] > 5            # the losses happened
    assert {k: a.summary["blocks"][k] for k in ("net_lost_up", "net_lost_down", "resends")} == \
        {k: b.summary["blocks"][k] for k in ("net_lost_up", "net_lost_down", "resends")}
    ctrls = [[line.split(" ", 1)[1] for line in (r.run_dir / "transcript.txt").read_text()
              .splitlines() if " < CTRL," in line] for r in (a, b)]
    assert ctrls[0] == ctrls[1] and len(ctrls[0]) == 200


def test_many_boxes_open_and_reopened_each_count_their_own_blocks():
    """Loaded, closed and loaded again in any order (descriptor numbers and
    temporary names come back): each box still counts only its own DIAGs."""
    def diags(link: InProcessLink, n: int) -> float:
        for _ in range(n):
            _answers(link, protocol.DIAG_REQUEST)
        return protocol.parse_diag(_answers(link, protocol.DIAG_REQUEST)).values["blocks_ok"]

    boxes = [InProcessLink() for _ in range(6)]
    try:
        for box in boxes:
            box.open()
        boxes[1].close()
        boxes[3].close()
        boxes[1].open()                     # takes a freed descriptor again
        boxes[3].open()
        counts = [diags(box, i) for i, box in enumerate(boxes)]
        assert counts == [i + 1 for i in range(6)]
    finally:
        for box in boxes:
            box.close()
