"""The preprocessing rules: specks, furniture, wall surfaces, component linking."""

from __future__ import annotations

import numpy as np
import pytest
from rangeslam.errors import InputError
from rangeslam.evaluation import OccupancyMap, PreprocessOptions
from rangeslam.evaluation.preprocess import prepare_map, resample_points

RES = 0.05


def _map(img_occ: np.ndarray) -> OccupancyMap:
    img = np.where(img_occ, 0, 254).astype(np.uint8)
    return OccupancyMap(img, RES, (0.0, 0.0, 0.0))


def _room() -> np.ndarray:
    occ = np.zeros((120, 160), dtype=bool)  # 8 x 6 m
    occ[10, 10:150] = occ[110, 10:150] = True
    occ[10:111, 10] = occ[10:111, 150] = True
    return occ


def _box(occ: np.ndarray, r0: int, c0: int, size: int) -> None:
    occ[r0, c0:c0 + size] = occ[r0 + size - 1, c0:c0 + size] = True
    occ[r0:r0 + size, c0] = occ[r0:r0 + size, c0 + size - 1] = True


def test_specks_are_removed_and_counted():
    occ = _room()
    occ[50, 50] = occ[70, 90] = True  # single hits
    p = prepare_map(_map(occ), PreprocessOptions(furniture_filter=False), "m")
    assert p.counts["speck_components_removed"] == 2
    assert p.counts["speck_cells_removed"] == 2
    assert p.counts["kept_cells"] == _room().sum()


def test_furniture_rule_drops_isolated_blobs_only():
    occ = _room()
    _box(occ, 50, 50, 12)  # 0.6 m box in the middle of the room: furniture
    _box(occ, 12, 100, 12)  # a box against the wall: supported, kept
    occ[60, 100:120] = True  # a 1 m straight piece (a broken wall): line-like, kept
    p = prepare_map(_map(occ), PreprocessOptions(), "m")
    assert p.counts["furniture_components_removed"] == 1
    assert p.counts["furniture_cells_removed"] == 44
    assert not p.mask[50:62, 50:62].any()
    assert p.mask[12:24, 100:112].any() and p.mask[60, 100:120].all()


def test_furniture_rule_respects_its_parameters():
    occ = _room()
    _box(occ, 50, 50, 12)
    big = prepare_map(_map(occ), PreprocessOptions(furniture_max_extent_m=0.5), "m")
    assert "furniture_cells_removed" not in big.counts or big.counts["furniture_cells_removed"] == 0
    wide_gap = prepare_map(_map(occ), PreprocessOptions(wall_support_gap_m=5.0), "m")
    assert wide_gap.counts["furniture_cells_removed"] == 0


def test_furniture_rule_is_skipped_on_a_map_of_fragments():
    occ = np.zeros((200, 200), dtype=bool)
    for r in range(20, 180, 30):
        for c in range(20, 180, 30):
            _box(occ, r, c, 10)
    occ[5, 5:100] = True  # one wall, so the rule has something to measure against
    p = prepare_map(_map(occ), PreprocessOptions(), "m")
    assert any("furniture rule skipped: it would remove" in n for n in p.notes)
    assert p.counts["kept_cells"] == occ.sum()


def test_surface_rule_drops_the_hidden_interior_of_thick_walls():
    occ = np.zeros((60, 60), dtype=bool)
    occ[20:25, 5:55] = True  # a 5-cell thick wall
    p = prepare_map(_map(occ), PreprocessOptions.for_ground_truth(), "gt")
    # Rows 21..23 inside, minus their end cells which face free space.
    assert p.counts["interior_cells_removed"] == 3 * 48
    assert p.mask[20].sum() == 50 and p.mask[24].sum() == 50 and p.mask[22].sum() == 2


def test_speckled_wall_is_one_component():
    occ = np.zeros((40, 200), dtype=bool)
    occ[20, 0:200:2] = True  # every other cell: a noisy wall
    linked = prepare_map(_map(occ), PreprocessOptions(), "m")
    assert linked.counts["components"] == 1 and linked.counts["kept_cells"] == 100
    plain = prepare_map(_map(occ), PreprocessOptions(link_distance_m=0.0, min_component_area_m2=0.0), "m")
    assert plain.counts["components"] == 100
    # Unlinked, every cell is a speck, and a map with nothing left is refused.
    with pytest.raises(InputError, match="only 0 occupied cells survive preprocessing"):
        prepare_map(_map(occ), PreprocessOptions(link_distance_m=0.0), "m")


def test_resample_points_keeps_one_centroid_per_cell():
    pts = np.array([[0.01, 0.01], [0.03, 0.02], [0.12, 0.01]])
    out = resample_points(pts, 0.05)
    assert out.tolist() == [[0.02, 0.015], [0.12, 0.01]]
