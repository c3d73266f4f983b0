"""tune-profile's command runner: placeholders, configuration templates, external spaces, a tuning
study of an external "SLAM system" (tests/python/runners/box_slam.py) scored by `rangeslam eval`, and
the command runner wrapping `rangeslam run` giving the built-in runner's figures."""

from __future__ import annotations

import json
import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from _box_world import CMD, SPACE, TEMPLATE, write_box_files
from rangeslam.errors import InputError, NativeError
from rangeslam.native import binary
from rangeslam.tuning.cli import main
from rangeslam.tuning.data import Dataset, data_from_mapping
from rangeslam.tuning.runners import (
    CommandRunner,
    SlamRunner,
    f32_inside_bounds,
    format_value,
    make_runner,
    render_template,
    rendered_name,
    template_fields,
)
from rangeslam.tuning.space import space_from_mapping


@pytest.fixture()
def box(tmp_path: Path) -> dict[str, Path]:
    return write_box_files(tmp_path)


def test_template_fields_values_and_names() -> None:
    assert template_fields(TEMPLATE) == ["box.map_scale", "box.skew_deg", "box.iterations", "seed", "dataset"]
    text = render_template("a = {{x}}, b = {{ y.z }}, c = {{n}}, d = {{s}} { lua = 1 }",
                           {"x": 1e-05, "y.z": True, "n": 7, "s": "2d"})
    assert text == "a = 1e-05, b = true, c = 7, d = 2d { lua = 1 }"
    # shortest round-trip digits: the file holds exactly the evaluated value
    assert float(format_value(0.1 + 0.2)) == 0.1 + 0.2 and format_value(100.0) == "100.0"
    with pytest.raises(InputError, match=r"no value for \{\{y\}\}"):
        render_template("{{x}} {{y}}", {"x": 1})
    with pytest.raises(InputError, match="non-finite"):
        format_value(math.nan)
    assert rendered_name(Path("carto.lua.in")) == "carto.lua"
    assert rendered_name(Path("a/backpack.tmpl")) == "backpack"
    assert rendered_name(Path("plain.lua")) == "plain.lua"


def test_make_runner_checks_the_template_and_placeholders(box: dict[str, Path]) -> None:
    space = space_from_mapping(SPACE)
    data = data_from_mapping(yaml.safe_load(box["data"].read_text()), box["dir"], check_files=False)
    r = make_runner(CMD, space, data, box["template"])
    assert isinstance(r, CommandRunner) and r.config_name() == "box.lua" and r.argv[0] == "{python}"
    assert isinstance(make_runner("cmd:./slam.sh", space, data), CommandRunner)
    with pytest.raises(InputError, match=r"unknown placeholder \{mapp\}"):
        make_runner("slam {profile} {mapp}", space, data)
    with pytest.raises(InputError, match="needs a command runner"):
        make_runner("synthetic", space, data, box["template"])
    with pytest.raises(InputError, match="No closing quotation"):
        make_runner("slam '{profile}", space, data)
    bad = box["dir"] / "bad.lua.in"
    bad.write_text("x = {{box.map_scale}}\ny = {{box.typo}}\n")
    with pytest.raises(InputError, match=r"\{\{box.typo\}\} is neither a parameter"):
        make_runner(CMD, space, data, bad)
    (box["dir"] / "none.lua").write_text("x = 1\n")
    with pytest.raises(InputError, match="no {{name}} placeholder"):
        make_runner(CMD, space, data, box["dir"] / "none.lua")
    with pytest.raises(InputError, match="cannot read"):
        make_runner(CMD, space, data, box["dir"] / "missing.lua.in")


def test_external_space_rules() -> None:
    s = space_from_mapping(SPACE)
    assert s.external and s.defaults == {"box.map_scale": 1.1, "box.skew_deg": 4.0, "box.iterations": 12}
    assert s.fixed == {"box.mode": "2d"}
    with pytest.raises(InputError, match="not a key of the core's schema"):
        space_from_mapping({k: v for k, v in SPACE.items() if k != "schema"})
    with pytest.raises(InputError, match="schema must be 'core'"):
        space_from_mapping({**SPACE, "schema": "cartographer"})
    with pytest.raises(InputError, match="default 30 is not a value of the range"):
        space_from_mapping({**SPACE, "parameters": [{**SPACE["parameters"][2], "default": 30}]})
    with pytest.raises(InputError, match="unknown field"):
        space_from_mapping({**SPACE, "parameter": []})
    # a core space may give defaults too; without any, its digest is what it always was
    core = {"parameters": [{"name": "max_range", "low": 1.0, "high": 15.0}]}
    assert space_from_mapping(core).digest() != space_from_mapping(
        {"parameters": [{**core["parameters"][0], "default": 5.0}]}).digest()


def test_external_space_without_defaults_is_refused_unless_no_baseline(box: dict[str, Path], capsys) -> None:
    space = {**SPACE, "parameters": [{k: v for k, v in p.items() if k != "default"} for p in SPACE["parameters"]]}
    box["space"].write_text(yaml.safe_dump(space))
    args = ["--space", str(box["space"]), "--data", str(box["data"]), "--budget", "2", "--out",
            str(box["dir"] / "P.yaml"), "--runner", CMD, "--render-template", str(box["template"]), "--quiet"]
    assert main(args) == 1
    assert "no default for box.map_scale, box.skew_deg, box.iterations" in capsys.readouterr().err
    assert not (box["dir"] / "P.tuning").exists()


def test_failed_command_is_a_failed_run_with_its_output(box: dict[str, Path], tmp_path: Path) -> None:
    r = CommandRunner(template=CMD, render=str(box["template"]), timeout_s=60)
    ds = Dataset("room", box["dir"] / "room.json", box["dir"] / "room_gt.yaml")
    res = r.run({"box.map_scale": 1.0, "box.skew_deg": 0.0, "box.iterations": 19}, ds, 4, tmp_path / "t")
    assert res.failed and res.value is None
    assert res.reason == "runner command failed (exit 3): box_slam: optimisation diverged"
    rendered = (tmp_path / "t" / "box.lua").read_text()
    assert "iterations = 19," in rendered and "seed = 4,  -- room" in rendered
    res = CommandRunner(template="{python} -c pass", timeout_s=60).run({}, ds, 1, tmp_path / "u")
    assert res.failed and res.reason == "runner command wrote no map (map.yaml)"
    assert yaml.safe_load((tmp_path / "u" / "profile.yaml").read_text()) == {}
    res = CommandRunner(template="/nonexistent/slam {map}", timeout_s=60).run({}, ds, 1, tmp_path / "v")
    assert res.failed and res.reason.startswith("runner command could not start")


def test_tuning_an_external_system_end_to_end(box: dict[str, Path], capsys) -> None:
    out = box["dir"] / "box_best.yaml"
    rc = main(["--space", str(box["space"]), "--data", str(box["data"]), "--budget", "8", "--out", str(out),
               "--runner", CMD, "--render-template", str(box["template"]), "--seed", "3", "--quiet",
               "--report", str(box["dir"] / "rep")])
    assert rc == 0, capsys.readouterr().err
    prof = yaml.safe_load(out.read_text())
    meta = prof["tuning"]
    assert meta["trials"] == 8 and meta["space"] == "box3"
    # the baseline (map_scale 1.1, skew 4 deg) is a distorted room; the tuner does better
    assert meta["error"]["observed_m"] < meta["baseline_error_m"]
    assert meta["baseline_error_m"] > 0.15
    con = sqlite3.connect(str(out.with_name("box_best.tuning") / "trials.sqlite"))
    rows = con.execute("SELECT id, kind, status, params, value, reason FROM trials ORDER BY id").fetchall()
    con.close()
    assert len(rows) == 9 and rows[0][1] == "baseline"
    assert yaml.safe_load(rows[0][3]) == SPACE_DEFAULTS
    for rid, _kind, status, params, value, reason in rows:
        p = yaml.safe_load(params)
        trial = out.with_name("box_best.tuning") / "trials" / f"{rid:05d}" / "room_s1"
        assert f"map_scale = {format_value(p['box.map_scale'])}," in (trial / "box.lua").read_text()
        if p["box.iterations"] > 18:
            assert status == "failed" and value == pytest.approx(2.0) and "optimisation diverged" in reason
        else:
            assert status == "complete" and (trial / "map.yaml").is_file() and (trial / "overlay.png").is_file()
            # what the evaluator wrote is what the trial recorded
            ev = json.loads((trial / "eval.json").read_text())
            assert value == pytest.approx(ev["chamfer_mean_m"], rel=1e-12)
    # the best parameters, rendered beside the profile, are the recommended trial's
    best = next(r for r in rows if r[0] == meta["error"]["trial"])
    rendered = (box["dir"] / "box_best.box.lua").read_text()
    bp = yaml.safe_load(best[3])
    assert prof["schema"] == "external" and "format" not in prof
    assert prof["params"]["box.map_scale"] == bp["box.map_scale"] and prof["params"]["box.mode"] == "2d"
    assert f"map_scale = {format_value(bp['box.map_scale'])}," in rendered and "seed = 0,  -- \n" in rendered
    md = (box["dir"] / "rep" / "report.md").read_text()
    assert "| box.map_scale | 0.8 – 1.25 | log | real | 1.1 |" in md
    assert (box["dir"] / "rep" / "overlay_best.png").stat().st_size > 1000
    assert "best configuration rendered to" in capsys.readouterr().out


SPACE_DEFAULTS = {p["name"]: p["default"] for p in SPACE["parameters"]}


def test_command_wrapping_rangeslam_run_equals_the_built_in_runner(tmp_path: Path) -> None:
    try:
        binary("rs_run")
    except NativeError as exc:
        pytest.skip(str(exc))
    subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", "procedural:apartment:2",
                    "--sensor", "lidar", "--duration", "25", "--out", str(tmp_path / "sim"), "--quiet"], check=True)
    ds = Dataset("apt", tmp_path / "sim" / "log.carmen", tmp_path / "sim" / "gt_walls.yaml")
    params = {"constraint_builder.min_score": 0.6, "max_range": 9.0}
    ref = SlamRunner(timeout_s=120).run(params, ds, 2, tmp_path / "builtin")
    cmd = CommandRunner(timeout_s=120, template="{python} -m rangeslam.cli run --log {log} --profile {profile} "
                                                "--map-out {map_pgm} --traj-out {traj} --seed {seed}")
    got = cmd.run(params, ds, 2, tmp_path / "command")
    assert not ref.failed and not got.failed, (ref.reason, got.reason)
    assert 0.0 < ref.value < 1.0
    # same core, same seed, same evaluator: bit-identical figures and map
    assert got.metrics == ref.metrics
    assert (tmp_path / "command" / "map.pgm").read_bytes() == (tmp_path / "builtin" / "map.pgm").read_bytes()
    assert (tmp_path / "command" / "traj.txt").read_bytes() == (tmp_path / "builtin" / "traj.txt").read_bytes()


def test_reals_on_a_core_bound_stay_inside_it_as_floats() -> None:
    import numpy as np

    got = f32_inside_bounds({"constraint_builder.min_score": 0.99, "max_range": 15.0, "min_range": 0.01,
                             "optimize_every_n_nodes": 2000, "not.a.key": 7.5})
    # 0.99 rounds up to 0.99000001 as a float, which the core's validation refuses
    assert float(np.float32(0.99)) > 0.99
    assert float(np.float32(got["constraint_builder.min_score"])) <= 0.99
    assert got["constraint_builder.min_score"] == pytest.approx(0.99, abs=1e-7)
    assert got["max_range"] == 15.0 and got["min_range"] == 0.01  # inside already: untouched
    assert got["optimize_every_n_nodes"] == 2000 and got["not.a.key"] == 7.5


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
