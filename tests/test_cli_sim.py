"""`borea sim` outputs and its handling of bad input (one line on stderr, exit 2, no traceback)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from borea_sim.config import config_dir
from borea_sim.mission.figures import FIGURES
from borea_sim.mission.flight_log import read_log

pytestmark = pytest.mark.slow  # every test here runs `borea sim` as a process

PAPER = str(config_dir() / "scenarios" / "paper.yaml")
REQUIRED = ["t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "x_ref",
            "y_ref", "z_ref", "x_est", "y_est", "z_est", "ex_model", "ey_model", "ez_model", "f1", "f2", "f3",
            "f4", "w1", "w2", "w3", "w4"]
SUMMARY = ["scenario", "seed", "duration_s", "plant_dt_s", "control_dt_s", "wall_s", "real_time_factor",
           "final_position_m", "tracking_error_m", "navigation_error_m", "model_error_m", "max_tilt_deg",
           "rotor_saturation_fraction"]


def borea(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], capture_output=True, text=True,
                          timeout=300)


def test_sim_writes_log_summary_and_figures(tmp_path: Path):
    out = tmp_path / "o"
    r = borea("sim", "--scenario", PAPER, "--out", str(out), "--duration", "4", "--seed", "3", "-q",
              "--figures", "wait")
    assert r.returncode == 0, r.stderr
    cols = read_log(out / "log.csv")
    assert all(c in cols for c in REQUIRED)
    assert len(cols["t"]) == 201 and cols["t"][1] == pytest.approx(0.02)
    q = [cols[k] for k in ("qw", "qx", "qy", "qz")]
    assert max(abs(sum(v ** 2 for v in qq) - 1.0) for qq in zip(*q)) < 1e-9
    s = json.loads((out / "summary.json").read_text())
    assert all(k in s for k in SUMMARY)
    assert s["seed"] == 3 and s["duration_s"] == 4.0 and s["plant_dt_s"] == 0.005
    assert set(s["tracking_error_m"]) == {"rms", "max"} and len(s["tracking_error_m"]["rms"]) == 3
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000


def _write(tmp_path: Path, text: str) -> str:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("text,needle", [
    ("name: x\ndescription: y\nduration_s: [1\n", "malformed YAML"),
    ("name: x\ndescription: y\nduration_s: 10\nseed: 1\nbogus: 3\n", "unknown key 'bogus'"),
    ("name: x\ndescription: y\nduration_s: .nan\nseed: 1\n", "finite"),
    ("name: x\ndescription: y\nduration_s: -5\nseed: 1\n", "must be > 0"),
    ("name: x\ndescription: y\nduration_s: 5\nseed: 1\nsetpoints:\n  - {t_s: 0, position_m: [0, 0]}\n",
     "expected 3 items"),
])
def test_bad_scenarios_one_line_exit_2(tmp_path: Path, text: str, needle: str):
    r = borea("sim", "--scenario", _write(tmp_path, text), "--out", str(tmp_path / "o"), "-q")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_missing_scenario_and_bad_arguments(tmp_path: Path):
    r = borea("sim", "--scenario", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "file not found" in r.stderr and "Traceback" not in r.stderr
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path / "o"), "--duration", "nan")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_out_that_is_a_file_is_one_line_exit_2(tmp_path: Path):
    (tmp_path / "taken").write_text("not a directory")
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path / "taken"), "--duration", "1", "-q")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "File exists" in lines[0], r.stderr
    assert (tmp_path / "taken").read_text() == "not a directory"


def test_bad_config_directory_value(tmp_path: Path):
    import shutil

    d = tmp_path / "cfg"
    shutil.copytree(config_dir(), d)
    gnc = (d / "gnc.yaml").read_text().replace("control_dt_s: 0.02", "control_dt_s: 0.013")
    (d / "gnc.yaml").write_text(gnc)
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path / "o"), "--config", str(d), "-q")
    assert r.returncode == 2 and "multiple of plant_dt_s" in r.stderr and "Traceback" not in r.stderr


def test_vehicle_emulator_takes_its_own_options():
    r = borea("vehicle-emulator", "--mavlink", "udpout:127.0.0.1:9", "--drop", "2")
    assert r.returncode == 2 and "probability" in r.stderr and "Traceback" not in r.stderr
    r = borea("vehicle-emulator", "--help")
    assert r.returncode == 0 and "--garbage" in r.stdout


def test_graph_and_batch_print_one_flight_summary(capsys):
    """`borea sim` and `borea run sim` print the same accuracy lines (one printer); a miss says so."""
    from borea_ros.commands import print_flight_summary

    s = {"scenario": "paper", "seed": 1, "duration_s": 10.0, "wall_s": 0.5, "real_time_factor": 20.0,
         "tracking_error_m": {"rms": [0.05, 0.04, 0.02], "max": [0.1, 0.1, 0.05]},
         "navigation_error_m": {"rms": [0.03, 0.02, 0.01], "max": [0.06, 0.05, 0.04]},
         "model_error_m": {"rms": [0.02, 0.02, 0.01], "max": [0.08, 0.06, 0.06]},
         "max_tilt_deg": 7.9, "rotor_saturation_fraction": 0.004,
         "targets": [{"t_s": 9.5, "target_m": [0.0, 0.0, 30.0], "error_m": 1.5, "reached": False}]}
    print_flight_summary(s, "out/x", header="graph graph-lockstep: 10.0 s sim in 0.50 s wall")
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "graph graph-lockstep: 10.0 s sim in 0.50 s wall"
    assert "0.050" in out[1] and "[MISS]" in out[-2] and out[-1] == "  outputs in out/x"


def _living_children(pid: int) -> set[int]:
    kids = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                kids.add(int(d.name))
    return kids


def test_sim_log_csv_is_the_same_bytes_streamed_or_written_at_the_end(tmp_path: Path):
    """log.csv is formatted by a writer process during the flight (borea_sim/mission/log_stream.py);
    the bytes are those of FlightLog.write_csv of the same flight, as when it is written at the end."""
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    args = ("sim", "--scenario", PAPER, "--duration", "12", "--seed", "5", "-q", "--figures", "none")
    r = borea(*args, "--out", str(tmp_path / "streamed"))
    assert r.returncode == 0, r.stderr
    off = subprocess.run([sys.executable, "-m", "borea_ros.cli", *args, "--out", str(tmp_path / "end")],
                         capture_output=True, text=True, timeout=300,
                         env={**os.environ, "BOREA_LOG_STREAM": "0"})
    assert off.returncode == 0, off.stderr
    flight = run_batch(load_sim_config(), load_scenario(PAPER), seed=5, duration_s=12.0)
    flight.log.write_csv(tmp_path / "x.csv")
    streamed = (tmp_path / "streamed" / "log.csv").read_bytes()
    assert streamed == (tmp_path / "end" / "log.csv").read_bytes() == (tmp_path / "x.csv").read_bytes()
    assert sorted(p.name for p in (tmp_path / "streamed").iterdir()) == ["log.csv", "summary.json"]


def test_ctrl_c_exits_130_and_leaves_no_writer_process(tmp_path: Path):
    """SIGINT to the process group (a terminal's Ctrl-C) mid-flight: exit 130 with one line, the
    log's writer process is gone, no partial log.csv (and the output directory it made is removed)."""
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "sim", "--scenario", PAPER,
                          "--out", str(out), "--duration", "600", "-q", "--figures", "none"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (writers := _living_children(p.pid)) and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.05)
        assert writers, "no writer process started"
        time.sleep(0.5)  # mid-flight: the writer has written part of the log
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    for w in writers:
        assert not Path(f"/proc/{w}").exists()
    assert not out.exists()
