"""A tuning study: propose (engine), run (workers), record (trial database), recommend."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..errors import InputError
from ..profiles.keys import nearest
from .data import DataSpec
from .engine import EngineOptions, Observation, Optimizer
from .runners import Evaluation, Runner, evaluate, worker_id
from .schema import load_keys
from .space import SearchSpace
from .store import TrialRow, TrialStore
from .workers import make_pool

DB_NAME = "trials.sqlite"


@dataclass
class StudyResult:
    best: TrialRow
    predicted_mean: float
    predicted_sd: float
    trials: list[TrialRow]
    baseline: TrialRow | None
    workdir: Path

    @property
    def best_params(self) -> dict[str, Any]:
        return dict(self.best.params)


@dataclass
class Study:
    space: SearchSpace
    data: DataSpec
    runner: Runner
    budget: int
    workdir: Path
    seed: int = 0
    workers: int = 1
    scheduler: str | None = None
    resume: bool = False
    baseline: bool = True
    progress: bool = True
    options: EngineOptions = field(default_factory=EngineOptions)

    def __post_init__(self) -> None:
        if self.baseline:
            self.default_params()  # an external space without defaults fails before any run

    def profile_params(self, tuned: dict[str, Any]) -> dict[str, Any]:
        """What one run gets: the data file's base profile, the space's fixed keys, the tuned keys."""
        return {**self.data.base_profile, **self.space.fixed, **tuned}

    def default_params(self) -> dict[str, Any]:
        """The untuned values of the tuned keys: the data file's base profile where it sets them, else
        the schema's defaults (what the core runs without a profile)."""
        schema = None if self.space.external else load_keys()
        out = {p.name: self.data.base_profile.get(p.name, self.space.default_of(p, schema))
               for p in self.space.params}
        missing = [k for k, v in out.items() if v is None]
        if missing:
            raise InputError(f"{self.space.source}: no default for {', '.join(missing)}: give each parameter "
                             "of an external space a 'default:' (the baseline run), or pass --no-baseline")
        return out

    def _check(self, store: TrialStore) -> None:
        schema = load_keys()
        bad = [] if self.space.external else [k for k in self.data.base_profile
                                              if k not in schema and k not in ("sensor",)]
        if bad:
            raise InputError(f"{self.data.source}: base_profile: unknown parameter(s) "
                             + ", ".join(f"{k} (nearest valid key: {nearest(k)})" for k in bad))
        ident = {"space": self.space.digest(), "data": self.data.digest(), "seed": self.seed}
        n_rows = len(store.rows())
        if n_rows and not self.resume:
            raise InputError(f"{store.path} already holds {n_rows} trials: pass --resume to continue that "
                             "study, or choose another --workdir")
        old = store.get_meta("identity")
        if old is not None and old != ident:
            what = [k for k in ident if old.get(k) != ident[k]]
            raise InputError(f"{store.path} belongs to a study with another {', '.join(what)}: "
                             "use a new --workdir")
        done = len(store.rows("trial"))
        if self.budget < done:
            raise InputError(f"budget {self.budget} is below the {done} trials already in {store.path}")
        store.set_meta("identity", ident)
        store.set_meta("budget", self.budget)
        store.set_meta("space_name", self.space.name)

    def run(self) -> StudyResult:
        if self.budget < 1:
            raise InputError(f"--budget must be at least 1, got {self.budget}")
        self.workdir.mkdir(parents=True, exist_ok=True)
        store = TrialStore(self.workdir / DB_NAME)
        try:
            self._check(store)
            pool = make_pool(self.workers, self.scheduler)
            try:
                self._loop(store, pool)
            finally:
                pool.close()
            return self._result(store)
        finally:
            store.close()

    def _submit(self, pool: Any, row_id: int, params: dict[str, Any]) -> Any:
        wd = str(self.workdir / "trials" / f"{row_id:05d}")
        return pool.submit(evaluate, self.runner, self.profile_params(params), self.data, wd)

    def _loop(self, store: TrialStore, pool: Any) -> None:
        opt = Optimizer(self.space, self.budget, self.seed, self.options)
        theta = store.get_meta("theta")
        opt.theta = None if theta is None else np.array(theta, float)
        in_flight: dict[Any, TrialRow] = {}
        rows = store.rows()
        # a resumed study first finishes what was handed out before it stopped, with the same parameters
        for r in rows:
            if r.status == "pending":
                in_flight[self._submit(pool, r.id, r.params)] = r
        if self.baseline and not any(r.kind == "baseline" for r in rows):
            defaults = self.default_params()
            rid = store.add("baseline", "default", defaults, self.space.to_unit(defaults))
            in_flight[self._submit(pool, rid, defaults)] = store.rows()[-1]
        trials = [r for r in rows if r.kind == "trial"]
        n_trials = len(trials)
        done = [r for r in trials if r.done]
        bar = tqdm(total=self.budget, initial=len(done), desc="tune-profile", unit="trial",
                   disable=not self.progress, dynamic_ncols=True)
        best = min((r.value for r in done if r.status == "complete"), default=math.inf)
        if math.isfinite(best):
            bar.set_postfix(best=f"{best:.4g}")
        try:
            while True:
                free = pool.slots - len(in_flight)
                want = min(free, self.budget - n_trials)
                if want > 0:
                    pending = [r.unit for r in in_flight.values() if r.kind == "trial"]
                    props = opt.suggest(self._observations(done), pending, n=want, index=n_trials)
                    store.set_meta("theta", None if opt.theta is None else [float(x) for x in opt.theta])
                    for p in props:
                        params = self.space.to_params(p.u)
                        rid = store.add("trial", p.generator, params, p.u, p.predicted_mean, p.predicted_sd)
                        n_trials += 1
                        in_flight[self._submit(pool, rid, params)] = TrialRow(
                            rid, "trial", "pending", p.generator, params, p.u, p.predicted_mean,
                            p.predicted_sd, None, None, None, {}, None, None)
                if not in_flight:
                    break
                for fut in pool.wait_any(list(in_flight)):
                    row = in_flight.pop(fut)
                    try:
                        ev: Evaluation = fut.result()
                    except Exception as exc:  # noqa: BLE001 - a lost worker is a recorded failure
                        ev = Evaluation(self.data.penalty_m, None, True, f"worker error: {type(exc).__name__}: "
                                        f"{exc}", {}, [], worker_id(), 0.0)
                    store.finish(row.id, ev)
                    if row.kind != "trial":
                        continue
                    row.status = "failed" if ev.failed else "complete"
                    row.value, row.sem = ev.value, ev.sem
                    done.append(row)
                    if not ev.failed and ev.value < best:
                        best = ev.value
                        bar.set_postfix(best=f"{best:.4g}")
                    bar.update(1)
        finally:
            bar.close()

    @staticmethod
    def _observations(rows: list[TrialRow]) -> list[Observation]:
        return [Observation(np.asarray(r.unit, float), float(r.value if r.value is not None else math.nan),
                            r.sem, r.status == "failed") for r in rows]

    def _result(self, store: TrialStore) -> StudyResult:
        trials = [r for r in store.rows("trial") if r.done]
        base = [r for r in store.rows("baseline") if r.done]
        if not any(r.status == "complete" for r in trials):
            reasons = sorted({r.reason or "" for r in trials})[:3]
            raise InputError(f"every trial failed; first reasons: {'; '.join(reasons)}")
        opt = Optimizer(self.space, self.budget, self.seed, self.options)
        theta = store.get_meta("theta")
        opt.theta = None if theta is None else np.array(theta, float)
        j, mean, sd = opt.recommend(self._observations(trials))
        return StudyResult(trials[j], mean, sd, trials, base[0] if base else None, self.workdir)
