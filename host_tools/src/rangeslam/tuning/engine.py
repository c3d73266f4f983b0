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
from scipy.stats import qmc
from threadpoolctl import threadpool_limits

from .acquisition import log_ei, log_ei_and_grad, maximise
from .gp import GaussianProcess, Priors
from .space import SearchSpace


def initial_design_size(dim: int, budget: int) -> int:
    """Sobol trials before the GP takes over.

    Quadratic in the dimension like the paper's design: (d+1)(d+2)/2, the number of coefficients of a
    full quadratic response surface in d parameters. Capped at a quarter of the budget so that at least
    three quarters go to BO, but never below d+1 (the fewest points that pin down a trend in every
    direction), and never above the budget. paper5 (d=5): 21; with budget 60: 15.
    """
    quad = (dim + 1) * (dim + 2) // 2
    return max(1, min(budget, max(min(quad, budget // 4), dim + 1)))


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
    priors: Priors = field(default_factory=Priors)


@dataclass
class Standardiser:
    mean: float
    std: float

    def y(self, v: np.ndarray) -> np.ndarray:
        return (np.asarray(v, float) - self.mean) / self.std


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
        mean, std = float(np.mean(y)), float(np.std(y))
        st = Standardiser(mean, std if std > 1e-12 else 1.0)
        sem = np.array([o.sem if (o.sem is not None and ok[i]) else 0.0 for i, o in enumerate(obs)], float)
        X = np.array([o.u for o in obs], float)
        return X, st.y(y), (sem / st.std) ** 2, st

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
            out.append(prop)
            gp = gp.condition(prop.u[None], gp.predict(prop.u[None])[0])
        return out

    def _propose(self, gp: GaussianProcess, st: Standardiser, n_obs: int, rng: np.random.Generator
                 ) -> Proposal:
        o = self.options
        d = self.space.dim
        mu_obs = gp.predict(gp.X[:n_obs])[0]
        best = float(np.min(mu_obs))  # noisy incumbent: best posterior mean over observed points
        top = gp.X[np.argsort(mu_obs)[: min(5, n_obs)]]
        local = []
        if o.local_samples:
            per = max(1, o.local_samples // (2 * len(top)))
            for scale in (0.02, 0.1):
                local.append(np.repeat(top, per, axis=0) + scale * rng.standard_normal((per * len(top), d)))
        ends, _ = maximise(lambda X: log_ei_and_grad(gp, X, best), d, rng, o.raw_samples, o.num_restarts,
                           np.vstack(local) if local else None)
        cands = np.vstack([self.space.rounded_neighbours(e) for e in ends[: min(5, len(ends))]])
        cands = np.unique(cands, axis=0)
        mu, var = gp.predict(cands)
        vals = log_ei(mu, var, best)
        order = np.argsort(-vals)
        seen = gp.X
        choice = order[0]
        for j in order:  # skip points already observed or pending when an alternative exists
            if np.min(np.max(np.abs(seen - cands[j]), axis=1)) > 1e-9:
                choice = j
                break
        u = cands[choice]
        return Proposal(u, "gp", float(mu[choice] * st.std + st.mean), float(math.sqrt(var[choice]) * st.std),
                        float(vals[choice]))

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
        return ok[j], float(mu[j] * st.std + st.mean), float(math.sqrt(var[j]) * st.std)
