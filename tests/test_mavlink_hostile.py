"""The live bridge on a hostile link (issue 10): a 1 MB/s junk flood, a spoofer on unsigned udpin, a
spoofer on a signed link. The bridge runs as its own process, the board (borea_tools.harness.fakeboard)
as another; every rejected byte and frame must be counted exactly, and the rotor link must keep its
rate."""

from __future__ import annotations

import pytest

from borea_tools.bench.mavlink import bridge_latency

pytestmark = pytest.mark.slow

RATE_MIN_HZ = 45.0   # issue 10: #139 at >= 45 Hz under the flood (control rate 50 Hz)
WINDOW_S = 4.0


def _counted_exactly(r: dict, spoof_counter: str = "wrong_address") -> None:
    """Every hostile byte/frame the board sent shows up in the bridge's counters.

    Exact when nothing was lost before the framer: no kernel drops (a full socket buffer) and no
    ``stale_input`` (datagrams the bridge shed unparsed because it fell behind, counted whole).
    """
    st = r["status"]
    assert "Traceback" not in r["bridge_stderr"], r["bridge_stderr"]
    if r["kernel_drops"] != 0:       # a full socket buffer loses datagrams before anyone can count them
        pytest.skip(f"the kernel dropped {r['kernel_drops']} datagrams: counts cannot be exact")
    junk, absurd, spoofed = (int(st["link.junk_bytes"]), int(st["bridge.implausible"]),
                             int(st[f"link.{spoof_counter}"]))
    if int(st["link.stale_input"]) == 0:   # nothing shed (the bridge kept up): exact
        assert (junk, absurd, spoofed) == (r["junk_sent"], r["absurd_sent"], r["spoof_frames"])
    else:                                  # shed datagrams are counted whole, unparsed
        assert junk <= r["junk_sent"] and absurd <= r["absurd_sent"] and spoofed <= r["spoof_frames"]
    rejected = sum(int(st[f"link.{k}"]) for k in ("unsigned", "wrong_address", "unpinned", "bad_crc",
                                                    "oversized", "stale_input", "foreign_source",
                                                    "not_for_us"))
    assert int(st["rejected_total"]) >= rejected + absurd


def _flown(r: dict) -> bool:
    sw = r["status_window"]
    return (r["cmd_rate_hz"] >= RATE_MIN_HZ and sw.get("armed") == "true" and sw.get("failsafe") == "none"
            and sw.get("link_healthy") == "true")


def _run(port: int, spoof_counter: str = "wrong_address", **kw) -> dict:
    """Best of two runs for the timing part (a shared machine can starve any process for 100 ms and
    trip the IMU-stale failsafe); the exact counts must hold in every run."""
    for _ in range(2):
        r = bridge_latency(domain_id=port - 25000, port=port, window_s=WINDOW_S, **kw)
        _counted_exactly(r, spoof_counter)
        if _flown(r):
            break
    return r


def test_junk_flood_at_1MBps_keeps_the_rotor_link_and_counts_every_rejection():
    r = _run(25171, flood_bps=1.2e6)
    assert r["flood_MB_s"] >= 1.0 and r["absurd_sent"] > 1000 and r["junk_sent"] > 1_000_000
    assert _flown(r), {k: v for k, v in r.items() if not k.startswith("status")}
    assert r["imu_delivered_pct"] >= 90.0 and r["imu_latency_median_ms"] < 5.0   # probe included
    st = r["status"]
    assert int(st["link.bad_data"]) > 0 and int(st["link.truncated"]) > 0   # visible on /borea/status
    assert st["last_rejection"].startswith(("IMU acceleration", "GNSS position"))


def test_spoofer_on_unsigned_udpin_has_no_effect():
    r = _run(25172, spoof_from="127.0.0.2")   # disarming heartbeats, ARM, ACKs, absurd IMU
    st = r["status"]
    assert r["spoof_frames"] > 100 and int(st["link.wrong_address"]) > 100
    assert _flown(r), {k: v for k, v in r.items() if not k.startswith("status")}
    assert st["last_arm_outcome"] == "none" and int(st["bridge.ignored"]) == 0   # the ARM never decoded
    assert int(st["bridge.implausible"]) == 0 and st["link.repinned"] == "0"


def test_spoofer_on_a_signed_link_has_no_effect(tmp_path):
    key = tmp_path / "borea.key"
    key.write_bytes(bytes(range(32)))
    r = _run(25173, "unsigned", spoof_from="127.0.0.2", signing_key_file=str(key))
    st = r["status"]
    assert r["spoof_frames"] > 100 and int(st["link.unsigned"]) > 100
    assert _flown(r), {k: v for k, v in r.items() if not k.startswith("status")}
    assert int(st["link.accepted"]) > 200 and st["last_arm_outcome"] == "none"
