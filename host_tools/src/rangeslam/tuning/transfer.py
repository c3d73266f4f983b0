"""Transfer: tune on some environments, validate on others (the paper's Table I and its
cross-environment check). Each training environment gets its own study; the transferred profile is
the mean of their optima in the optimiser's coordinates (log scale where the space says so)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .data import DataSpec
from .runners import Evaluation, Runner, evaluate
from .space import SearchSpace
from .study import Study, StudyResult
from .workers import make_pool


@dataclass
class TransferResult:
    optima: dict[str, StudyResult]
    transferred: dict[str, Any]
    dispersion: list[dict[str, Any]]
    validation: dict[str, dict[str, Evaluation | None]]


def dispersion_table(space: SearchSpace, optima: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Per parameter: the optimum in every environment, their mean and std in % of the mean."""
    out = []
    for p in space.params:
        vals = np.array([float(o[p.name]) for o in optima.values()])
        mean = float(np.mean(vals))
        std = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
        out.append({"parameter": p.name, "values": {e: o[p.name] for e, o in optima.items()}, "mean": mean,
                    "std": std, "std_pct": 100.0 * std / abs(mean) if mean else math.inf})
    return out


def transferred_params(space: SearchSpace, optima: dict[str, dict[str, Any]]) -> dict[str, Any]:
    u = np.mean([space.to_unit(o) for o in optima.values()], axis=0)
    return space.to_params(space.snap(u))


def run_transfer(space: SearchSpace, data: DataSpec, runner: Runner, train: list[str], validate: list[str],
                 budget: int, workdir: Path, seed: int = 0, workers: int = 1, scheduler: str | None = None,
                 resume: bool = False, progress: bool = True) -> TransferResult:
    if not train or not validate:
        raise InputError("transfer needs --train and --validate dataset names")
    overlap = set(train) & set(validate)
    if overlap:
        raise InputError(f"datasets both trained and validated on: {', '.join(sorted(overlap))}")
    data.subset(train + validate)  # names checked before any run
    optima: dict[str, StudyResult] = {}
    for env in train:
        study = Study(space, data.subset([env]), runner, budget, workdir / f"train_{env}", seed, workers,
                      scheduler, resume, baseline=False, progress=progress)
        optima[env] = study.run()
    best = {e: r.best_params for e, r in optima.items()}
    params = transferred_params(space, best)
    cache = workdir / "validation.json"
    key = {"params": params, "validate": validate, "data": data.digest()}
    validation: dict[str, dict[str, Evaluation | None]] = {}
    if resume and cache.is_file():
        doc = json.loads(cache.read_text(encoding="utf-8"))
        if doc.get("key") == json.loads(json.dumps(key)):
            validation = {v: {k: Evaluation(**e) for k, e in d.items()} for v, d in doc["results"].items()}
    if not validation:
        pool = make_pool(workers, scheduler)
        try:
            base = {**data.base_profile, **space.defaults, **space.fixed}
            jobs = {}
            for v in validate:
                sub = data.subset([v])
                jobs[pool.submit(evaluate, runner, base, sub, str(workdir / "validate" / v / "default"))] = (v, "default")
                jobs[pool.submit(evaluate, runner, {**base, **params}, sub,
                                 str(workdir / "validate" / v / "transferred"))] = (v, "transferred")
            pending = list(jobs)
            while pending:
                for f in pool.wait_any(pending):
                    pending.remove(f)
                    v, which = jobs[f]
                    validation.setdefault(v, {})[which] = f.result()
        finally:
            pool.close()
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps({"key": key, "results": {v: {k: e.__dict__ for k, e in d.items()}
                                                             for v, d in validation.items()}}), encoding="utf-8")
    return TransferResult(optima, params, dispersion_table(space, best), validation)


def format_tables(res: TransferResult, space: SearchSpace, metric: str) -> str:
    """Plain-text (Markdown) tables: optima per environment with dispersion; validation errors."""
    envs = list(res.optima)
    lines = ["| parameter | " + " | ".join(envs) + " | mean | std % | transferred |",
             "|---|" + "---|" * (len(envs) + 3)]
    for row in res.dispersion:
        vals = [f"{row['values'][e]:.4g}" for e in envs]
        lines.append(f"| {row['parameter']} | " + " | ".join(vals)
                     + f" | {row['mean']:.4g} | {row['std_pct']:.1f} | {res.transferred[row['parameter']]:.4g} |")
    lines.append("| *training error* | " + " | ".join(f"{res.optima[e].best.value:.4g}" for e in envs)
                 + " | | | |")
    lines += ["", f"| validation dataset | default {metric} | transferred {metric} | change |", "|---|---|---|---|"]
    for v, d in res.validation.items():
        b, t = d["default"], d["transferred"]
        fb = f"{b.value:.4g}" + (" (failed)" if b.failed else "")
        ft = f"{t.value:.4g}" + (" (failed)" if t.failed else "")
        change = f"{100.0 * (t.value - b.value) / b.value:+.1f} %" if b.value else "–"
        lines.append(f"| {v} | {fb} | {ft} | {change} |")
    return "\n".join(lines) + "\n"
