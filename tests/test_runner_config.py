"""config/runner.yaml: the runners' waits are read from config, checked, and a bad file is one line."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from borea_ros.runner_config import load_runner_config
from borea_sim.config import ConfigError

REPO = Path(__file__).resolve().parents[1]


def test_shipped_waits_are_consistent() -> None:
    cfg = load_runner_config()
    r, c = cfg.runner, cfg.commands
    assert r.drain_quiet_s < r.drain_max_s
    assert c.setpoint_resend_s < c.setpoint_ack_timeout_s  # several resends inside the answer window
    assert r.stall_timeout_s < r.startup_timeout_s


def test_bad_value_is_a_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "runner.yaml"
    text = (REPO / "config" / "runner.yaml").read_text()
    bad.write_text(text.replace("drain_max_s: 2.0", "drain_max_s: -2.0"))
    with pytest.raises(ConfigError, match="drain_max_s") as err:
        load_runner_config(bad)
    assert "\n" not in str(err.value)


def test_run_sim_rejects_a_bad_runner_yaml(tmp_path: Path) -> None:
    """`borea run sim --config D` with a broken runner.yaml: exit 2, one line naming the file."""
    cfg = tmp_path / "config"
    shutil.copytree(REPO / "config", cfg)
    path = cfg / "runner.yaml"
    path.write_text(path.read_text().replace("recorder_batch: 512", "recorder_batch: many"))
    proc = subprocess.run([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--config", str(cfg),
                           "--duration", "1", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "runner.yaml" in lines[0] and "recorder_batch" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
