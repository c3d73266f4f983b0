"""The data file (D.yaml): which logs the objective runs on, against which ground-truth maps.

    sensor: hokuyo-urg04        # optional; copied into the written profile
    metric: chamfer_mean_m      # or chamfer_median_m
    aggregate: mean             # across datasets: weighted mean, or median
    penalty_m: 5.0              # error recorded for a failed or diverged run
    timeout_s: 900              # per SLAM run
    base_profile: base.yaml     # optional fixed parameters under the tuned ones (a profile in any
                                # layout, a board.toml, a shipped profile name, or a mapping)
    datasets:
      - name: intel
        log: logs/intel.log.gz  # paths relative to this file
        gt: gt/intel.yaml
        weight: 1.0
        repeats: 2              # seeds 1..repeats, or give the seeds: [3, 7]
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError
from ..profiles import text as profile_text

METRICS = ("chamfer_mean_m", "chamfer_median_m")
AGGREGATES = ("mean", "median")


@dataclass(frozen=True)
class Dataset:
    name: str
    log: Path
    gt: Path
    weight: float = 1.0
    seeds: tuple[int, ...] = (1,)


@dataclass
class DataSpec:
    datasets: list[Dataset]
    sensor: str = "unknown"
    metric: str = "chamfer_mean_m"
    aggregate: str = "mean"
    penalty_m: float = 5.0
    timeout_s: float = 900.0
    base_profile: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    def subset(self, names: list[str]) -> DataSpec:
        by_name = {d.name: d for d in self.datasets}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise InputError(f"{self.source}: no dataset named {', '.join(missing)} "
                             f"(have: {', '.join(by_name)})")
        return DataSpec([by_name[n] for n in names], self.sensor, self.metric, self.aggregate,
                        self.penalty_m, self.timeout_s, dict(self.base_profile), self.source)

    def digest(self) -> str:
        blob = json.dumps({"datasets": [[d.name, str(d.log), str(d.gt), d.weight, list(d.seeds)]
                                        for d in self.datasets],
                           "metric": self.metric, "aggregate": self.aggregate, "penalty": self.penalty_m,
                           "base": self.base_profile}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _number(v: Any, where: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
        raise InputError(f"{where} must be a {'positive ' if positive else ''}finite number, got {v!r}")
    return float(v)


def load_data(path: str | Path, check_files: bool = True) -> DataSpec:
    """Loads and validates a data file; missing logs or ground-truth maps are an InputError."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"data file {p} not found")
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise InputError(f"{p}: not valid YAML: {exc}") from exc
    return data_from_mapping(doc, p.parent, str(p), check_files)


def data_from_mapping(doc: Any, base: Path, source: str = "<data>", check_files: bool = True) -> DataSpec:
    if not isinstance(doc, dict) or not isinstance(doc.get("datasets"), list) or not doc["datasets"]:
        raise InputError(f"{source}: expected a mapping with a non-empty 'datasets' list")
    known = {"sensor", "metric", "aggregate", "penalty_m", "timeout_s", "base_profile", "datasets"}
    extra = set(doc) - known
    if extra:
        raise InputError(f"{source}: unknown field(s) {', '.join(sorted(extra))}")
    metric = str(doc.get("metric", "chamfer_mean_m"))
    if metric not in METRICS:
        raise InputError(f"{source}: metric must be one of {', '.join(METRICS)}, got {metric!r}")
    aggregate = str(doc.get("aggregate", "mean"))
    if aggregate not in AGGREGATES:
        raise InputError(f"{source}: aggregate must be one of {', '.join(AGGREGATES)}, got {aggregate!r}")
    datasets: list[Dataset] = []
    missing: list[str] = []
    for i, entry in enumerate(doc["datasets"]):
        where = f"{source}: datasets[{i}]"
        if not isinstance(entry, dict) or "log" not in entry or "gt" not in entry:
            raise InputError(f"{where}: each dataset needs 'log' and 'gt'")
        extra = set(entry) - {"name", "log", "gt", "weight", "repeats", "seeds"}
        if extra:
            raise InputError(f"{where}: unknown field(s) {', '.join(sorted(extra))}")
        log, gt = (base / str(entry["log"])).resolve(), (base / str(entry["gt"])).resolve()
        name = str(entry.get("name", Path(str(entry["log"])).name.split(".")[0]))
        if "seeds" in entry:
            seeds = entry["seeds"]
            if (not isinstance(seeds, list) or not seeds
                    or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
                raise InputError(f"{where}: seeds must be a non-empty list of non-negative integers")
            if len(set(seeds)) != len(seeds):
                raise InputError(f"{where}: seeds repeat: the core is deterministic per seed")
            seed_t = tuple(int(s) for s in seeds)
        else:
            reps = entry.get("repeats", 1)
            if not isinstance(reps, int) or isinstance(reps, bool) or reps < 1:
                raise InputError(f"{where}: repeats must be a positive integer, got {reps!r}")
            seed_t = tuple(range(1, reps + 1))
        weight = _number(entry.get("weight", 1.0), f"{where}: weight", positive=True)
        if name in {d.name for d in datasets}:
            raise InputError(f"{where}: dataset name {name!r} used twice")
        missing += [str(f) for f in (log, gt) if check_files and not f.is_file()]
        datasets.append(Dataset(name, log, gt, weight, seed_t))
    spec_missing = missing
    base_profile: dict[str, Any] = {}
    if doc.get("base_profile") is not None:
        bp = doc["base_profile"]
        # any profile layout, a board file, or a shipped profile's name; the keys are checked by the
        # study, which knows whether they are the core's or an external system's
        if isinstance(bp, str):
            bp_path = base / bp
            prof = profile_text.read_profile(bp_path if bp_path.exists() else bp, external_ok=True,
                                             check_keys=False)
        elif isinstance(bp, dict):
            prof = profile_text.from_mapping(bp, f"{source}: base_profile", external_ok=True, check_keys=False)
        else:
            raise InputError(f"{source}: base_profile must be a mapping or a profile file")
        base_profile = dict(prof.params)
    spec = DataSpec(datasets, str(doc.get("sensor", "unknown")), metric, aggregate,
                    _number(doc.get("penalty_m", 5.0), f"{source}: penalty_m", positive=True),
                    _number(doc.get("timeout_s", 900.0), f"{source}: timeout_s", positive=True),
                    base_profile, source)
    if spec_missing:
        raise InputError(f"{source}: missing data file(s): {', '.join(spec_missing)}")
    return spec


def check_files(spec: DataSpec) -> None:
    """Every log and ground-truth map exists, else an InputError naming the missing ones."""
    missing = [str(f) for d in spec.datasets for f in (d.log, d.gt) if not f.is_file()]
    if missing:
        raise InputError(f"{spec.source}: missing data file(s): {', '.join(missing)}")
