"""The box world shared by the command-runner and report-page tests: an L-shaped room, the external
"SLAM system" tests/python/runners/box_slam.py that maps it, its space and configuration template."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import yaml

BOX_SLAM = Path(__file__).resolve().parent / "runners" / "box_slam.py"
# An L-shaped room with a pillar: no symmetry, so the alignment is unique.
WALLS = [[0, 0, 8, 0], [8, 0, 8, 3], [8, 3, 4, 3], [4, 3, 4, 6], [4, 6, 0, 6], [0, 6, 0, 0], [1.5, 1, 2.5, 1]]
SPACE = {"name": "box3", "schema": "external", "parameters": [
    {"name": "box.map_scale", "low": 0.8, "high": 1.25, "log": True, "default": 1.1},
    {"name": "box.skew_deg", "low": -6.0, "high": 6.0, "default": 4.0},
    {"name": "box.iterations", "low": 10, "high": 20, "type": "int", "default": 12},
], "fixed": {"box.mode": "2d"}}
TEMPLATE = """-- box_slam configuration, rendered by tune-profile
options = {
  map_scale = {{box.map_scale}},
  skew_deg = {{ box.skew_deg }},
  iterations = {{box.iterations}},
  seed = {{seed}},  -- {{dataset}}
}
"""
CMD = "{python} " + str(BOX_SLAM) + " {profile} {log} {map_base} --traj {traj}"


def box_module():
    spec = importlib.util.spec_from_file_location("box_slam", BOX_SLAM)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def write_box_files(d: Path) -> dict[str, Path]:
    """The world "log", its ground-truth map (the undistorted room), the space, a data file, the template."""
    mod = box_module()
    (d / "room.json").write_text(json.dumps({"walls": WALLS}))
    mod.save(*mod.draw(WALLS), d / "room_gt")
    (d / "space.yaml").write_text(yaml.safe_dump(SPACE))
    (d / "D.yaml").write_text(yaml.safe_dump(
        {"sensor": "box", "penalty_m": 2.0, "datasets": [{"name": "room", "log": "room.json", "gt": "room_gt.yaml"}]}))
    (d / "box.lua.in").write_text(TEMPLATE)
    return {"dir": d, "space": d / "space.yaml", "data": d / "D.yaml", "template": d / "box.lua.in"}
