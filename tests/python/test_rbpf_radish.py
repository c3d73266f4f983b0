"""The RBPF on the hardest shared Radish log (aces: a first loop of about 170 m of corridors), run as
the algorithm bench runs it (the logs' profile, default seed). Skipped without the shared data."""
from __future__ import annotations

from pathlib import Path

import pytest

from rangeslam.benchmarks.algorithms import run_one
from rangeslam.native import shared_data


def test_rbpf_holds_aces_within_15_cm_with_the_radish_profile(tmp_path: Path) -> None:
    log = shared_data() / "radish" / "aces-noisy.log.gz"
    if not log.is_file():
        pytest.skip(f"{log} not present (set RANGESLAM_SHARED_DATA)")
    row = run_one("rbpf", "aces", log, None, {}, tmp_path)
    assert row.error is None, row.error
    assert row.ate_rmse_m is not None and row.ate_rmse_m <= 0.15  # measured: 0.102 m
    assert row.particles_collapsed == 0  # the profile's pool is large enough
