"""Tests of fl_drake.learning.gaussian_process: online sliding window == batch GP, policies, robustness, I/O."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel


def batch_gp(X, Y, Xq, ls, sf2, noise, jitter, in_scale, out_scale):
    """Independent batch GP: plain numpy, np.linalg.solve, explicit differences."""
    Z = X / in_scale / ls
    Zq = np.atleast_2d(Xq) / in_scale / ls
    Ys = Y / out_scale
    K = sf2 * np.exp(-0.5 * ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1))
    A = K + (noise + jitter) * np.eye(len(Z))
    Kq = sf2 * np.exp(-0.5 * ((Zq[:, None, :] - Z[None, :, :]) ** 2).sum(-1))
    mean = Kq @ np.linalg.solve(A, Ys) * out_scale
    var = sf2 - np.einsum("ij,ji->i", Kq, np.linalg.solve(A, Kq.T))
    return mean, np.sqrt(np.maximum(var, 0.0))[:, None] * out_scale


def make_gp(d=2, p=2, capacity=10, noise=1e-3, refactor_every=200, in_scale=None, out_scale=None, **cfg):
    ls = tuple(np.linspace(0.8, 1.5, d))
    config = GPConfig(capacity=capacity, noise_variance=noise, refactor_every=refactor_every, **cfg)
    return OnlineGaussianProcess(d, p, SquaredExponentialKernel(ls, 1.3), config, in_scale, out_scale)


def target(X):
    X = np.atleast_2d(X)
    return np.column_stack([np.sin(X.sum(1)), np.cos(X[:, 0]) * X[:, -1], X[:, 0] ** 2])


def assert_matches_batch(gp, Xq, rtol):
    k = gp.kernel
    mean, std = gp.predict(Xq, return_std=True)
    mb, sb = batch_gp(
        gp.X,
        gp.Y,
        Xq,
        np.array(k.lengthscales),
        k.signal_variance,
        gp.config.noise_variance,
        gp.config.jitter,
        gp.input_scale,
        gp.output_scale,
    )
    scale_m = max(1.0, np.abs(mb).max())
    scale_s = max(1.0, np.abs(sb).max())
    np.testing.assert_allclose(mean, mb, rtol=0, atol=rtol * scale_m)
    np.testing.assert_allclose(std, sb, rtol=0, atol=rtol * scale_s)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    d=st.integers(1, 3),
    p=st.integers(1, 3),
    capacity=st.integers(1, 12),
    slides=st.integers(0, 60),
    noise=st.sampled_from([1e-4, 1e-2, 0.3]),
    refactor_every=st.sampled_from([1, 7, 10**9]),
    scaled=st.booleans(),
)
def test_online_equals_batch_random_streams(seed, d, p, capacity, slides, noise, refactor_every, scaled):
    rng = np.random.default_rng(seed)
    in_scale = rng.uniform(0.5, 2.0, d) if scaled else None
    out_scale = rng.uniform(0.5, 3.0, p) if scaled else None
    gp = make_gp(d, p, capacity, noise, refactor_every, in_scale, out_scale)
    m = capacity + slides
    X = rng.normal(size=(m, d))
    Y = target(X)[:, :p] + 0.01 * rng.normal(size=(m, p))
    for i in range(m):
        assert gp.add(X[i], Y[i])
        if i in (0, capacity - 1, m // 2):
            assert_matches_batch(gp, rng.normal(size=(4, d)), 1e-8)
    assert gp.n_samples == capacity
    np.testing.assert_array_equal(gp.X, X[-capacity:])  # FIFO window, oldest first
    np.testing.assert_array_equal(gp.Y, Y[-capacity:])
    assert_matches_batch(gp, rng.normal(size=(5, d)), 1e-8)
    xq = rng.normal(size=d)  # single-point fast path agrees with the batch path
    m1, s1 = gp.predict(xq, return_std=True)
    mb, sb = gp.predict(xq[None, :], return_std=True)
    np.testing.assert_allclose(m1, mb[0], atol=1e-12)
    np.testing.assert_allclose(s1, sb[0], atol=1e-12)


def test_ten_thousand_slides_without_refactor_stay_exact():
    rng = np.random.default_rng(1)
    gp = make_gp(d=2, p=2, capacity=8, noise=1e-4, refactor_every=10**9)
    X = rng.normal(size=(10_008, 2))
    Y = target(X)[:, :2]
    for x, y in zip(X, Y, strict=True):
        gp.add(x, y)
    assert_matches_batch(gp, rng.normal(size=(6, 2)), 1e-6)


def test_mean_gradient_matches_central_differences():
    rng = np.random.default_rng(2)
    gp = make_gp(d=3, p=3, capacity=30, in_scale=np.array([1.0, 2.0, 0.5]), out_scale=np.array([2.0, 1.0, 0.3]))
    X = rng.normal(size=(40, 3))
    gp.add_batch(X, target(X))
    x = rng.normal(size=3)
    J = gp.mean_gradient(x)
    assert J.shape == (3, 3)
    h = 1e-6
    J_fd = np.column_stack([(gp.predict(x + h * e) - gp.predict(x - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-7)


def test_fit_hyperparameters_recovers_known_lengthscale():
    rng = np.random.default_rng(0)
    n, d, p = 150, 2, 3
    ell, sf2, noise = np.array([0.5, 1.5]), 2.0, 1e-2
    X = rng.uniform(-3, 3, size=(n, d))
    Z = X / ell
    K = sf2 * np.exp(-0.5 * ((Z[:, None] - Z[None]) ** 2).sum(-1)) + 1e-8 * np.eye(n)
    Y = np.linalg.cholesky(K) @ rng.normal(size=(n, p)) + np.sqrt(noise) * rng.normal(size=(n, p))
    gp = OnlineGaussianProcess(d, p, SquaredExponentialKernel((1.0, 1.0)), GPConfig(capacity=n))
    lml_before = OnlineGaussianProcess(d, p, SquaredExponentialKernel((1.0, 1.0)), GPConfig(capacity=n))
    lml_before.add_batch(X, Y)
    assert gp.fit_hyperparameters(X, Y) is gp
    np.testing.assert_allclose(gp.kernel.lengthscales, ell, rtol=0.2)
    np.testing.assert_allclose(gp.kernel.signal_variance, sf2, rtol=0.5)
    np.testing.assert_allclose(gp.config.noise_variance, noise, rtol=0.5)
    assert gp.n_samples == n
    np.testing.assert_array_equal(gp.X, X)
    assert gp.log_marginal_likelihood() > lml_before.log_marginal_likelihood()


def test_log_marginal_likelihood_matches_numpy():
    rng = np.random.default_rng(3)
    gp = make_gp(d=2, p=2, capacity=15, noise=1e-2)
    X = rng.normal(size=(20, 2))
    gp.add_batch(X, target(X)[:, :2])
    Xd, Yd = gp.X, gp.Y
    Z = Xd / np.array(gp.kernel.lengthscales)
    A = gp.kernel.signal_variance * np.exp(-0.5 * ((Z[:, None] - Z[None]) ** 2).sum(-1))
    A += (gp.config.noise_variance + gp.config.jitter) * np.eye(len(Z))
    _, logdet = np.linalg.slogdet(A)
    expected = -0.5 * np.trace(Yd.T @ np.linalg.solve(A, Yd)) - logdet - len(Z) * np.log(2 * np.pi)
    np.testing.assert_allclose(gp.log_marginal_likelihood(), expected, rtol=1e-10)


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    gp = make_gp(d=3, p=2, capacity=12, decimation=2, in_scale=np.array([1.0, 2.0, 3.0]), out_scale=np.ones(2) * 4)
    X = rng.normal(size=(37, 3))
    gp.add_batch(X, target(X)[:, :2])
    path = tmp_path / "gp.npz"
    gp.save(path)
    loaded = OnlineGaussianProcess.load(path)
    assert loaded.kernel == gp.kernel and loaded.config == gp.config
    np.testing.assert_array_equal(loaded.input_scale, gp.input_scale)
    np.testing.assert_array_equal(loaded.output_scale, gp.output_scale)
    np.testing.assert_array_equal(loaded.X, gp.X)
    np.testing.assert_array_equal(loaded.Y, gp.Y)
    Xq = rng.normal(size=(5, 3))
    for a, b in zip(loaded.predict(Xq, return_std=True), gp.predict(Xq, return_std=True), strict=True):
        np.testing.assert_array_equal(a, b)
    X2 = rng.normal(size=(9, 3))  # the decimation counter survives: same future acceptances
    assert [loaded.add(x, y) for x, y in zip(X2, target(X2)[:, :2], strict=True)] == [
        gp.add(x, y) for x, y in zip(X2, target(X2)[:, :2], strict=True)
    ]
    np.testing.assert_array_equal(loaded.predict(Xq), gp.predict(Xq))


def test_copy_is_independent_and_reset_empties():
    rng = np.random.default_rng(5)
    gp = make_gp()
    X = rng.normal(size=(5, 2))
    gp.add_batch(X, target(X)[:, :2])
    twin = gp.copy()
    twin.add(np.ones(2), np.ones(2))
    assert gp.n_samples == 5 and twin.n_samples == 6
    gp.reset()
    assert gp.n_samples == 0 and twin.n_samples == 6
    assert gp.X.shape == (0, 2)
    mean, std = gp.predict(np.zeros(2), return_std=True)  # empty dataset = prior
    np.testing.assert_array_equal(mean, np.zeros(2))
    np.testing.assert_allclose(std, np.sqrt(gp.kernel.signal_variance) * np.ones(2))


def test_decimation_keeps_every_kth_offered_sample():
    gp = make_gp(capacity=50, decimation=3)
    X = np.random.default_rng(6).normal(size=(10, 2))
    added = [gp.add(x, y) for x, y in zip(X, target(X)[:, :2], strict=True)]
    assert added == [True, False, False] * 3 + [True]
    np.testing.assert_array_equal(gp.X, X[::3])
    assert gp.add_batch(X[:6], target(X[:6])[:, :2]) == 2


def test_variance_policy_adds_only_uncertain_samples():
    gp = make_gp(capacity=50, selection="variance", variance_threshold=0.1)
    x = np.array([0.3, -0.2])
    assert gp.add(x, target(x)[0, :2])  # empty dataset: prior std > threshold
    assert not gp.add(x + 1e-3, target(x)[0, :2])  # well explained: std ~ 0
    assert gp.add(x + 5.0, target(x + 5.0)[0, :2])  # far away
    assert gp.n_samples == 2
    gp2 = make_gp(capacity=50, selection="variance", variance_threshold=0.1, decimation=2)
    assert gp2.add(x, np.zeros(2)) and not gp2.add(x + 5.0, np.zeros(2))  # decimation first
    assert not gp2.add(x, np.zeros(2)) and gp2.n_samples == 1


@pytest.mark.parametrize("noise, jitter", [(1e-4, 1e-8), (0.0, 1e-12)])
def test_duplicates_do_not_raise(noise, jitter):
    gp = make_gp(capacity=6, noise=noise, jitter=jitter)
    x = np.array([0.1, 0.2])
    for i in range(40):
        gp.add(x + (1e-14 * i if i % 2 else 0.0), np.array([1.0, 2.0]))
    mean, std = gp.predict(x, return_std=True)
    assert np.isfinite(mean).all() and np.isfinite(std).all()
    np.testing.assert_allclose(mean, [1.0, 2.0], rtol=1e-3)


def _snapshot(gp):
    return gp.n_samples, gp.X.copy(), gp.Y.copy(), gp.predict(np.zeros(gp.input_dim))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda gp: gp.add([np.nan, 0.0], [0.0, 0.0]), "x must be finite"),
        (lambda gp: gp.add([0.0, 0.0], [np.inf, 0.0]), "y must be finite"),
        (lambda gp: gp.add([0.0, 0.0, 0.0], [0.0, 0.0]), r"x must have shape \(2,\), received shape \(3,\)"),
        (lambda gp: gp.add([0.0, 0.0], [[0.0, 0.0]]), r"y must have shape \(2,\), received shape \(1, 2\)"),
        (lambda gp: gp.add_batch(np.zeros((3, 2)), np.zeros((2, 2))), r"Y must have shape \(3, 2\)"),
        (lambda gp: gp.add_batch(np.zeros((3, 4)), np.zeros((3, 2))), r"X must have shape \(m, 2\)"),
        (lambda gp: gp.add_batch(np.full((1, 2), np.nan), np.zeros((1, 2))), "X must be finite"),
        (lambda gp: gp.predict(np.zeros(3)), r"X must have shape \(2,\), received shape \(3,\)"),
        (lambda gp: gp.predict(np.zeros((4, 1))), r"X must have shape \(m, 2\), received shape \(4, 1\)"),
        (lambda gp: gp.predict([np.nan, 1.0]), "X must be finite"),
        (lambda gp: gp.mean_gradient(np.zeros(5)), r"x must have shape \(2,\)"),
        (lambda gp: gp.fit_hyperparameters(np.zeros((1, 2)), np.zeros((1, 2))), "at least 2 rows"),
        (
            lambda gp: gp.fit_hyperparameters(np.zeros((3, 2)), np.zeros((3, 2)), lengthscale_bounds=(0.0, 1.0)),
            "lengthscale_bounds",
        ),
    ],
)
def test_bad_inputs_raise_and_leave_dataset_unchanged(call, match):
    rng = np.random.default_rng(7)
    gp = make_gp(capacity=5)
    X = rng.normal(size=(7, 2))
    gp.add_batch(X, target(X)[:, :2])
    before = _snapshot(gp)
    with pytest.raises(ValueError, match=match):
        call(gp)
    after = _snapshot(gp)
    assert before[0] == after[0]
    for a, b in zip(before[1:], after[1:], strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "field, value",
    [
        ("capacity", 0),
        ("capacity", 2.5),
        ("capacity", True),
        ("noise_variance", -1.0),
        ("noise_variance", np.nan),
        ("selection", "random"),
        ("decimation", 0),
        ("variance_threshold", -0.1),
        ("refactor_every", 0),
        ("jitter", float("inf")),
        ("jitter", -1e-9),
    ],
)
def test_bad_config_fields_raise(field, value):
    with pytest.raises(ValueError, match=field):
        GPConfig(**{field: value})


def test_zero_noise_and_jitter_rejected():
    with pytest.raises(ValueError, match="noise_variance \\+ jitter"):
        GPConfig(noise_variance=0.0, jitter=0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lengthscales": (1.0, 0.0)}, "lengthscales"),
        ({"lengthscales": (np.nan,)}, "lengthscales"),
        ({"lengthscales": ()}, "lengthscales"),
        ({"lengthscales": (1.0,), "signal_variance": 0.0}, "signal_variance"),
    ],
)
def test_bad_kernel_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SquaredExponentialKernel(**kwargs)


def test_bad_constructor_arguments_raise():
    k = SquaredExponentialKernel((1.0, 1.0))
    with pytest.raises(ValueError, match=r"kernel.lengthscales must have length 3, received 2"):
        OnlineGaussianProcess(3, 1, k)
    with pytest.raises(ValueError, match=r"input_scale must have shape \(2,\), received shape \(3,\)"):
        OnlineGaussianProcess(2, 1, k, input_scale=np.ones(3))
    with pytest.raises(ValueError, match="output_scale must be > 0"):
        OnlineGaussianProcess(2, 2, k, output_scale=np.array([1.0, -1.0]))
    with pytest.raises(ValueError, match="output_dim"):
        OnlineGaussianProcess(2, 0, k)


def test_kernel_helpers():
    k = SquaredExponentialKernel((1.0, 2.0), 3.0)
    A = np.array([[0.0, 0.0], [1.0, 2.0]])
    K = k.evaluate(A, A[:1])
    np.testing.assert_allclose(K[:, 0], [3.0, 3.0 * np.exp(-0.5 * 2.0)])
    assert k.with_lengthscales([4.0, 5.0]).lengthscales == (4.0, 5.0)
    assert k.with_signal_variance(2.0).signal_variance == 2.0
