"""Gaussian-process regression on the unit cube: Matérn-5/2 ARD kernel, constant mean, fixed
per-point noise plus an inferred noise floor, hyperparameters by maximum a posteriori (marginal
likelihood + priors) with analytic gradients, and predictions with analytic input gradients.

Inputs are expected in [0, 1]^d and outcomes standardised (mean 0, variance 1): the priors below are
written for that scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, cholesky, lapack, solve_triangular
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

SQRT5 = math.sqrt(5.0)
LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class Priors:
    """Priors and floors of the hyperparameters (standardised outcomes, unit-cube inputs).

    Lengthscales: LogNormal(sqrt(2) + ln(d)/2, sqrt(3)), the dimension-scaled prior of Hvarfner et al.
    (2024) that BoTorch uses, with BoTorch's floor 0.025. Signal variance: floored at 1, the variance of
    the standardised data, so that unexplored regions stay as uncertain as the data are spread (fitted
    values below 1 made EI ignore whole dimensions), under a weak Gamma(2, 0.001). Inferred noise floor:
    LogNormal(-8, 2) on the variance, bounded below by 1e-6; the fixed per-point noise carries what
    repeats measured (LogNormal(-4, 1), BoTorch's, held Branin's regret near 1e-2.5 at 30 evaluations).
    Constant mean: Normal(0, 1).
    """

    ls_log_loc: float | None = None  # None: the dimension-scaled location
    ls_floor: float = 0.025
    ls_ceiling: float = 100.0
    ls_log_sd: float = math.sqrt(3.0)
    sf2_shape: float = 2.0
    sf2_rate: float = 0.001
    sf2_bounds: tuple[float, float] = (1.0, 1e3)
    noise_log_mean: float = -8.0
    noise_log_sd: float = 2.0
    noise_bounds: tuple[float, float] = (1e-6, 10.0)
    mean_sd: float = 1.0

    def ls_log_mean(self, d: int) -> float:
        return math.sqrt(2.0) + 0.5 * math.log(d) if self.ls_log_loc is None else self.ls_log_loc


def _matern(r: np.ndarray, sf2: float) -> tuple[np.ndarray, np.ndarray]:
    """k(r) and g(r) = -(dk/dr)/r, both finite at r = 0."""
    e = np.exp(-SQRT5 * r)
    k = sf2 * (1.0 + SQRT5 * r + (5.0 / 3.0) * r * r) * e
    g = (5.0 / 3.0) * sf2 * (1.0 + SQRT5 * r) * e
    return k, g


class GaussianProcess:
    """theta = [log lengthscales (d), log signal variance, log noise floor, constant mean]."""

    def __init__(self, X: np.ndarray, y: np.ndarray, fixed_noise: np.ndarray | None = None,
                 priors: Priors | None = None, theta: np.ndarray | None = None):
        self.X = np.atleast_2d(np.asarray(X, dtype=float))
        self.y = np.asarray(y, dtype=float).ravel()
        n, d = self.X.shape
        if len(self.y) != n or n == 0:
            raise ValueError("X and y need the same, non-zero number of rows")
        self.d = d
        self.fixed_noise = np.zeros(n) if fixed_noise is None else np.asarray(fixed_noise, float).ravel()
        self.priors = priors or Priors()
        self._diff2 = (self.X[:, None, :] - self.X[None, :, :]) ** 2
        self.theta = self.default_theta() if theta is None else np.asarray(theta, float)
        self._factorise()

    # ------------------------------------------------------------------ hyperparameters
    def default_theta(self) -> np.ndarray:
        p = self.priors
        mode_ls = p.ls_log_mean(self.d) - p.ls_log_sd ** 2  # mode of the lognormal
        ls0 = math.log(min(max(math.exp(mode_ls), p.ls_floor), p.ls_ceiling))
        return np.r_[np.full(self.d, ls0), 0.0, p.noise_log_mean, 0.0]

    def bounds(self) -> list[tuple[float, float]]:
        p = self.priors
        return ([(math.log(p.ls_floor), math.log(p.ls_ceiling))] * self.d
                + [tuple(map(math.log, p.sf2_bounds)), tuple(map(math.log, p.noise_bounds)), (-10.0, 10.0)])

    def sample_theta(self, rng: np.random.Generator) -> np.ndarray:
        p = self.priors
        ls = rng.normal(p.ls_log_mean(self.d), p.ls_log_sd, self.d)
        sf2 = math.log(rng.gamma(p.sf2_shape, 1.0 / p.sf2_rate))
        noise = rng.normal(p.noise_log_mean, p.noise_log_sd)
        th = np.r_[ls, sf2, noise, rng.normal(0.0, p.mean_sd)]
        lo, hi = np.array(self.bounds()).T
        return np.clip(th, lo, hi)

    def neg_log_posterior(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """-(log marginal likelihood + log prior) and its gradient in theta."""
        d, p = self.d, self.priors
        ls2 = np.exp(2.0 * theta[:d])
        sf2, sn2, c = math.exp(theta[d]), math.exp(theta[d + 1]), theta[d + 2]
        r2 = self._diff2 @ (1.0 / ls2)
        kf, g = _matern(np.sqrt(r2), sf2)
        K = kf.copy()
        K[np.diag_indices_from(K)] += self.fixed_noise + sn2
        try:
            L = cholesky(K, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            return 1e25, np.zeros_like(theta)
        resid = self.y - c
        alpha = cho_solve((L, True), resid, check_finite=False)
        n = len(resid)
        nll = 0.5 * resid @ alpha + np.log(np.diag(L)).sum() + 0.5 * n * LOG_2PI
        kinv, info = lapack.dpotri(L, lower=1)
        if info != 0:
            return 1e25, np.zeros_like(theta)
        kinv = np.tril(kinv) + np.tril(kinv, -1).T
        W = np.outer(alpha, alpha) - kinv
        grad = np.empty_like(theta)
        # dK/dlog(l_k) = g * diff_k^2 / l_k^2
        grad[:d] = -0.5 * ((W * g).ravel() @ self._diff2.reshape(-1, d)) / ls2
        grad[d] = -0.5 * np.sum(W * kf)
        grad[d + 1] = -0.5 * (alpha @ alpha - np.trace(kinv)) * sn2
        grad[d + 2] = -alpha.sum()
        # priors (as densities over theta, i.e. including the log Jacobian)
        mu_ls = p.ls_log_mean(d)
        nlp = nll + 0.5 * np.sum((theta[:d] - mu_ls) ** 2) / p.ls_log_sd ** 2
        grad[:d] += (theta[:d] - mu_ls) / p.ls_log_sd ** 2
        nlp += -p.sf2_shape * theta[d] + p.sf2_rate * sf2
        grad[d] += -p.sf2_shape + p.sf2_rate * sf2
        nlp += 0.5 * ((theta[d + 1] - p.noise_log_mean) / p.noise_log_sd) ** 2
        grad[d + 1] += (theta[d + 1] - p.noise_log_mean) / p.noise_log_sd ** 2
        nlp += 0.5 * (c / p.mean_sd) ** 2
        grad[d + 2] += c / p.mean_sd ** 2
        return float(nlp), grad

    @threadpool_limits.wrap(limits=1, user_api="blas")
    def fit(self, rng: np.random.Generator, starts: list[np.ndarray] | None = None, n_random: int = 2,
            maxiter: int = 200) -> GaussianProcess:
        """MAP hyperparameters by multi-start L-BFGS-B from the given starts (default: the prior
        mode) plus n_random draws from the prior. Keeps the best; refactorises."""
        cands = list(starts) if starts else [self.default_theta()]
        cands += [self.sample_theta(rng) for _ in range(n_random)]
        bounds = self.bounds()
        lo, hi = np.array(bounds).T
        best_x, best_f = self.theta, self.neg_log_posterior(self.theta)[0]
        for x0 in cands:
            res = minimize(self.neg_log_posterior, np.clip(x0, lo, hi), jac=True, method="L-BFGS-B",
                           bounds=bounds, options={"maxiter": maxiter})
            if np.isfinite(res.fun) and res.fun < best_f:
                best_x, best_f = res.x, float(res.fun)
        self.theta = np.asarray(best_x, float)
        self._factorise()
        return self

    # ------------------------------------------------------------------ posterior
    @property
    def lengthscales(self) -> np.ndarray:
        return np.exp(self.theta[: self.d])

    @property
    def signal_variance(self) -> float:
        return math.exp(self.theta[self.d])

    @property
    def noise_floor(self) -> float:
        return math.exp(self.theta[self.d + 1])

    @property
    def mean_constant(self) -> float:
        return float(self.theta[self.d + 2])

    def _factorise(self) -> None:
        d = self.d
        ls2 = np.exp(2.0 * self.theta[:d])
        K, _ = _matern(np.sqrt(self._diff2 @ (1.0 / ls2)), self.signal_variance)
        K[np.diag_indices_from(K)] += self.fixed_noise + self.noise_floor
        jitter = 0.0
        for _ in range(8):
            try:
                self._L = cholesky(K + jitter * np.eye(len(K)), lower=True, check_finite=False)
                break
            except np.linalg.LinAlgError:
                jitter = max(1e-10, jitter * 10.0)
        else:
            raise np.linalg.LinAlgError("kernel matrix is not positive definite even with jitter")
        self._alpha = cho_solve((self._L, True), self.y - self.mean_constant, check_finite=False)

    def predict(self, Xs: np.ndarray, grad: bool = False):
        """Latent mean and variance at Xs (m x d). With grad=True also their gradients (m x d)."""
        Xs = np.atleast_2d(np.asarray(Xs, dtype=float))
        ls2 = np.exp(2.0 * self.theta[: self.d])
        sf2 = self.signal_variance
        diff = Xs[:, None, :] - self.X[None, :, :]
        r = np.sqrt(np.maximum((diff * diff) @ (1.0 / ls2), 0.0))
        ks, g = _matern(r, sf2)
        mu = self.mean_constant + ks @ self._alpha
        v = solve_triangular(self._L, ks.T, lower=True, check_finite=False)
        var = np.maximum(sf2 - np.sum(v * v, axis=0), 1e-12 * sf2)
        if not grad:
            return mu, var
        dks = -g[:, :, None] * diff / ls2  # d k(x, X_i) / dx
        dmu = np.einsum("mnd,n->md", dks, self._alpha)
        a = solve_triangular(self._L, v, lower=True, trans="T", check_finite=False)  # K^-1 k
        dvar = -2.0 * np.einsum("mnd,nm->md", dks, a)
        return mu, var, dmu, dvar

    def condition(self, Xnew: np.ndarray, ynew: np.ndarray, noise_new: np.ndarray | None = None
                  ) -> GaussianProcess:
        """A new GP with extra observations and the same hyperparameters (for fantasies)."""
        Xnew = np.atleast_2d(Xnew)
        ynew = np.atleast_1d(ynew)
        nz = np.zeros(len(ynew)) if noise_new is None else np.atleast_1d(noise_new)
        return GaussianProcess(np.vstack([self.X, Xnew]), np.r_[self.y, ynew], np.r_[self.fixed_noise, nz],
                               self.priors, self.theta)
