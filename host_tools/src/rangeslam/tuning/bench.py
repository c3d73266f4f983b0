"""Benchmark of the engine against random search, a Sobol sequence and Optuna's TPE.

Problems: Branin (30 evaluations), Hartmann6 and Hartmann6 with N(0, 0.1^2) noise (100 evaluations).
Regret f(x_rec) - f*, f noise-free, where x_rec is what the method recommends: the best observed point
for random, Sobol and TPE; the lowest posterior mean among observed points for the GP. The noisy GP
is run twice: 'gp' is told the noise (the SEM that repeated SLAM runs give), 'gp-inferred' learns it.
Timing: one proposal with 300 observations in 5 dimensions, median of several, with a ratio against
a baseline measured in the same process (one TPE ask() with 300 trials when Optuna is installed).

    python -m rangeslam.tuning.bench [--quick] [--seeds 10] [--out build/bench/tuner.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from .engine import Observation, Optimizer
from .space import Param, SearchSpace
from .testfunctions import PROBLEMS, Problem, hartmann6

BUDGETS = {"branin": 30, "hartmann6": 100, "hartmann6_noisy": 100}
CHECKPOINTS = (30, 100)
TARGETS = {  # (problem, checkpoint): median log10 regret of the GP must be at most this
    ("branin", 30): -3.0,
    ("hartmann6", 100): -1.5,
}
PROPOSAL_TARGET_S = 0.5


def _unit_space(d: int) -> SearchSpace:
    return SearchSpace([Param(f"x{i}", 0.0, 1.0) for i in range(d)], name=f"unit{d}")


def _regret(prob: Problem, x: np.ndarray) -> float:
    return float(prob.f(x)[0] - prob.fstar)


def _observe(prob: Problem, rng: np.random.Generator, x: np.ndarray) -> float:
    return float(prob.f(x)[0] + prob.noise_sd * rng.standard_normal())


def run_baseline(method: str, prob: Problem, n: int, seed: int) -> dict[int, float]:
    rng = np.random.default_rng(10_000 + seed)
    if method == "random":
        X = np.random.default_rng(seed).random((n, prob.dim))
    elif method == "sobol":
        X = qmc.Sobol(prob.dim, scramble=True, seed=seed).random_base2(math.ceil(math.log2(n)))[:n]
    elif method == "tpe":
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
        X = np.empty((n, prob.dim))
        ys = []
        for i in range(n):
            trial = study.ask()
            X[i] = [trial.suggest_float(f"x{j}", 0.0, 1.0) for j in range(prob.dim)]
            ys.append(_observe(prob, rng, X[i]))
            study.tell(trial, ys[-1])
        y = np.array(ys)
        return {c: _regret(prob, X[int(np.argmin(y[:c]))]) for c in CHECKPOINTS if c <= n}
    else:
        raise ValueError(method)
    y = np.array([_observe(prob, rng, x) for x in X])
    return {c: _regret(prob, X[int(np.argmin(y[:c]))]) for c in CHECKPOINTS if c <= n}


def run_gp(prob: Problem, n: int, seed: int, known_noise: bool = True) -> dict[int, float]:
    rng = np.random.default_rng(10_000 + seed)
    space = _unit_space(prob.dim)
    opt = Optimizer(space, n, seed)
    sem = prob.noise_sd if (known_noise and prob.noise_sd > 0) else None
    obs: list[Observation] = []
    out = {}
    for i in range(n):
        u = opt.suggest(obs)[0].u
        obs.append(Observation(u, _observe(prob, rng, u), sem))
        if i + 1 in CHECKPOINTS:
            j, _, _ = opt.recommend(obs)
            out[i + 1] = _regret(prob, obs[j].u)
    return out


def time_proposal(repeats: int = 5) -> dict[str, float]:
    """Median seconds of one proposal with 300 observations in 5-D (warm-started hyperparameters, as
    in a running study), and of the cold first one."""
    d, n = 5, 300
    rng = np.random.default_rng(0)
    space = _unit_space(d)
    X = rng.random((n + repeats, d))
    y = hartmann6(np.c_[X, np.full(len(X), 0.5)]) + 0.05 * rng.standard_normal(len(X))
    obs = [Observation(X[i], float(y[i]), 0.05) for i in range(n)]
    opt = Optimizer(space, 1000, 0, n_init=10)
    t0 = time.perf_counter()
    opt.suggest(obs)
    cold = time.perf_counter() - t0
    times = []
    for k in range(repeats):
        obs.append(Observation(X[n + k], float(y[n + k]), 0.05))
        t0 = time.perf_counter()
        opt.suggest(obs)
        times.append(time.perf_counter() - t0)
    res = {"proposal_s": float(np.median(times)), "cold_proposal_s": cold}
    try:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0))
        for i in range(n):
            study.add_trial(optuna.trial.create_trial(
                params={f"x{j}": float(X[i, j]) for j in range(d)}, value=float(y[i]),
                distributions={f"x{j}": optuna.distributions.FloatDistribution(0.0, 1.0) for j in range(d)}))
        tt = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            trial = study.ask()
            for j in range(d):
                trial.suggest_float(f"x{j}", 0.0, 1.0)
            tt.append(time.perf_counter() - t0)
            study.tell(trial, 0.0)
        res["tpe_ask_s"] = float(np.median(tt))
    except ImportError:
        pass
    return res


def _fmt_row(values: list[float]) -> str:
    lr = np.log10(np.maximum(np.array(values), 1e-12))
    q1, med, q3 = np.percentile(lr, [25, 50, 75])
    return f"{med:6.2f} [{q1:.2f}, {q3:.2f}]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="3 seeds, no learned-noise GP row")
    ap.add_argument("--seeds", type=int, help="seeds per method and problem (default 10, quick 3)")
    ap.add_argument("--problems", default="branin,hartmann6,hartmann6_noisy")
    ap.add_argument("--out", type=Path, help="write the raw regrets as JSON")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    seeds = range(args.seeds or (3 if args.quick else 10))
    try:
        import optuna  # noqa: F401

        have_tpe = True
    except ImportError:
        have_tpe = False
        print("bench-tuner: optuna is not installed (pip install 'rangeslam[bench]'): TPE rows skipped")
    results: dict[str, dict[str, list[dict[int, float]]]] = {}
    t_start = time.perf_counter()
    for pname in args.problems.split(","):
        prob = PROBLEMS[pname]
        n = BUDGETS[pname]
        methods = ["random", "sobol"] + (["tpe"] if have_tpe else []) + ["gp"]
        if prob.noise_sd > 0 and not args.quick:
            methods.append("gp-inferred")
        results[pname] = {}
        for m in methods:
            t0 = time.perf_counter()
            runs = []
            for s in seeds:
                if m == "gp":
                    runs.append(run_gp(prob, n, s, known_noise=True))
                elif m == "gp-inferred":
                    runs.append(run_gp(prob, n, s, known_noise=False))
                else:
                    runs.append(run_baseline(m, prob, n, s))
            results[pname][m] = runs
            print(f"  {pname:16s} {m:12s} {len(runs)} seeds in {time.perf_counter() - t0:6.1f} s", flush=True)
    timing = time_proposal()
    title = (f"median log10 regret [IQR] over {len(seeds)} seeds (x_rec: best observed; GP: lowest "
             "posterior mean)")
    lines = ["", title, "", "| problem | method | after 30 | after 100 |", "|---|---|---|---|"]
    for pname, by_m in results.items():
        for m, runs in by_m.items():
            cells = [_fmt_row([r[c] for r in runs]) if all(c in r for r in runs) else "–" for c in CHECKPOINTS]
            lines.append(f"| {pname} | {m} | {cells[0]} | {cells[1]} |")
    ok = True
    lines += ["", "targets:"]
    for (pname, c), limit in TARGETS.items():
        if pname in results and "gp" in results[pname]:
            med = float(np.median(np.log10(np.maximum([r[c] for r in results[pname]["gp"]], 1e-12))))
            good = med <= limit
            ok &= good
            lines.append(f"  {'PASS' if good else 'FAIL'} {pname} after {c}: {med:.2f} <= {limit}")
    if "hartmann6_noisy" in results and "tpe" in results["hartmann6_noisy"]:
        med = {m: float(np.median(np.log10(np.maximum([r[100] for r in results["hartmann6_noisy"][m]], 1e-12))))
               for m in ("gp", "tpe")}
        good = med["gp"] < med["tpe"]
        ok &= good
        lines.append(f"  {'PASS' if good else 'FAIL'} hartmann6_noisy after 100: gp {med['gp']:.2f} < "
                     f"tpe {med['tpe']:.2f}")
    good = timing["proposal_s"] <= PROPOSAL_TARGET_S
    ok &= good
    ratio = f", {timing['proposal_s'] / timing['tpe_ask_s']:.1f}x a TPE ask()" if "tpe_ask_s" in timing else ""
    lines.append(f"  {'PASS' if good else 'FAIL'} one proposal, 300 observations, 5-D: median "
                 f"{timing['proposal_s']:.3f} s <= {PROPOSAL_TARGET_S} s (cold {timing['cold_proposal_s']:.3f} s"
                 f"{ratio})")
    lines.append(f"total {time.perf_counter() - t_start:.0f} s")
    print("\n".join(lines))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"results": {p: {m: [{str(k): v for k, v in r.items()} for r in runs]
                                                        for m, runs in d.items()} for p, d in results.items()},
                                        "timing": timing}, indent=1))
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    sys.exit(main())
