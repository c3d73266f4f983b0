"""Map loading and the refusal of bad input, for `rangeslam eval`."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rangeslam.errors import InputError
from rangeslam.evaluation import (
    GroundTruth,
    OccupancyMap,
    evaluate_maps,
    evaluate_occupancy_maps,
    load_map,
    save_map,
    transform_error,
)
from rangeslam.evaluation import synthetic as syn


@pytest.fixture(scope="module")
def plan_points():
    return syn.sample_segments(syn.floor_plan(np.random.default_rng(3)), 0.025)


def _write_yaml(path, **meta):
    lines = [f"{k}: {v}" for k, v in meta.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_save_and_load_round_trip(tmp_path, plan_points):
    m = syn.render(plan_points, 0.05)
    m.origin = (m.origin[0], m.origin[1], 0.25)
    y = save_map(m, tmp_path / "sub" / "m.pgm")
    back = load_map(y)
    assert back.image.dtype == np.uint8
    np.testing.assert_array_equal(back.image, m.image)
    assert back.resolution_m == 0.05 and back.origin == pytest.approx(m.origin)
    assert back.occupied().sum() == m.occupied().sum() > 100


def test_ascii_pgm_with_comments_and_maxval_15(tmp_path):
    (tmp_path / "a.pgm").write_text("P2\n# a comment\n3 2\n# another\n15\n0 15 15\n15 0 7\n")
    y = _write_yaml(tmp_path / "a.yaml", image="a.pgm", resolution=0.1, origin="[1.0, 2.0, 0.0]")
    m = load_map(y)
    assert m.image.tolist() == [[0, 255, 255], [255, 0, 119]]
    assert m.occupied().tolist() == [[True, False, False], [False, True, False]]
    assert m.free().tolist() == [[False, True, True], [True, False, False]]
    # Row 0 is the top: its centre is at y = origin + 1.5 cells.
    assert m.cell_centres(np.array([0]), np.array([0])).tolist() == [[pytest.approx(1.05), pytest.approx(2.15)]]


def test_negate_inverts_the_image_meaning(tmp_path):
    (tmp_path / "n.pgm").write_bytes(b"P5\n2 1\n255\n" + bytes([255, 0]))
    y = _write_yaml(tmp_path / "n.yaml", image="n.pgm", resolution=0.05, origin="[0, 0, 0]", negate=1)
    assert load_map(y).occupied().tolist() == [[True, False]]


@pytest.mark.parametrize("missing", ["image", "resolution", "origin"])
def test_yaml_with_missing_key_is_refused(tmp_path, missing):
    meta = {"image": "m.pgm", "resolution": 0.05, "origin": "[0, 0, 0]"}
    del meta[missing]
    y = _write_yaml(tmp_path / "m.yaml", **meta)
    with pytest.raises(InputError, match=f"missing key\\(s\\) {missing}"):
        load_map(y)


@pytest.mark.parametrize("text, message", [
    ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution must be positive"),
    ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", "origin must be"),
    ("image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n", "must be numbers"),
    ("- just\n- a list\n", "expected a mapping"),
    ("image: [unclosed\n", "not valid YAML"),
])
def test_malformed_yaml_is_refused(tmp_path, text, message):
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(InputError, match=message):
        load_map(tmp_path / "m.yaml")


def test_missing_image_and_missing_yaml_are_refused(tmp_path):
    y = _write_yaml(tmp_path / "m.yaml", image="nowhere.pgm", resolution=0.05, origin="[0, 0, 0]")
    with pytest.raises(InputError, match="nowhere.pgm does not exist"):
        load_map(y)
    with pytest.raises(InputError, match="does not exist"):
        load_map(tmp_path / "absent.yaml")


def test_truncated_pgm_is_refused(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n10 10\n255\n" + bytes(50))
    y = _write_yaml(tmp_path / "t.yaml", image="t.pgm", resolution=0.05, origin="[0, 0, 0]")
    with pytest.raises(InputError, match="truncated PGM raster"):
        load_map(y)


def test_empty_and_all_unknown_maps_are_refused(plan_points):
    gt = syn.render(plan_points, 0.05)
    unknown = OccupancyMap(np.full((50, 50), 205, np.uint8), 0.05, (0.0, 0.0, 0.0))
    free = OccupancyMap(np.full((50, 50), 254, np.uint8), 0.05, (0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="all unknown"):
        evaluate_occupancy_maps(unknown, gt)
    with pytest.raises(InputError, match="no occupied cells"):
        evaluate_occupancy_maps(free, gt)
    with pytest.raises(InputError, match="ground truth.*all unknown"):
        evaluate_occupancy_maps(gt, unknown)


def test_too_different_resolution_is_refused(plan_points):
    gt = syn.render(plan_points, 0.05)
    coarse = syn.render(plan_points, 0.25)
    with pytest.raises(InputError, match="differ by 5.0x"):
        evaluate_occupancy_maps(coarse, gt)


def test_other_resolution_is_resampled_and_aligned(plan_points):
    gt = GroundTruth(syn.render(plan_points, 0.05))
    truth = syn.random_transform(np.random.default_rng(8))
    slam = syn.render_in_map_frame(plan_points, truth, 0.1)
    r = evaluate_occupancy_maps(slam, gt)
    assert any("resampled from 0.1 m to 0.05 m" in n for n in r.notes)
    rows, cols = np.nonzero(slam.occupied())
    et, er = transform_error(r.transform, truth, at=slam.cell_centres(rows, cols).mean(axis=0))
    assert et < 0.02 and er < 0.3
    assert r.chamfer_mean_m < 0.05


def test_ground_truth_origin_yaw_is_part_of_the_transform(tmp_path, plan_points):
    m = syn.render(plan_points, 0.05)
    gt = OccupancyMap(m.image, m.resolution_m, (m.origin[0], m.origin[1], math.radians(30.0)))
    r = evaluate_occupancy_maps(m, gt)
    ox, oy = m.origin[0], m.origin[1]
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    assert r.transform.theta_deg == pytest.approx(30.0, abs=1e-3)
    assert r.transform.x_m == pytest.approx(ox - (c * ox - s * oy), abs=1e-3)
    assert r.transform.y_m == pytest.approx(oy - (s * ox + c * oy), abs=1e-3)
    assert r.chamfer_mean_m < 1e-3


def test_evaluate_maps_reads_yaml_paths(tmp_path, plan_points):
    gt_yaml = save_map(syn.render(plan_points, 0.05), tmp_path / "gt.pgm")
    truth = syn.random_transform(np.random.default_rng(9))
    map_yaml = save_map(syn.render_in_map_frame(plan_points, truth, 0.05), tmp_path / "map.pgm")
    r = evaluate_maps(map_yaml, gt_yaml)
    assert set(r.timings) >= {"load_s", "preprocess_s", "coarse_s", "refine_s", "chamfer_s", "total_s"}
    assert r.timings["total_s"] >= r.timings["refine_s"] > 0
    assert r.chamfer_mean_m < 0.025
    assert abs(math.degrees(r.transform.theta_rad - truth.theta_rad) + 360) % 360 < 0.2 or \
        abs(math.degrees(r.transform.theta_rad - truth.theta_rad)) < 0.2


def test_simulator_grid_maps_are_accepted(plan_points):
    m = syn.render(plan_points, 0.05)
    grid = np.flipud(np.where(m.occupied(), 100, 0)).astype(np.int8)

    class GridMap:  # the shape of rangeslam.sim.worlds.OccupancyGrid
        def __init__(self):
            self.grid, self.resolution, self.origin = grid, 0.05, m.origin

    r = evaluate_maps(GridMap(), m)
    assert r.chamfer_mean_m < 1e-4
    assert r.map_counts["occupied_cells"] == m.occupied().sum()
