"""Log expected improvement (for minimisation) and its multi-start optimisation on the unit cube.

log EI = log h(u) + log sigma with u = (best - mu) / sigma and h(u) = phi(u) + u Phi(u). h is
computed in log space without cancellation (Ament et al. 2023): directly for u > -1; below, as
log phi(u) + log(1 - |u| Phi(u)/phi(u)) with Phi/phi = sqrt(pi/2) erfcx(-u/sqrt 2); below -1e3 the
asymptotic series of that bracket, 1/u^2 - 3/u^4 + 15/u^6, so it stays finite for any finite u.
The derivative of log h is Phi(u)/h(u), computed as exp(log Phi - log h).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize
from scipy.special import erfcx, log_ndtr, ndtr
from scipy.stats import qmc

from .gp import GaussianProcess

LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
SQRT_HALF_PI = math.sqrt(0.5 * math.pi)


def log_h(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """log(phi(u) + u Phi(u)) and its derivative Phi(u) / h(u)."""
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    log_phi = -0.5 * u * u - LOG_SQRT_2PI
    hi = u > -1.0
    uh = u[hi]
    out[hi] = np.log(np.exp(log_phi[hi]) + uh * ndtr(uh))
    mid = (~hi) & (u >= -1e3)
    um = u[mid]
    w = np.log(-um) + np.log(SQRT_HALF_PI * erfcx(-um / math.sqrt(2.0)))  # log(|u| Phi/phi) < 0
    out[mid] = log_phi[mid] + np.log(-np.expm1(w))
    far = u < -1e3
    inv2 = 1.0 / (u[far] * u[far])
    out[far] = log_phi[far] + np.log(inv2 * (1.0 - 3.0 * inv2 + 15.0 * inv2 * inv2))
    dlog = np.empty_like(u)
    near = ~far
    dlog[near] = np.exp(log_ndtr(u[near]) - out[near])
    dlog[far] = -u[far] - 2.0 / u[far]  # Phi/h ~ |u| (1 + 2/u^2): the logs above would cancel
    return out, dlog


def log_ei(mu: np.ndarray, var: np.ndarray, best: float) -> np.ndarray:
    sigma = np.sqrt(var)
    return log_h((best - mu) / sigma)[0] + np.log(sigma)


def log_ei_and_grad(gp: GaussianProcess, X: np.ndarray, best: float) -> tuple[np.ndarray, np.ndarray]:
    """log EI at the rows of X and its gradient in X (analytic)."""
    mu, var, dmu, dvar = gp.predict(X, grad=True)
    sigma = np.sqrt(var)
    u = (best - mu) / sigma
    lh, dlh = log_h(u)
    dsigma = dvar / (2.0 * sigma[:, None])
    du = -(dmu + u[:, None] * dsigma) / sigma[:, None]
    return lh + np.log(sigma), dlh[:, None] * du + dsigma / sigma[:, None]


def _pick_starts(values: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Boltzmann selection on standardised values (eta = 1), always keeping the best (BoTorch)."""
    finite = np.where(np.isfinite(values), values, -np.inf)
    order = np.argsort(-finite)
    if len(values) <= k:
        return order
    z = (finite - finite[order[0]]) / max(np.nanstd(finite[np.isfinite(finite)]), 1e-12)
    w = np.exp(np.clip(z, -700, 0))
    w[order[0]] = 0.0
    rest = rng.choice(len(values), size=k - 1, replace=False, p=w / w.sum()) if w.sum() > 0 else order[1:k]
    return np.r_[order[0], rest]


def maximise(fun: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], d: int, rng: np.random.Generator,
             raw_samples: int = 1024, num_restarts: int = 10, extra_raw: np.ndarray | None = None,
             maxiter: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Maximises a batched function (rows -> values, gradients) on [0, 1]^d: scrambled Sobol raw
    samples (plus extra_raw), Boltzmann-selected starts, L-BFGS-B from each. Returns the end points
    and values, best first."""
    m = 1 << max(0, math.ceil(math.log2(raw_samples)))
    raw = qmc.Sobol(d, scramble=True, seed=rng).random_base2(int(math.log2(m)))
    if extra_raw is not None and len(extra_raw):
        raw = np.vstack([raw, np.clip(extra_raw, 0.0, 1.0)])
    vals = np.concatenate([fun(raw[i:i + 2048])[0] for i in range(0, len(raw), 2048)])
    starts = raw[_pick_starts(vals, num_restarts, rng)]
    ends = np.empty_like(starts)
    end_vals = np.empty(len(starts))
    # one L-BFGS-B per start: a joint run over all starts shares one line search, and the flat
    # starts (log EI of -500) then stall the promising ones (measured: -10.2 vs -3.3 on Hartmann6)
    for i, x0 in enumerate(starts):
        def neg(x: np.ndarray) -> tuple[float, np.ndarray]:
            v, g = fun(x[None])
            if not np.isfinite(v[0]):
                return 1e10, np.zeros(d)
            return float(-v[0]), -g[0]

        res = minimize(neg, x0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * d,
                       options={"maxiter": maxiter})
        x = np.clip(res.x, 0.0, 1.0)
        v = float(fun(x[None])[0][0])
        start_v = float(fun(x0[None])[0][0])
        ends[i], end_vals[i] = (x, v) if v >= start_v else (x0, start_v)
    order = np.argsort(-end_vals)
    return ends[order], end_vals[order]
