"""ATE after an SE(2) fit and relation errors: exact values on constructed trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rangeslam.errors import InputError
from rangeslam.trajectory import (
    Trajectory,
    apply_se2,
    ate_se2,
    evaluate,
    fit_se2,
    match,
    relation_errors,
    relation_pairs,
)


def _wiggly(n: int = 50) -> np.ndarray:
    t = np.linspace(0.0, 6.0, n)
    return np.stack([3.0 * np.cos(t) + 0.3 * t, 2.0 * np.sin(1.3 * t), np.sin(t)], axis=1)


def test_rigidly_moved_trajectory_has_zero_ate_and_the_fit_recovers_the_motion():
    ref = _wiggly()
    est = apply_se2(0.7, np.array([5.0, -2.0]), ref)
    a = ate_se2(est, ref)
    assert a["n"] == 50
    assert a["rmse_m"] < 1e-12 and a["max_m"] < 1e-12
    assert a["rot_rmse_deg"] < 1e-10
    # est -> ref is the inverse motion: rotation -0.7, translation -R(-0.7) (5, -2)
    assert a["fit"]["theta_rad"] == pytest.approx(-0.7, abs=1e-12)
    c, s = math.cos(-0.7), math.sin(-0.7)
    assert a["fit"]["tx_m"] == pytest.approx(-(c * 5.0 - s * -2.0), abs=1e-12)
    assert a["fit"]["ty_m"] == pytest.approx(-(s * 5.0 + c * -2.0), abs=1e-12)


def test_radial_offsets_give_the_exact_rmse():
    # corners of a square pushed outwards by 0.3 m (two) and 0.4 m (two): by symmetry the best
    # fit is the identity, so the residuals are exactly the offsets
    ref = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]])
    push = np.array([0.3, 0.4, 0.3, 0.4])
    est = ref.copy()
    est[:, :2] *= (1.0 + push / math.sqrt(2.0))[:, None]
    a = ate_se2(est, ref)
    assert a["rmse_m"] == pytest.approx(math.sqrt((0.09 + 0.16) / 2.0), abs=1e-12)
    assert a["mean_m"] == pytest.approx(0.35, abs=1e-12)
    assert a["median_m"] == pytest.approx(0.35, abs=1e-12)
    assert a["max_m"] == pytest.approx(0.4, abs=1e-12)
    assert a["fit"]["theta_rad"] == pytest.approx(0.0, abs=1e-12)


def test_fit_is_least_squares_against_a_perturbed_optimum():
    rng = np.random.default_rng(3)
    src = rng.normal(size=(30, 2))
    dst = src @ np.array([[0.0, -1.0], [1.0, 0.0]]).T + [1.0, 2.0] + rng.normal(scale=0.05, size=(30, 2))
    th, t = fit_se2(src, dst)

    def cost(theta: float, tt: np.ndarray) -> float:
        c, s = math.cos(theta), math.sin(theta)
        return float(np.sum((src @ np.array([[c, -s], [s, c]]).T + tt - dst) ** 2))

    best = cost(th, t)
    for d in (1e-3, -1e-3):
        assert cost(th + d, t) > best
        assert cost(th, t + [d, 0.0]) > best
        assert cost(th, t + [0.0, d]) > best


def test_relation_errors_of_a_stretched_straight_line():
    ref = np.stack([np.arange(11.0), np.zeros(11), np.zeros(11)], axis=1)
    est = ref.copy()
    est[:, 0] *= 1.1  # every metre measured as 1.1 m
    cons = relation_errors(est, ref, relation_pairs(ref, None))
    assert cons["pairs"] == 10
    assert cons["trans_abs_m"]["mean"] == pytest.approx(0.1, abs=1e-12)
    assert cons["trans_abs_m"]["std"] == pytest.approx(0.0, abs=1e-12)
    assert cons["trans_sqr_m2"]["mean"] == pytest.approx(0.01, abs=1e-12)
    assert cons["rot_abs_deg"]["mean"] == 0.0
    far = relation_errors(est, ref, relation_pairs(ref, 10.0))
    assert far["pairs"] == 1
    assert far["trans_abs_m"]["mean"] == pytest.approx(1.0, abs=1e-12)
    one = relation_pairs(ref, 2.5)
    assert one.tolist()[:2] == [[0, 3], [1, 4]] and len(one) == 8


def test_relation_rotation_error_and_sample_std():
    # reference turns 10 deg per step, the estimate 12 deg and then 10 deg alternately
    n = 7
    ref = np.zeros((n, 3))
    est = np.zeros((n, 3))
    for k in range(1, n):
        ref[k, 2] = ref[k - 1, 2] + math.radians(10.0)
        est[k, 2] = est[k - 1, 2] + math.radians(12.0 if k % 2 else 10.0)
    r = relation_errors(est, ref, relation_pairs(ref, None))
    errs = np.array([2.0, 0.0, 2.0, 0.0, 2.0, 0.0])
    assert r["rot_abs_deg"]["mean"] == pytest.approx(1.0, abs=1e-9)
    assert r["rot_abs_deg"]["std"] == pytest.approx(float(np.std(errs, ddof=1)), abs=1e-9)
    assert r["rot_sqr_deg2"]["mean"] == pytest.approx(2.0, abs=1e-9)
    assert r["trans_abs_m"]["mean"] == 0.0


def test_mismatched_lengths_are_a_clear_error():
    a = Trajectory(np.arange(5.0), np.zeros((5, 3)))
    b = Trajectory(np.arange(7.0), np.zeros((7, 3)))
    with pytest.raises(InputError, match="trajectory has 5 poses and the reference 7 scans"):
        match(a, b, by="index")
    with pytest.raises(InputError, match="5 estimated, 7 reference"):
        ate_se2(a.poses, b.poses)
    far = Trajectory(np.arange(5.0) + 100.0, np.zeros((5, 3)))
    with pytest.raises(InputError, match="only 0 of 5 poses match"):
        match(far, b, by="auto")


def test_stamp_matching_pairs_nearest_within_tolerance():
    ref = Trajectory(np.array([0.0, 1.0, 2.0, 3.0, 4.0]), _wiggly(5))
    est = Trajectory(np.array([0.01, 1.98, 3.2, 4.0]), _wiggly(4))
    ie, ir = match(est, ref, by="stamp", max_dt=0.05)
    assert ie.tolist() == [0, 1, 3]
    assert ir.tolist() == [0, 2, 4]


def test_evaluate_skips_nan_rows():
    ref = _wiggly(20)
    est = ref.copy()
    est[3] = np.nan
    out = evaluate(est, ref)
    assert out["ate"]["n"] == 19 and out["ate"]["rmse_m"] < 1e-12
    assert out["relations"]["consecutive"]["pairs"] == 18
