"""Typed view of config/runner.yaml: the runners' waits and the CLI request commands' timeouts."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

from borea_sim.config import load_config, spec

__all__ = ["CommandParams", "RunnerConfig", "RunnerParams", "load_runner_config"]


@dataclass(frozen=True)
class RunnerParams:
    """``runner``: how `borea run` waits for its nodes and batches the lockstep recorder."""

    stop_grace_s: float = spec(gt=0.0, le=600.0)
    stall_timeout_s: float = spec(gt=0.0)
    startup_timeout_s: float = spec(gt=0.0)
    drain_quiet_s: float = spec(gt=0.0, le=60.0)
    drain_max_s: float = spec(gt=0.0, le=600.0)
    recorder_coalesce_s: float = spec(ge=0.0, le=1.0)
    recorder_batch: int = spec(ge=1)


@dataclass(frozen=True)
class CommandParams:
    """``commands``: how long `borea arm` / `borea setpoint` wait for their answers."""

    arm_timeout_s: float = spec(gt=0.0)
    setpoint_ack_timeout_s: float = spec(gt=0.0)
    setpoint_resend_s: float = spec(gt=0.0)


@dataclass(frozen=True)
class RunnerConfig:
    runner: RunnerParams
    commands: CommandParams


@cache
def load_runner_config(path: str | Path | None = None) -> RunnerConfig:
    """config/runner.yaml (or ``path``); one-line ConfigError on bad input. Cached: read once per process."""
    return load_config(RunnerConfig, "runner.yaml", path)
