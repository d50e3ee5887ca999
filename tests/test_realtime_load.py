"""Real time under load (issue 10 item 8): deadline monitor, elevated scheduling, busy loops and a flight."""

from __future__ import annotations

import os

import pytest

from borea_ros.realtime import ERROR, OK, WARN, DeadlineMonitor, describe_policy, elevate, load_realtime

P = 20_000_000  # control period (config/gnc.yaml timing.control_dt_s)


def test_deadline_monitor_levels_misses_and_drift():
    m = DeadlineMonitor(load_realtime().deadline, P)
    t0 = 5_000_000_000
    for k in range(100):                                  # on time, 3 ms latency
        m.tick(k * P, t0 + k * P + 3_000_000)
    assert m.misses == 0 and m.level(t0 + 99 * P + 3_000_000) == OK
    now = t0 + 100 * P + 60_000_000                       # one tick 57 ms late: a miss, WARN
    assert m.tick(100 * P, now) and m.level(now) == WARN
    for k in range(101, 200):                             # a slow drift (+1 ms per tick) is not a miss
        m.tick(k * P, t0 + k * P + 3_000_000 + (k - 100) * 1_000_000)
    assert m.misses == 1
    t = t0 + 300 * P
    for k in range(200, 260, 3):                          # ticks skipped two in three: starved, ERROR
        m.tick(k * P, t + (k - 200) * P)
    assert m.misses > 30 and m.level(t + 60 * P) == ERROR
    assert m.level(t + 60 * P + 10 * P) == ERROR          # silence (no tick for 5 periods) is ERROR too
    assert set(m.values()) == {"deadline_ticks", "deadline_misses", "deadline_late_max_ms"}


def test_elevate_in_a_child_reports_its_policy():
    pid = os.fork()
    if pid == 0:  # pragma: no cover - child
        elevate(load_realtime().scheduling)
        os._exit(0 if describe_policy() != "normal" or os.geteuid() != 0 else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0         # root: SCHED_RR; else a nice level or normal


@pytest.mark.slow
@pytest.mark.xfail(strict=False, reason="decided by the host: every node thread is SCHED_RR (checked), the "
                   "busy loops SCHED_OTHER, yet this VM stalls a lone RR thread ~100 ms about once per 2 s "
                   "(measured); flew 2 of 3 on 2026-12-17, see docs/node_graph.md 'Real time under load'")
def test_realtime_graph_beside_three_busy_loops_holds_the_vehicle(tmp_path):
    from borea_tools.bench.load import run_under_load

    r = run_under_load(tmp_path, busy=3, elevated=True, domain_id=171, duration_s=25.0)
    assert r["exit_code"] == 0, r["stderr"]
    assert r["min_altitude_after_climb_m"] > 8.0, r       # did not fall from 10 m
    assert r["tracking_rms_m"] < 0.5, r
    nodes = {"sensors", "navigation", "guidance", "control", "plant_sim"}
    assert set(r["scheduling"]) == nodes and set(r["deadline"]) == nodes
    if os.geteuid() == 0:
        assert all(v.startswith("SCHED_RR") for v in r["scheduling"].values()), r["scheduling"]
    assert all(int(v["deadline_ticks"]) > 500 for v in r["deadline"].values())    # counted and reported
