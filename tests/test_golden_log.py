"""`borea sim` writes the same log, byte for byte, as the code before the last refactor did.

The hashes in ``tests/data/golden_logs.json`` come from a ``borea sim`` run of the commit named there.
A refactor must keep them; a change of GNC or plant behaviour updates them in a commit that says why.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from borea_sim.config import config_dir
from borea_sim.mission.scenario import load_scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_logs.json").read_text())


@pytest.mark.parametrize("grade", ["datasheet", "ideal"])
def test_sim_log_is_byte_identical_to_the_golden_log(tmp_path, grade):
    cfg = load_sim_config()
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    result = run_batch(cfg, sc, duration_s=30.0, seed=1, ideal_sensors=grade == "ideal")
    result.log.write_csv(tmp_path / "log.csv")
    digest = hashlib.sha256((tmp_path / "log.csv").read_bytes()).hexdigest()
    assert digest == GOLDEN[grade], f"{grade} log differs from the golden log ({GOLDEN['_comment']})"


def test_write_csv_writes_the_bytes_of_np_savetxt(tmp_path):
    """The one-format writer is ``np.savetxt(fmt="%.17g")`` byte for byte: NaN, ±inf, −0, extremes, empty."""
    import numpy as np

    from borea_sim.mission.flight_log import COLUMNS, FlightLog

    rng = np.random.default_rng(5)
    for n in (0, 1, 7):
        log = FlightLog(n)
        log.data = rng.standard_normal((n, len(COLUMNS))) * 10.0 ** rng.integers(-300, 300, (n, len(COLUMNS)))
        if n:
            log.data[0, :5] = [np.nan, np.inf, -np.inf, -0.0, 5e-324]
        log.n = n
        log.write_csv(tmp_path / "a.csv")
        np.savetxt(tmp_path / "b.csv", log.data, delimiter=",", header=",".join(COLUMNS), comments="",
                   fmt="%.17g")
        assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
