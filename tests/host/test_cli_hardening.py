"""Issue 12's CLI items: bounds on TimeStep and --timeout, non-ASCII names,
run ids that cannot leave --out, the sil binary found from anywhere, an INIT
Speed below the ground's, --expect, -v after the sub-command, python -m,
lazy imports, a serial port that does not exist."""
from __future__ import annotations

import json
import math
import pathlib
import re
import subprocess
import sys

import pytest

from moonloop import cli, simulator
from moonloop.transcript import read_transcript

HERE = pathlib.Path(__file__).parent
ROOT = HERE.parents[1]
MISSION = ROOT / "missions" / "wikilauncher.toml"
FAKE = f"{sys.executable} {HERE / 'fake_blackbox.py'} --lifetime 60"
INIT = next(line.split('"')[1] for line in MISSION.read_text().splitlines()
            if line.startswith("init = "))


def init_with(old: str, new: str) -> str:
    assert old in INIT
    return INIT.replace(old, new, 1)


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


# ---- item 7: bounds -----------------------------------------------------------------
@pytest.mark.parametrize("step", ["1e6", "1e-6", "2"])
def test_a_time_step_outside_the_documented_range_is_refused(step, tmp_path, capsys):
    argv = ["run", "--init", init_with("INIT, .05,", f"INIT, {step},"), "--link", "sil",
            "--out", str(tmp_path)]
    assert cli.main(argv) == 2
    assert "TimeStep must be within 0.001..1 s" in error_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("timeout", ["1e-9", "0.0005", "1e4"])
def test_a_timeout_outside_the_documented_range_is_refused(timeout, tmp_path, capsys):
    argv = ["run", str(MISSION), "--link", "sil", "--timeout", timeout, "--out", str(tmp_path)]
    assert cli.main(argv) == 2
    assert "--timeout must be within 0.001..600 s" in error_line(capsys)
    argv = ["replay", "any.txt", "--link", "sil", "--timeout", timeout]
    assert cli.main(argv) == 2
    assert "--timeout must be within" in error_line(capsys)


def test_a_mission_timeout_outside_the_range_names_the_key(tmp_path, capsys):
    bad = tmp_path / "fast.toml"
    bad.write_text(MISSION.read_text().replace("timeout_s = 2.0", "timeout_s = 1e-9"))
    assert cli.main(["run", str(bad), "--link", "sil", "--out", str(tmp_path)]) == 2
    assert "link.timeout_s must be within" in error_line(capsys)


# ---- item 16: Speed below the ground's --------------------------------------------
def test_a_speed_below_the_grounds_own_is_explained(tmp_path, capsys):
    argv = ["run", "--init", init_with("409.895238938115", "0"), "--link", "sil",
            "--out", str(tmp_path)]
    assert cli.main(argv) == 2
    err = error_line(capsys)
    # the ground's speed at 28.2 deg, from the sidereal day and the equator radius
    ground = 2 * math.pi / 86164.0905 * 6378137.0 * math.cos(math.radians(28.2))
    assert "INIT Speed 0 m/s is below the ground's own speed" in err
    said = float(re.search(r"Lat 28.2 \(([0-9.]+) m/s", err).group(1))
    assert said == pytest.approx(ground, abs=0.01)


# ---- item 9: run ids ----------------------------------------------------------------
@pytest.mark.parametrize("run_id", ["../escaped", "/tmp/abs", "a/b", "a\nb", ".hidden",
                                    "..", "-x", "caf\u00e9", ""])
def test_a_run_id_cannot_leave_the_out_folder(run_id, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", str(MISSION), "--link", "sil", f"--run-id={run_id}", "--out", str(out)]
    assert cli.main(argv) == 2
    assert "run id" in error_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["..", "../../etc", ".hidden", "a\nb", "\u00e9" * 300, "-"])
def test_the_default_run_id_is_valid_whatever_the_mission_name(name):
    from moonloop.reports import check_run_id, make_run_id
    check_run_id(make_run_id(name, "serial:/dev/ttyUSB0@115200"))


def test_the_library_refuses_a_forged_run_id_too(tmp_path):
    from moonloop.reports import ReportError, new_run_dir
    with pytest.raises(ReportError):
        new_run_dir(tmp_path / "out", "../escaped")
    assert not (tmp_path / "escaped").exists()


# ---- items 8 and 9: names in the transcript -----------------------------------------
def test_a_non_ascii_mission_with_a_newline_in_its_name_runs(tmp_path):
    mission = tmp_path / "miss\u00e3o.toml"
    text = MISSION.read_text().replace('name = "wikilauncher"',
                                       'name = "lan\u00e7ador\\n0.1 > DATA,forged"')
    assert text != MISSION.read_text()
    mission.write_text(text, encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "moonloop", "run", str(mission), "--link",
                           "sil", "--blackbox", FAKE, "--duration", "1", "--out",
                           str(tmp_path / "out"), "--run-id", "u", "--no-plots"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    run = tmp_path / "out" / "u"
    summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
    assert summary["mission"] == "lan\u00e7ador\n0.1 > DATA,forged"
    raw = (run / "transcript.txt").read_bytes()
    assert raw.isascii()
    lines = raw.decode("ascii").splitlines()
    assert "# mission: lan\\xc3\\xa7ador\\n0.1 > DATA,forged" in lines
    assert not any(line.startswith("0.1 > DATA,forged") for line in lines)
    sent = [e for e in read_transcript(run / "transcript.txt") if e.kind == ">"]
    assert all(e.wire.startswith((b"INIT,", b"DATA,", b"DIAG")) for e in sent)
    assert sum(e.wire.startswith(b"DATA,") for e in sent) == 20


def test_a_raw_non_ascii_byte_in_a_transcript_is_read_as_that_byte(tmp_path):
    path = tmp_path / "t.txt"
    path.write_bytes(b"# moonloop transcript 1\n# mission: caf\xc3\xa9\n"
                     b"0.000001 > DATA,0,\xe9\\0\n")
    (entry,) = list(read_transcript(path))
    assert entry.wire == b"DATA,0,\xe9\x00"


# ---- item 13: sil from anywhere ---------------------------------------------------
def test_the_sil_link_finds_its_binary_from_any_directory(tmp_path):
    from moonloop.transports.sil import DEFAULT_BLACKBOX
    assert DEFAULT_BLACKBOX == ROOT / "build" / "native" / "blackbox"
    assert DEFAULT_BLACKBOX.is_file(), "make native"
    proc = subprocess.run([sys.executable, "-m", "moonloop", "run", str(MISSION), "--link",
                           "sil", "--duration", "1", "--out", "o", "--run-id", "s",
                           "--no-plots", "--quiet"],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "s" / "summary.json").read_text())["steps"] == 20


# ---- item 17: the CLI ---------------------------------------------------------------
def test_expect_fails_a_run_that_ends_otherwise(tmp_path, capsys):
    base = ["run", str(MISSION), "--link", "sil", "--blackbox", FAKE, "--duration", "1",
            "--out", str(tmp_path), "--no-plots", "--quiet"]
    assert cli.main(base + ["--expect", "duration"]) == 0
    assert cli.main(base + ["--expect", "orbit"]) == 4
    assert error_line(capsys) == "moonloop run: expected orbit, the run ended duration"


def test_expect_takes_every_outcome_of_the_simulator():
    from moonloop.sim import satellite
    assert set(cli._outcomes()) == set(simulator.OUTCOMES) | set(satellite.OUTCOMES)


@pytest.mark.parametrize("argv", [["run", "m.toml", "--link", "sil", "-v"],
                                  ["replay", "t.txt", "-v", "--link", "sil"],
                                  ["plot", "dir", "--verbose"],
                                  ["-v", "plot", "dir"]])
def test_verbose_goes_before_or_after_the_sub_command(argv):
    assert cli.build_parser(analyze=False).parse_args(argv).verbose is True


def test_verbose_goes_after_an_analysis_too():
    parser = cli.build_parser(analyze=True)
    args = parser.parse_args(["analyze", "faulttree", "missions/wikilauncher-faults.toml", "-v"])
    assert args.verbose is True


def test_without_verbose_it_is_off():
    assert cli.build_parser(analyze=False).parse_args(["plot", "dir"]).verbose is False


def test_python_dash_m_moonloop_is_the_cli():
    proc = subprocess.run([sys.executable, "-m", "moonloop", "--version"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and proc.stdout.startswith("moonloop ")


def test_help_imports_neither_scipy_nor_control_nor_matplotlib():
    code = ("import sys\nfrom moonloop import cli\n"
            "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('scipy', 'control', 'matplotlib', 'numpy')"
            " if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def test_a_serial_port_that_does_not_exist_is_bad_input(tmp_path, capsys):
    argv = ["run", str(MISSION), "--link", "serial:/dev/moonloop-nope@115200",
            "--out", str(tmp_path / "out")]
    assert cli.main(argv) == 2
    assert error_line(capsys) == ("moonloop run: error: link "
                                  "'serial:/dev/moonloop-nope@115200': no serial port "
                                  "/dev/moonloop-nope")
    assert not (tmp_path / "out").exists()


# ---- item 4: more stages than the firmware takes -----------------------------------
FIVE_STAGES = ("INIT, .05,2007-06-26,12:09:00, 28.2,-16.6, 0, 409.895238938115, 87.2, 15, 88, "
               "15000, 91000, 4, 50.02, 5, 10, 1, 500, 1, 10, 1, 500, 1, 10, 1, 500, 1, "
               "10, 1, 500, 1, 10, 1, 500, 1, .02")


@pytest.mark.parametrize("link", ["sil", "simavr", "sil:launcher"])
def test_more_stages_than_the_firmware_holds_are_refused(link, tmp_path, capsys):
    argv = ["run", "--init", FIVE_STAGES, "--link", link, "--out", str(tmp_path)]
    assert cli.main(argv) == 2
    assert "INIT has 5 stages; moonloop's firmware takes at most 4" in error_line(capsys)
    assert list(tmp_path.iterdir()) == []
