"""The optimiser: a scrambled Sobol initial design, then GP log-EI proposals.

BLAS runs single-threaded inside the engine: its matrices are small, threads only contend with the
SLAM runs for the cores (25 iterations on Branin: 17 s -> 2 s measured with OpenBLAS).

Stateless between calls apart from a warm start for the hyperparameters (`theta`, which the study
persists), so a study rebuilt from its trial database proposes what it would have proposed. Random
streams are derived from (seed, trial index): the same history and seed give the same proposals.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import qmc, yeojohnson_normmax
from threadpoolctl import threadpool_limits

from .acquisition import log_ei, log_ei_and_grad, maximise
from .gp import GaussianProcess, Priors
from .space import SearchSpace


def initial_design_size(dim: int, budget: int) -> int:
    """Sobol trials before the GP takes over.

    Quadratic in the dimension like the paper's design: d(d+1), two points for each of the d(d+1)/2
    second-order coefficients of a quadratic response surface in d parameters, capped at 40 % of the
    budget so the model keeps most of the trials; never below d+1 (the fewest points that pin down a
    trend in every direction), never above the budget. d=2 with 30: 6; d=6 with 100: 40; paper5
    (d=5) with 60: 24. Hartmann6 reached its narrow global basin in 3 of seeds 0-9 with 14 points, 5
    with 28 and 6 with 40: the space-filling points are what finds it, a stationary model fitted on
    the wide local basin does not predict it.
    """
    return max(1, min(budget, max(min(dim * (dim + 1), (2 * budget) // 5), dim + 1)))


@dataclass
class Observation:
    """One finished trial in unit-cube coordinates. value is the aggregated error (the penalty when
    failed); sem its standard error from repeats (None when there was a single run)."""

    u: np.ndarray
    value: float
    sem: float | None = None
    failed: bool = False


@dataclass
class Proposal:
    u: np.ndarray
    generator: str  # "sobol" | "gp"
    predicted_mean: float | None = None
    predicted_sd: float | None = None
    log_ei: float | None = None


@dataclass
class EngineOptions:
    raw_samples: int = 1024
    num_restarts: int = 10
    local_samples: int = 256    # extra raw samples around the best points (fine convergence)
    fit_random_starts: int = 2  # prior draws on top of the warm start and the prior mode
    large_n: int = 120          # above this many points: warm start only (fits cost O(n^3))
    winsorize: float = 1.5      # clip the bad tail at Q3 + w IQR before fitting (Ax: 1.5); 0 = off
    power_transform: bool = True  # Yeo-Johnson on the standardised outcomes (HEBO): skew hides basins
    min_distance: float = 1e-3  # log EI peaking this close (max-norm, unit cube) to a known point: take
                                # the next Sobol point instead (the model has converged there)
    priors: Priors = field(default_factory=Priors)


def _yj(x: np.ndarray, lam: float) -> np.ndarray:
    """Yeo-Johnson power transform."""
    x = np.asarray(x, float)
    pos = x >= 0
    out = np.empty_like(x)
    out[pos] = np.log1p(x[pos]) if abs(lam) < 1e-9 else ((x[pos] + 1.0) ** lam - 1.0) / lam
    out[~pos] = (-np.log1p(-x[~pos]) if abs(lam - 2.0) < 1e-9
                 else -((1.0 - x[~pos]) ** (2.0 - lam) - 1.0) / (2.0 - lam))
    return out


def _yj_slope(x: np.ndarray, lam: float) -> np.ndarray:
    x = np.asarray(x, float)
    return np.where(x >= 0, (np.abs(x) + 1.0) ** (lam - 1.0), (np.abs(x) + 1.0) ** (1.0 - lam))


def _yj_inv(t: np.ndarray, lam: float) -> np.ndarray:
    t = np.asarray(t, float)
    pos = t >= 0
    out = np.empty_like(t)
    out[pos] = np.expm1(t[pos]) if abs(lam) < 1e-9 else np.maximum(lam * t[pos] + 1.0, 1e-12) ** (1.0 / lam) - 1.0
    out[~pos] = (-np.expm1(-t[~pos]) if abs(lam - 2.0) < 1e-9
                 else 1.0 - np.maximum(1.0 - (2.0 - lam) * t[~pos], 1e-12) ** (1.0 / (2.0 - lam)))
    return out


@dataclass
class Standardiser:
    """Raw values -> model outcomes: standardise, optionally Yeo-Johnson (lam), standardise again."""

    mean: float
    std: float
    lam: float | None = None
    mean2: float = 0.0
    std2: float = 1.0

    @classmethod
    def fit(cls, v: np.ndarray, power: bool) -> Standardiser:
        v = np.asarray(v, float)
        std = float(np.std(v))
        st = cls(float(np.mean(v)), std if std > 1e-12 else 1.0)
        if power and len(v) >= 4 and std > 1e-12:
            s = (v - st.mean) / st.std
            st.lam = float(np.clip(yeojohnson_normmax(s), 1.0, 3.0))
            t = _yj(s, st.lam)
            st.mean2, sd2 = float(np.mean(t)), float(np.std(t))
            st.std2 = sd2 if sd2 > 1e-12 else 1.0
        return st

    def y(self, v: np.ndarray) -> np.ndarray:
        s = (np.asarray(v, float) - self.mean) / self.std
        return s if self.lam is None else (_yj(s, self.lam) - self.mean2) / self.std2

    def sem(self, v: np.ndarray, sem: np.ndarray) -> np.ndarray:
        """Standard errors on the model scale (first order)."""
        s = (np.asarray(v, float) - self.mean) / self.std
        slope = 1.0 if self.lam is None else _yj_slope(s, self.lam) / self.std2
        return np.asarray(sem, float) / self.std * slope

    def raw(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, float)
        s = z if self.lam is None else _yj_inv(z * self.std2 + self.mean2, self.lam)
        return s * self.std + self.mean

    def raw_sd(self, z: np.ndarray, sd: np.ndarray) -> np.ndarray:
        """A model-scale sd mapped to raw units (half the width of the mapped +-1 sd interval)."""
        return 0.5 * np.abs(self.raw(np.asarray(z) + sd) - self.raw(np.asarray(z) - sd))


class Optimizer:
    def __init__(self, space: SearchSpace, budget: int, seed: int = 0, options: EngineOptions | None = None,
                 n_init: int | None = None):
        if budget < 1:
            raise ValueError("budget must be at least 1")
        self.space = space
        self.budget = budget
        self.seed = int(seed)
        self.options = options or EngineOptions()
        self.n_init = initial_design_size(space.dim, budget) if n_init is None else int(n_init)
        self.theta: np.ndarray | None = None
        self._sobol = np.empty((0, space.dim))

    # ------------------------------------------------------------------ Sobol design
    def design_point(self, index: int) -> np.ndarray:
        """Point `index` of the seeded, scrambled Sobol sequence, integer coordinates snapped."""
        if index >= len(self._sobol):
            m = max(4, math.ceil(math.log2(max(index + 1, self.budget, 2))))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._sobol = qmc.Sobol(self.space.dim, scramble=True, seed=self.seed).random_base2(m)
        return self.space.snap(self._sobol[index])

    # ------------------------------------------------------------------ model
    def _targets(self, obs: list[Observation]) -> tuple[np.ndarray, np.ndarray, np.ndarray, Standardiser]:
        ok = np.array([not o.failed and math.isfinite(o.value) for o in obs])
        vals = np.array([o.value for o in obs], float)
        good = vals[ok]
        cap = math.inf
        if self.options.winsorize and len(good) >= 4:
            q1, q3 = np.percentile(good, [25, 75])
            cap = q3 + self.options.winsorize * (q3 - q1)
        y = np.where(ok, np.minimum(vals, cap), 0.0)
        y[~ok] = np.max(y[ok])  # a failure is modelled as the worst plausible result
        st = Standardiser.fit(y, self.options.power_transform)
        sem = np.array([o.sem if (o.sem is not None and ok[i]) else 0.0 for i, o in enumerate(obs)], float)
        X = np.array([o.u for o in obs], float)
        return X, st.y(y), st.sem(y, sem) ** 2, st

    def fit(self, obs: list[Observation], rng: np.random.Generator) -> tuple[GaussianProcess, Standardiser]:
        X, y, noise, st = self._targets(obs)
        gp = GaussianProcess(X, y, noise, self.options.priors)
        large = len(obs) > self.options.large_n
        starts = [self.theta] if self.theta is not None and len(self.theta) == gp.d + 3 else []
        if not large or not starts:
            starts.append(gp.default_theta())
        gp.fit(rng, starts=starts, n_random=0 if large else self.options.fit_random_starts)
        self.theta = gp.theta.copy()
        return gp, st

    # ------------------------------------------------------------------ proposals
    @threadpool_limits.wrap(limits=1, user_api="blas")
    def suggest(self, obs: list[Observation], pending: list[np.ndarray] | None = None, n: int = 1,
                index: int | None = None) -> list[Proposal]:
        """n new points. `pending` are points being evaluated (treated as Kriging-believer
        fantasies); index is the trial number of the first proposal (default: len(obs)+len(pending))."""
        pending = [np.asarray(p, float) for p in (pending or [])]
        index = len(obs) + len(pending) if index is None else index
        n_ok = sum(1 for o in obs if not o.failed and math.isfinite(o.value))
        out: list[Proposal] = []
        gp = st = None
        for k in range(n):
            i = index + k
            if i < self.n_init or n_ok < 2:
                out.append(Proposal(self.design_point(i), "sobol"))
                continue
            rng = np.random.default_rng([self.seed, i])
            if gp is None:
                gp, st = self.fit(obs, rng)
                fantasies = pending + [p.u for p in out]
                if fantasies:
                    F = np.array(fantasies)
                    gp = gp.condition(F, gp.predict(F)[0])
            prop = self._propose(gp, st, len(obs), rng)
            if prop is None:  # the model only wants to re-measure known points: explore instead
                prop = Proposal(self.design_point(i), "sobol")
            out.append(prop)
            gp = gp.condition(prop.u[None], gp.predict(prop.u[None])[0])
        return out

    def _propose(self, gp: GaussianProcess, st: Standardiser, n_obs: int, rng: np.random.Generator
                 ) -> Proposal | None:
        Xo = gp.X[:n_obs]
        mu_obs = gp.predict(Xo)[0]
        best = float(np.min(mu_obs))  # noisy incumbent: best posterior mean over observed points
        step = self._ei_step(gp, best, Xo[np.argsort(mu_obs)[:5]], rng, n_obs)
        if step is None:
            return None
        u, mu, var, val = step
        return Proposal(u, "gp", float(st.raw(mu)), float(st.raw_sd(mu, math.sqrt(var))), float(val))

    def _ei_step(self, gp: GaussianProcess, best: float, top: np.ndarray, rng: np.random.Generator,
                 n_obs: int) -> tuple[np.ndarray, float, float, float] | None:
        """The lattice point with the highest log EI over `best` (model scale) and its mean, variance
        and log EI: multi-start optimisation with extra raw samples around `top`, then the integer
        neighbours of every end point."""
        o = self.options
        d = self.space.dim
        local = []
        if o.local_samples and len(top):
            per = max(1, o.local_samples // (2 * len(top)))
            for scale in (0.02, 0.1):
                local.append(np.repeat(top, per, axis=0) + scale * rng.standard_normal((per * len(top), d)))
        ends, _ = maximise(lambda X: log_ei_and_grad(gp, X, best), d, rng, o.raw_samples, o.num_restarts,
                           np.vstack(local) if local else None)
        cands = np.vstack([self.space.rounded_neighbours(e) for e in ends])
        cands = np.unique(cands, axis=0)
        mu, var = gp.predict(cands)
        vals = log_ei(mu, var, best)
        order = np.argsort(-vals)
        choice = order[0]
        dist = np.array([np.min(np.max(np.abs(gp.X - c), axis=1)) for c in cands])
        d_obs = np.min(np.max(np.abs(gp.X[:n_obs] - cands[choice]), axis=1))
        if o.min_distance > 0 and d_obs <= o.min_distance:
            return None  # log EI peaks on an observed point: the model has converged there
        for j in order:  # skip points already observed or pending when an alternative exists
            if dist[j] > 1e-9:
                choice = j
                break
        return cands[choice], float(mu[choice]), float(var[choice]), float(vals[choice])

    # ------------------------------------------------------------------ recommendation
    @threadpool_limits.wrap(limits=1, user_api="blas")
    def recommend(self, obs: list[Observation]) -> tuple[int, float, float]:
        """Index of the observed, non-failed point with the lowest posterior mean, with that mean and
        its posterior sd in raw units. With fewer than 2 successes: the best observation itself."""
        ok = [i for i, o in enumerate(obs) if not o.failed and math.isfinite(o.value)]
        if not ok:
            raise ValueError("no successful trial to recommend from")
        if len(ok) < 2:
            return ok[0], float(obs[ok[0]].value), float(obs[ok[0]].sem or 0.0)
        gp, st = self.fit(obs, np.random.default_rng([self.seed, len(obs), 7]))
        mu, var = gp.predict(np.array([obs[i].u for i in ok]))
        j = int(np.argmin(mu))
        return ok[j], float(st.raw(mu[j])), float(st.raw_sd(mu[j], math.sqrt(var[j])))
