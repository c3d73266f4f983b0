"""The tuner's numerical engine: GP, log-EI, gradients, design, integers, batches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rangeslam.tuning.acquisition import log_ei, log_ei_and_grad, log_h
from rangeslam.tuning.engine import (
    EngineOptions,
    Observation,
    Optimizer,
    Standardiser,
    initial_design_size,
)
from rangeslam.tuning.gp import GaussianProcess
from rangeslam.tuning.space import Param, SearchSpace
from scipy.stats import norm
from threadpoolctl import threadpool_limits


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _data(n: int = 15, d: int = 2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.random((n, d))
    y = np.sin(5.0 * X[:, 0]) + (X[:, 1] - 0.3) ** 2
    return X, (y - y.mean()) / y.std()


def test_gp_posterior_interpolates_noiseless_data():
    X, y = _data()
    gp = GaussianProcess(X, y).fit(np.random.default_rng(1))
    mu, var = gp.predict(X)
    assert np.max(np.abs(mu - y)) < 2e-2
    assert np.max(var) < 1e-2 * gp.signal_variance
    _, var_far = gp.predict(np.array([[1e4, 1e4]]))
    assert var_far[0] == pytest.approx(gp.signal_variance, rel=1e-3)


def test_gp_fixed_noise_is_respected():
    X, y = _data()
    noisy = GaussianProcess(X, y, fixed_noise=np.full(len(y), 0.5), theta=None)
    exact = GaussianProcess(X, y, fixed_noise=np.zeros(len(y)), theta=noisy.theta)
    r_noisy = np.abs(noisy.predict(X)[0] - y).max()
    r_exact = np.abs(exact.predict(X)[0] - y).max()
    assert r_exact < 0.5 * r_noisy


def test_marginal_likelihood_gradient_matches_finite_differences():
    X, y = _data(20, 3)
    gp = GaussianProcess(X, y, fixed_noise=np.full(20, 1e-3))
    rng = np.random.default_rng(3)
    for _ in range(3):
        th = gp.sample_theta(rng)
        _, g = gp.neg_log_posterior(th)
        eps = 1e-5
        num = np.array([(gp.neg_log_posterior(th + eps * e)[0] - gp.neg_log_posterior(th - eps * e)[0])
                        / (2 * eps) for e in np.eye(len(th))])
        np.testing.assert_allclose(g, num, rtol=1e-4, atol=1e-4)


def _moderate_gp(n: int, d: int) -> GaussianProcess:
    X, y = _data(n, d)
    return GaussianProcess(X, y, theta=np.r_[np.log(np.linspace(0.2, 0.6, d)), np.log(1.5), np.log(1e-4), 0.1])


def test_posterior_input_gradients_match_finite_differences():
    gp = _moderate_gp(20, 3)
    Xs = np.random.default_rng(5).random((6, 3))
    _, _, dmu, dvar = gp.predict(Xs, grad=True)
    eps = 1e-6
    for j, e in enumerate(np.eye(3)):
        mp, vp = gp.predict(Xs + eps * e)
        mm, vm = gp.predict(Xs - eps * e)
        np.testing.assert_allclose(dmu[:, j], (mp - mm) / (2 * eps), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(dvar[:, j], (vp - vm) / (2 * eps), rtol=1e-5, atol=1e-6)


def test_log_ei_matches_direct_ei_where_ei_is_not_tiny():
    rng = np.random.default_rng(0)
    mu = rng.normal(0, 2, 200)
    sd = rng.uniform(0.05, 3, 200)
    best = 0.3
    u = (best - mu) / sd
    keep = u > -6
    direct = sd * (u * norm.cdf(u) + norm.pdf(u))
    np.testing.assert_allclose(log_ei(mu[keep], sd[keep] ** 2, best), np.log(direct[keep]), rtol=1e-9)


def test_log_ei_is_finite_and_monotone_where_ei_underflows():
    u = np.array([-30.0, -40.0, -999.0, -1001.0, -1e5, -1e12, -1e150])
    lh, dlh = log_h(u)
    assert np.all(np.isfinite(lh)) and np.all(np.isfinite(dlh))
    assert np.all(np.diff(lh) < 0)
    assert np.exp(lh[0]) == pytest.approx(norm.pdf(-30.0) / 30.0 ** 2 * (1 - 3 / 900 + 15 / 810000), rel=1e-3)
    # the branches join smoothly
    for edge in (-1.0, -1e3):
        a, b = log_h(np.array([edge - 1e-9, edge + 1e-9]))[0]
        assert abs(a - b) < 1e-6 * max(1.0, abs(a))


def test_log_h_derivative_matches_finite_differences_on_every_branch():
    u = np.array([2.0, 0.0, -0.5, -3.0, -50.0, -2000.0])
    eps = 1e-6 * np.maximum(1.0, np.abs(u))
    num = (log_h(u + eps)[0] - log_h(u - eps)[0]) / (2 * eps)
    np.testing.assert_allclose(log_h(u)[1], num, rtol=1e-5)


def test_log_ei_gradient_in_x_matches_finite_differences():
    gp = _moderate_gp(12, 2)
    best = float(gp.predict(gp.X)[0].min())
    Xs = np.random.default_rng(9).random((5, 2))
    _, g = log_ei_and_grad(gp, Xs, best)
    eps = 1e-6
    for j, e in enumerate(np.eye(2)):
        num = (log_ei_and_grad(gp, Xs + eps * e, best)[0] - log_ei_and_grad(gp, Xs - eps * e, best)[0]) / (2 * eps)
        np.testing.assert_allclose(g[:, j], num, rtol=1e-4, atol=1e-6)


def test_initial_design_size_is_quadratic_and_capped():
    assert initial_design_size(5, 1000) == 30  # d(d+1)
    assert initial_design_size(6, 1000) == 42
    assert initial_design_size(5, 60) == 24  # capped at 40 % of the budget
    assert initial_design_size(2, 30) == 6
    assert initial_design_size(6, 100) == 40
    assert initial_design_size(12, 60) == 24
    assert initial_design_size(12, 30) == 13  # never below d+1 ...
    assert initial_design_size(12, 10) == 10  # ... nor above the budget
    assert initial_design_size(3, 2) == 2


def test_a_proposal_on_a_known_point_becomes_the_next_sobol_point():
    s = SearchSpace([Param("x", 0.0, 1.0), Param("y", 0.0, 1.0)])
    obs = []
    for i in range(8):
        u = Optimizer(s, 30, seed=5, n_init=6).design_point(i)
        obs.append(Observation(u, float(np.sum((u - 0.35) ** 2))))
    gp = Optimizer(s, 30, seed=5, n_init=6, options=EngineOptions(min_distance=0.0)).suggest(obs)[0]
    assert gp.generator == "gp"
    # with a tolerance wider than any gap every log-EI peak counts as "on a known point"
    wide = Optimizer(s, 30, seed=5, n_init=6, options=EngineOptions(min_distance=0.9))
    p = wide.suggest(obs)[0]
    assert p.generator == "sobol"
    np.testing.assert_array_equal(p.u, wide.design_point(8))
    assert np.max(np.abs(p.u - gp.u)) > 1e-6


def test_outcome_transform_round_trips_and_leaves_right_skew_alone():
    left = np.r_[np.zeros(20), -np.linspace(0.1, 3.0, 6)]  # a few deep basins: Hartmann-like
    st = Standardiser.fit(left, power=True)
    assert st.lam is not None and st.lam > 1.0
    z = st.y(left)
    assert np.mean(z) == pytest.approx(0.0, abs=1e-9) and np.std(z) == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(st.raw(z), left, atol=1e-9)
    # SEMs follow the slope of the transform (finite differences)
    eps = 1e-6
    np.testing.assert_allclose(st.sem(left, np.full(len(left), eps)), np.abs(st.y(left + eps) - z), rtol=1e-4)
    # the deep tail is compressed relative to plain standardisation
    plain = Standardiser.fit(left, power=False)
    assert plain.lam is None
    assert (z.max() - z.min()) < (plain.y(left).max() - plain.y(left).min())
    right = np.r_[np.linspace(0.4, 2.0, 20), [50.0, 120.0, 300.0]]  # Branin-like bad tail: not touched
    st_r = Standardiser.fit(right, power=True)
    assert st_r.lam == pytest.approx(1.0)
    np.testing.assert_allclose(st_r.y(right), Standardiser.fit(right, power=False).y(right), atol=1e-9)


def _mixed_space() -> SearchSpace:
    return SearchSpace([Param("a", 0.5, 1.0), Param("n", 50, 2000, "int", True), Param("m", 2, 9, "int")])


def test_sobol_design_is_deterministic_per_seed():
    s = _mixed_space()
    a = np.array([Optimizer(s, 30, seed=3).design_point(i) for i in range(10)])
    b = np.array([Optimizer(s, 30, seed=3).design_point(i) for i in range(10)])
    c = np.array([Optimizer(s, 30, seed=4).design_point(i) for i in range(10)])
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.05
    assert len({tuple(r) for r in a}) == 10


def _objective(params: dict) -> float:
    return (params["a"] - 0.7) ** 2 + (math.log(params["n"]) - math.log(300)) ** 2 / 10 + (params["m"] - 6) ** 2 / 50


def test_integer_parameters_are_proposed_exactly_as_ints():
    s = _mixed_space()
    opt = Optimizer(s, 20, seed=1)
    obs: list[Observation] = []
    gp_props = 0
    for _ in range(14):
        prop = opt.suggest(obs)[0]
        params = s.to_params(prop.u)
        assert type(params["n"]) is int and type(params["m"]) is int
        assert 50 <= params["n"] <= 2000 and 2 <= params["m"] <= 9
        np.testing.assert_array_equal(s.snap(prop.u), prop.u)  # the model saw the exact integer
        gp_props += prop.generator == "gp"
        obs.append(Observation(prop.u, _objective(params)))
    assert gp_props == 14 - opt.n_init
    j, mean, _ = opt.recommend(obs)
    assert obs[j].value == min(o.value for o in obs) or mean <= obs[j].value + 0.05


def test_batch_proposals_are_distinct_and_deterministic():
    s = _mixed_space()
    obs = []
    opt = Optimizer(s, 30, seed=2, n_init=8)
    for i in range(8):
        u = opt.design_point(i)
        obs.append(Observation(u, _objective(s.to_params(u))))
    a = Optimizer(s, 30, seed=2, n_init=8).suggest(obs, n=3)
    b = Optimizer(s, 30, seed=2, n_init=8).suggest(obs, n=3)
    assert [p.generator for p in a] == ["gp"] * 3
    pts = np.array([p.u for p in a])
    assert len({tuple(r) for r in pts}) == 3
    np.testing.assert_array_equal(pts, np.array([p.u for p in b]))


def test_pending_points_steer_proposals_away():
    s = SearchSpace([Param("x", 0.0, 1.0), Param("y", 0.0, 1.0)])
    opt = Optimizer(s, 30, seed=0, n_init=6)
    obs = [Observation(opt.design_point(i), float(np.sum((opt.design_point(i) - 0.4) ** 2))) for i in range(6)]
    first = opt.suggest(obs)[0].u
    again = opt.suggest(obs, pending=[first])[0].u
    assert np.abs(first - again).max() > 1e-3


def test_failed_trials_are_modelled_as_the_worst_result_not_dropped():
    s = SearchSpace([Param("x", 0.0, 1.0), Param("y", 0.0, 1.0)])
    opt = Optimizer(s, 30, seed=0, n_init=6)
    obs = [Observation(opt.design_point(i), 0.1 * i) for i in range(6)]
    obs.append(Observation(np.array([0.9, 0.9]), 1e6, failed=True))
    _, y, _, _ = opt._targets(obs)
    assert len(y) == 7 and y[-1] == pytest.approx(y[:-1].max())


def test_engine_finds_the_minimum_of_a_smooth_2d_function():
    s = SearchSpace([Param("x", 0.0, 1.0), Param("y", 0.0, 1.0)])
    opt = Optimizer(s, 20, seed=0)
    obs = []
    centre = np.array([0.62, 0.27])
    for _ in range(20):
        u = opt.suggest(obs)[0].u
        obs.append(Observation(u, float(np.sum((u - centre) ** 2 * [1.0, 2.0]))))
    j, _, _ = opt.recommend(obs)
    assert obs[j].value < 1e-4
