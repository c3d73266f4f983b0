"""`rangeslam eval` on the command line: output, JSON, overlay, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from rangeslam.cli import main
from rangeslam.evaluation import save_map
from rangeslam.evaluation import synthetic as syn


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    d = tmp_path_factory.mktemp("eval_cli")
    rng = np.random.default_rng(4)
    pts = syn.sample_segments(syn.floor_plan(rng), 0.025)
    gt = save_map(syn.render(pts, 0.05), d / "gt.pgm")
    truth = syn.random_transform(rng)
    slam = save_map(syn.render_in_map_frame(syn.add_furniture(pts, rng, 3, 0.025), truth, 0.05), d / "map.pgm")
    return d, gt, slam, truth


def test_eval_prints_writes_json_and_overlay(maps, capsys):
    d, gt, slam, truth = maps
    rc = main(["eval", "--map", str(slam), "--gt", str(gt), "--json", str(d / "out" / "e.json"),
               "--overlay", str(d / "out" / "o.png")])
    assert rc == 0
    out = capsys.readouterr().out
    doc = json.loads((d / "out" / "e.json").read_text())
    assert f"chamfer_mean_m: {doc['chamfer_mean_m']:.6f}" in out
    assert f"chamfer_median_m: {doc['chamfer_median_m']:.6f}" in out
    assert doc["chamfer_mean_m"] == pytest.approx(
        0.5 * (doc["map_to_gt"]["mean_m"] + doc["gt_to_map"]["mean_m"]))
    p = doc["percentiles_m"]
    assert list(p) == ["p50", "p90", "p95", "p99"] and p["p50"] <= p["p90"] <= p["p95"] <= p["p99"]
    assert p["p50"] == pytest.approx(doc["chamfer_median_m"])
    assert doc["transform"]["theta_rad"] == pytest.approx(truth.theta_rad, abs=0.0035)
    assert doc["preprocessing"]["map"]["furniture_components_removed"] == 3
    assert len(doc["hypotheses"]) == 8 and doc["robust_cost"] == min(h["cost"] for h in doc["hypotheses"])
    assert set(doc["timings_s"]) >= {"coarse_s", "refine_s", "total_s"}
    with Image.open(d / "out" / "o.png") as im:
        assert im.size[0] > 300 and im.size[1] > 300
        px = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    red = ((px[:, 0] > 150) & (px[:, 1] < 90) & (px[:, 2] < 90)).sum()
    blue = ((px[:, 2] > 150) & (px[:, 0] < 90)).sum()
    assert red > 100 and blue > 100


def test_eval_options_reach_the_rules(maps, capsys):
    d, gt, slam, _ = maps
    rc = main(["eval", "--map", str(slam), "--gt", str(gt), "--no-furniture-filter", "--loss", "huber",
               "--hypotheses", "3", "--json", str(d / "o2.json")])
    assert rc == 0
    doc = json.loads((d / "o2.json").read_text())
    assert "furniture_cells_removed" not in doc["preprocessing"]["map"]
    assert len(doc["hypotheses"]) == 3


def test_eval_bad_input_exits_non_zero_with_a_message(maps, tmp_path, capsys):
    _, gt, _, _ = maps
    (tmp_path / "bad.yaml").write_text("image: m.pgm\norigin: [0, 0, 0]\n")
    assert main(["eval", "--map", str(tmp_path / "bad.yaml"), "--gt", str(gt)]) == 1
    assert "missing key(s) resolution" in capsys.readouterr().err
    assert main(["eval", "--map", str(tmp_path / "none.yaml"), "--gt", str(gt)]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["eval", "--map", str(gt), "--gt", str(gt), "--no-global-search"]) == 1
    assert "--no-global-search needs --initial-guess" in capsys.readouterr().err


def test_eval_help_has_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", "--help"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_eval_takes_the_map_picture_and_finds_its_yaml(maps, capsys):
    d, gt, slam, _ = maps
    assert main(["eval", "--map", str(slam.with_suffix(".pgm")), "--gt", str(gt)]) == 0
    assert "chamfer_mean_m:" in capsys.readouterr().out
    lonely = d / "lonely.pgm"
    lonely.write_bytes(slam.with_suffix(".pgm").read_bytes())
    assert main(["eval", "--map", str(lonely), "--gt", str(gt)]) == 1
    assert "no lonely.yaml beside it" in capsys.readouterr().err
