"""Alignment and Chamfer scoring on a procedural floor plan (no shared data needed)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from rangeslam.evaluation import (
    EvalOptions,
    GroundTruth,
    PreprocessOptions,
    Transform2D,
    evaluate_occupancy_maps,
    transform_error,
)
from rangeslam.evaluation import synthetic as syn

RES = 0.05


@pytest.fixture(scope="module")
def plan():
    rng = np.random.default_rng(7)
    pts = syn.sample_segments(syn.floor_plan(rng), RES / 2)
    gt_map = syn.render(pts, RES)
    return pts, gt_map, GroundTruth(gt_map)


def _centroid(occ_map):
    rows, cols = np.nonzero(occ_map.occupied())
    return occ_map.cell_centres(rows, cols).mean(axis=0)


def test_chamfer_of_a_map_with_itself_is_zero(plan):
    _, gt_map, gt = plan
    opts = EvalOptions(map_rules=PreprocessOptions.for_ground_truth())  # identical point sets
    r = evaluate_occupancy_maps(gt_map, gt, opts)
    assert r.chamfer_mean_m < 1e-6
    assert r.chamfer_median_m < 1e-6
    assert max(r.percentiles.values()) < 1e-6
    assert abs(r.transform.x_m) < 1e-6 and abs(r.transform.y_m) < 1e-6 and abs(r.transform.theta_rad) < 1e-7
    assert r.map_to_gt.count == r.gt_to_map.count == gt.points.shape[0]
    # Default rules differ by the ground truth's surface rule: one junction cell here.
    r = evaluate_occupancy_maps(gt_map, gt)
    assert r.map_counts["kept_cells"] == r.gt_counts["kept_cells"] + r.gt_counts["interior_cells_removed"]
    assert r.chamfer_median_m < 1e-4 and r.chamfer_mean_m < 1e-4


def test_chamfer_grows_monotonically_with_injected_noise(plan):
    pts, _, gt = plan
    truth = Transform2D(1.5, -2.0, 0.7)
    means = []
    for sigma in (0.0, 0.01, 0.02, 0.04, 0.08):
        noisy = syn.add_noise(pts, sigma, np.random.default_rng(3)) if sigma else pts
        r = evaluate_occupancy_maps(syn.render_in_map_frame(noisy, truth, RES), gt)
        means.append(r.chamfer_mean_m)
    assert all(b > a for a, b in itertools.pairwise(means)), means
    # Re-rendering at another angle alone costs about a quarter cell; 8 cm noise costs several cm.
    assert 0.005 < means[0] < 0.5 * RES
    assert means[-1] > 0.04


def test_chamfer_grows_with_missing_walls(plan):
    pts, _, gt = plan
    truth = Transform2D(-3.0, 4.0, -2.0)
    means = [evaluate_occupancy_maps(syn.render_in_map_frame(
        syn.drop_walls(pts, f, np.random.default_rng(5)) if f else pts, truth, RES), gt).chamfer_mean_m
        for f in (0.0, 0.15, 0.3, 0.5)]
    assert all(b > a for a, b in itertools.pairwise(means)), means


@pytest.mark.parametrize("seed", [11, 12, 13, 14, 15, 16])
def test_random_rigid_offset_is_recovered(plan, seed):
    pts, _, gt = plan
    truth = syn.random_transform(np.random.default_rng(seed), max_offset_m=10.0)
    slam = syn.render_in_map_frame(pts, truth, RES)
    r = evaluate_occupancy_maps(slam, gt)
    et, er = transform_error(r.transform, truth, at=_centroid(slam))
    assert et <= 0.01, (truth, r.transform)
    assert er <= 0.2, (truth, r.transform)
    assert r.chamfer_mean_m < 0.5 * RES  # the re-rendering's quantisation floor


@pytest.mark.parametrize("kind", ["noise", "missing", "furniture", "bend", "combined"])
def test_degraded_map_is_aligned(plan, kind):
    pts, _, gt = plan
    rng = np.random.default_rng(100 + len(kind))
    kw = {"noise": {"noise_m": 0.05}, "missing": {"missing_fraction": 0.3}, "furniture": {"furniture": 6},
          "bend": {"bend_deg": 2.0},
          "combined": {"noise_m": 0.05, "missing_fraction": 0.3, "furniture": 6, "bend_deg": 2.0}}[kind]
    truth = syn.random_transform(rng)
    slam = syn.render_in_map_frame(syn.degrade(pts, rng, spacing_m=RES / 2, **kw), truth, RES)
    r = evaluate_occupancy_maps(slam, gt)
    et, er = transform_error(r.transform, truth, at=_centroid(slam))
    assert et <= 0.05, (kind, truth, r.transform)
    assert er <= 1.0, (kind, truth, r.transform)


def test_furniture_filter_removes_furniture_from_the_score(plan):
    pts, _, gt = plan
    rng = np.random.default_rng(21)
    truth = Transform2D(0.5, 0.5, 0.3)
    pieces = syn.furniture_pieces(pts, rng, 5, RES / 2)
    assert len(pieces) == 5
    slam = syn.render_in_map_frame(np.concatenate([pts, *pieces]), truth, RES)
    with_filter = evaluate_occupancy_maps(slam, gt)
    opts = EvalOptions()
    opts.map_rules.furniture_filter = False
    without = evaluate_occupancy_maps(slam, gt, opts)
    assert with_filter.map_counts["furniture_components_removed"] == 5
    assert "furniture_cells_removed" not in without.map_counts
    assert with_filter.map_to_gt.mean_m < 0.5 * without.map_to_gt.mean_m
    assert with_filter.map_to_gt.percentiles_m["p99"] < 0.05


def test_skip_coarse_refines_only_the_initial_guess(plan):
    pts, _, gt = plan
    truth = Transform2D(0.3, -0.2, math.radians(2.0))
    slam = syn.render_in_map_frame(pts, truth, RES)
    opts = EvalOptions(initial_guess=Transform2D(0.4, -0.1, math.radians(1.0)), skip_coarse=True)
    r = evaluate_occupancy_maps(slam, gt, opts)
    assert len(r.hypotheses) == 1 and r.hypotheses[0].coarse_score is None
    et, er = transform_error(r.transform, truth, at=_centroid(slam))
    assert et <= 0.01 and er <= 0.2


def test_transform_error_measures_displacement_at_the_given_point():
    truth = Transform2D(1.0, 2.0, 0.0)
    est = Transform2D(1.0, 2.0, math.radians(1.0))
    et0, er = transform_error(est, truth)
    assert et0 == pytest.approx(0.0) and er == pytest.approx(1.0)
    et, _ = transform_error(est, truth, at=np.array([10.0, 0.0]))
    assert et == pytest.approx(2 * 10.0 * math.sin(math.radians(0.5)))
