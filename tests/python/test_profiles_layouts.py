"""Every profile in the repository and the docs is read by the one reader, in every layout the
project has written, to the same parameters; misspelt keys are refused with the nearest valid key."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from rangeslam.errors import InputError
from rangeslam.profiles import format as pformat
from rangeslam.profiles import keys, text

ROOT = Path(__file__).resolve().parents[2]
SKIP_DIRS = {".git", ".venv", "build", "node_modules", "__pycache__"}


def is_profile(doc: Any) -> bool:
    """A mapping of parameters: not a search space (a `parameters:` list), a data file (`datasets`)
    or a map_server map (`image`)."""
    if not isinstance(doc, dict) or "datasets" in doc or "image" in doc:
        return False
    if isinstance(doc.get("parameters"), list):
        return False
    if "params" in doc or isinstance(doc.get("parameters"), dict):
        return True
    return any(k in keys.BY_NAME for k in text.flatten({k: v for k, v in doc.items()
                                                        if k not in text.METADATA_KEYS}))


def repo_profiles() -> list[tuple[str, Any]]:
    """(where, YAML text or a board file's path) for every profile file and every profile in the docs,
    YAML blocks and shell heredocs alike."""
    found: list[tuple[str, Any]] = []
    for path in sorted(ROOT.rglob("*")):
        if SKIP_DIRS & set(path.relative_to(ROOT).parts) or not path.is_file():
            continue
        rel = str(path.relative_to(ROOT))
        if path.name == "board.toml":
            found.append((rel, path))
        elif path.suffix in (".yaml", ".yml"):
            if is_profile(yaml.safe_load(path.read_text(encoding="utf-8"))):
                found.append((rel, path.read_text(encoding="utf-8")))
        elif path.suffix == ".md" and (rel.startswith("docs/") or "/" not in rel):
            body = path.read_text(encoding="utf-8")
            blocks = re.findall(r"```ya?ml\n(.*?)```", body, re.DOTALL)
            blocks += re.findall(r"<<'?YAML'?\n(.*?)\nYAML\n", body, re.DOTALL)
            for i, block in enumerate(blocks):
                try:
                    doc = yaml.safe_load(block)
                except yaml.YAMLError:
                    continue
                if is_profile(doc):
                    found.append((f"{rel}[{i}]", block))
    return found


def read(where: str, source: Any) -> text.TextProfile:
    if isinstance(source, Path):
        return text.read_profile(source)
    return text.from_mapping(yaml.safe_load(source), where)


def layouts(prof: text.TextProfile) -> dict[str, dict[str, Any]]:
    """The same profile in each layout the project has written."""
    nested: dict[str, Any] = {}
    for k, v in prof.params.items():
        node = nested
        *parents, leaf = k.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = v
    sensor = {"sensor": prof.sensor} if prof.sensor is not None else {}
    return {
        "writer": yaml.safe_load(text.dump(prof)),
        "format-tagged (docs/profiles.md)": {"format": "rangeslam-profile/1", **sensor, "sequence": 3,
                                             "params": dict(prof.params)},
        "tune-profile flat keys + tuning": {**sensor, **prof.params, "tuning": {"budget": 4, "error": {"observed_m": 1}}},
        "parameters section, nested": {**sensor, "name": "x", "parameters": nested},
        "bare mapping": dict(prof.params),
    }


PROFILES = repo_profiles()


def test_the_walk_finds_every_kind_of_profile() -> None:
    names = [w for w, _ in PROFILES]
    print("profiles found:", *names, sep="\n  ")
    assert {"host_tools/src/rangeslam/data/profiles/itof-80deg.yaml",
            "host_tools/src/rangeslam/data/profiles/radish-sick-lms.yaml",
            "boards/host_sim/board.toml", "boards/rpi4/board.toml", "boards/stm32h7b3/board.toml"} <= set(names)
    assert any(n.startswith("docs/profiles.md") for n in names)


@pytest.mark.parametrize("where,source", PROFILES, ids=[w for w, _ in PROFILES])
def test_every_profile_reads_to_the_same_parameters_in_every_layout(where: str, source: Any) -> None:
    prof = read(where, source)
    assert prof.params, f"{where}: no parameters read"
    for layout, doc in layouts(prof).items():
        again = text.from_mapping(doc, f"{where} as {layout}")
        assert again.params == prof.params, layout
        assert all(type(again.params[k]) is type(v) for k, v in prof.params.items()), layout
    if isinstance(prof.sensor, str) and keys.normalise_sensor_name(prof.sensor) in pformat.schema.SENSORS:
        dev = prof.device_profile()
        back = pformat.decode(pformat.encode(dev, seq=1))
        assert not pformat.mismatches(prof.params, back)


def test_shipped_profiles_by_name_and_nested_keys() -> None:
    itof = text.read_profile("itof-80deg")
    assert itof.sensor == "itof-80deg"
    assert itof.params["real_time_correlative_scan_matcher.linear_search_window"] == 0.1
    # no amplitude threshold: amplitudes are in each camera's own units
    assert "filter.min_amplitude" not in itof.params and len(itof.params) == 8
    assert itof.params["filter.flying_pixel_max_jump"] == 0.15
    radish = text.load_parameters("radish-sick-lms")
    assert radish["rbpf.particles"] == 100 and type(radish["rbpf.particles"]) is int
    board = text.read_profile(ROOT / "boards/host_sim/board.toml")
    assert board.sensor == "sim_lidar" and board.params["max_range"] == 12.0
    with pytest.raises(InputError, match="shipped profiles: itof-80deg, radish-sick-lms"):
        text.read_profile("itof-90deg")


def test_unknown_keys_name_the_nearest_valid_key() -> None:
    cases = {"max_rang": "max_range", "submaps.num_range_dat": "submaps.num_range_data",
             "constraint_builder.minscore": "constraint_builder.min_score"}
    for bad, near in cases.items():
        with pytest.raises(pformat.ProfileError, match=re.escape(f"unknown parameter {bad!r} (nearest valid key: {near})")):
            text.from_mapping({"sensor": "ld06", bad: 1.0}, "p.yaml")
    # a parameter nested under a misspelt section is not dropped either
    with pytest.raises(InputError, match="submap.resolution"):
        text.from_mapping({"parameters": {"submap": {"resolution": 0.1}}}, "p.yaml")
    with pytest.raises(InputError, match="both at top level and in the parameters section"):
        text.from_mapping({"max_range": 5, "params": {"max_range": 6}}, "p.yaml")
    with pytest.raises(InputError, match="algorithm must be one of graph, hector, rbpf"):
        text.from_mapping({"algorithm": "slam"}, "p.yaml")
    assert text.from_mapping({"algorithm": "rbpf"}).params == {"algorithm": 2}
    assert keys.ALGORITHMS == {"graph": 0, "hector": 1, "rbpf": 2}


def test_rangeslam_profiles_lists_profiles_and_spaces() -> None:
    proc = subprocess.run([sys.executable, "-m", "rangeslam.cli", "profiles"], capture_output=True, text=True,
                          check=True, timeout=60)
    out = proc.stdout
    assert re.search(r"^  itof-80deg +sensor itof-80deg, 8 parameters: A hand-made starting profile", out, re.MULTILINE)
    assert re.search(r"^  radish-sick-lms +sensor sick-lms-radish, 13 parameters: ", out, re.MULTILINE)
    for space in ("paper5", "graph12", "hector", "rbpf"):
        assert re.search(rf"^  {space} +\S", out, re.MULTILINE), space


def _imports(path: Path) -> set[str]:
    """The rangeslam modules a file imports, as dotted names relative to the package."""
    import ast

    pkg = path.relative_to(ROOT / "host_tools/src").with_suffix("").parts[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = list(pkg[: len(pkg) - node.level + 1]) if node.level else []
            mod = ".".join([*base, *(node.module.split(".") if node.module else [])])
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("rangeslam")}


def test_profiles_never_imports_tuning_and_only_profiles_reads_profiles() -> None:
    src = ROOT / "host_tools/src/rangeslam"
    for path in (src / "profiles").glob("*.py"):
        upward = {m for m in _imports(path) if m.startswith(("rangeslam.tuning", "rangeslam.commands"))}
        assert not upward, f"{path.name} imports {upward}"
    # nothing parses config.c, and no second key table or front-end table is kept in Python
    for path in src.rglob("*.py"):
        body = path.read_text(encoding="utf-8")
        assert "config.c\"" not in body and "'config.c'" not in body, path
        assert not re.search(r"^ALGORITHMS\s*=", body, re.MULTILINE) or path.name == "keys.py", path
    assert not (src / "tuning" / "_schema_keys.py").exists() and not (src / "parameters.py").exists()
    assert "rangeslam.profiles.schema" in _imports(src / "tuning" / "schema.py")  # the tuner's view of the mirror


def test_a_data_files_base_profile_is_read_by_the_one_reader(tmp_path: Path) -> None:
    from rangeslam.tuning.data import data_from_mapping

    (tmp_path / "a.log").write_text("")
    (tmp_path / "a.yaml").write_text("")
    tuned = tmp_path / "tuned.yaml"
    tuned.write_text("sensor: sim_lidar\nmax_range: 7.25\ntuning: {budget: 4}\n")  # tune-profile's old layout
    doc = {"sensor": "sim_lidar", "datasets": [{"log": "a.log", "gt": "a.yaml"}]}
    for bp, want in [("tuned.yaml", {"max_range": 7.25}),
                     (str(ROOT / "boards/host_sim/board.toml"), text.load_parameters(ROOT / "boards/host_sim/board.toml")),
                     ("itof-80deg", text.load_parameters("itof-80deg")),
                     ({"sensor": "x", "parameters": {"submaps": {"num_range_data": 12}}}, {"submaps.num_range_data": 12})]:
        assert data_from_mapping({**doc, "base_profile": bp}, tmp_path).base_profile == want, bp
