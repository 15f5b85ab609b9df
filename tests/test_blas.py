"""fl_drake._blas: one BLAS thread inside a region, the caller's count restored outside, nesting, same GP numbers."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from fl_drake import _blas
from fl_drake._blas import limit_for, single_threaded_blas
from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel, _gp_fit
from fl_drake.learning._sliding_inverse import SlidingWindowInverse


def _blas_threads() -> list[int]:
    """Thread count of every loaded BLAS library (numpy's and scipy's OpenBLAS in the PyPI wheels)."""
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


@pytest.fixture
def two_threads():
    """The caller allows 2 BLAS threads (as without OPENBLAS_NUM_THREADS on a 2-core machine), restored afterwards."""
    with threadpool_limits(limits=2, user_api="blas"):
        if set(_blas_threads()) != {2}:
            pytest.skip(f"this BLAS does not accept 2 threads: {_blas_threads()}")
        yield


def test_blas_libraries_are_found():
    assert _blas_threads(), "no BLAS library seen by threadpoolctl"
    assert _blas._blas_controller().lib_controllers


def test_region_limits_to_one_and_restores(two_threads):
    with single_threaded_blas():
        assert set(_blas_threads()) == {1}
    assert set(_blas_threads()) == {2}


def test_region_restores_after_an_exception(two_threads):
    with pytest.raises(RuntimeError, match="inside"), single_threaded_blas():
        assert set(_blas_threads()) == {1}
        raise RuntimeError("inside")
    assert set(_blas_threads()) == {2}


def test_regions_nest_and_only_the_outermost_restores(two_threads):
    region = single_threaded_blas()
    with region:
        with region, single_threaded_blas():
            assert set(_blas_threads()) == {1}
        assert set(_blas_threads()) == {1}, "an inner region must not restore the caller's count"
        assert _blas._STATE.depth == 1
    assert _blas._STATE.depth == 0
    assert set(_blas_threads()) == {2}


def test_region_changes_nothing_when_blas_already_runs_one_thread():
    with threadpool_limits(limits=1, user_api="blas"):
        with single_threaded_blas():
            assert set(_blas_threads()) == {1}
            assert _blas._STATE.limiter is None
        assert set(_blas_threads()) == {1}


def test_limit_for_decorates_functions_and_keeps_their_metadata(two_threads):
    @limit_for
    def inner(a: int, *, b: int = 2) -> tuple[set[int], int]:
        """Doc of inner."""
        return set(_blas_threads()), a + b

    @single_threaded_blas()
    def outer() -> tuple[set[int], set[int]]:
        return inner(1)[0], set(_blas_threads())

    assert inner.__name__ == "inner" and inner.__doc__ == "Doc of inner."
    assert inner(1, b=3) == ({1}, 4)
    assert outer() == ({1}, {1})
    assert set(_blas_threads()) == {2}


def _gp(rng: np.random.Generator, n: int = 300, d: int = 21, p: int = 7) -> tuple[OnlineGaussianProcess, np.ndarray]:
    gp = OnlineGaussianProcess(d, p, SquaredExponentialKernel((3.0,) * d), GPConfig(capacity=n, noise_variance=1e-4))
    X = rng.normal(size=(n + 50, d))
    return gp, X


def _gp_numbers() -> list[np.ndarray]:
    """Everything a learned loop asks of the GP, from a fixed seed: batch, slide, predictions, refit, likelihood."""
    rng = np.random.default_rng(7)
    gp, X = _gp(rng)
    Y = np.sin(X[:, :7]) + 0.1 * X[:, 7:14]
    n = gp.config.capacity
    gp.add_batch(X[:n], Y[:n])
    out = [gp.add_and_predict(X[i], Y[i], X[i - 1], validate=False) for i in range(n, n + 40)]
    out += list(gp.predict(X[:20], return_std=True))
    out.append(gp.mean_gradient(X[:5]))
    gp.refactor()
    out.append(gp.predict(X[3]))
    out.append(np.array([gp.log_marginal_likelihood()]))
    small, Xs = _gp(rng, n=40, d=3, p=1)
    small.fit_hyperparameters(Xs, np.sin(Xs[:, :1]), maxiter=20)
    out.append(np.array([*small.kernel.lengthscales, small.kernel.signal_variance, small.config.noise_variance]))
    return out


def test_gp_numbers_inside_a_region_with_two_threads_allowed_equal_the_one_thread_numbers(two_threads):
    with threadpool_limits(limits=1, user_api="blas"):
        reference = _gp_numbers()
    with single_threaded_blas():
        inside = _gp_numbers()
    assert len(inside) == len(reference)
    for a, b in zip(inside, reference, strict=True):
        np.testing.assert_array_equal(a, b)  # bit-identical, not merely close


def test_heavy_gp_methods_run_with_one_blas_thread_on_their_own(two_threads, monkeypatch):
    seen: dict[str, list[int]] = {}

    def spy(name, fn):
        def wrapper(*args, **kwargs):
            seen[name] = _blas_threads()
            return fn(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(SlidingWindowInverse, "refactor", spy("refactor", SlidingWindowInverse.refactor))
    monkeypatch.setattr(SlidingWindowInverse, "insert", spy("add_batch", SlidingWindowInverse.insert))
    monkeypatch.setattr(_gp_fit, "neg_log_marginal_likelihood",
                        spy("log_marginal_likelihood", _gp_fit.neg_log_marginal_likelihood))
    monkeypatch.setattr(_gp_fit, "maximise_log_marginal_likelihood",
                        spy("fit_hyperparameters", _gp_fit.maximise_log_marginal_likelihood))
    rng = np.random.default_rng(0)
    gp, X = _gp(rng, n=30, d=3, p=1)
    Y = np.sin(X[:, :1])
    gp.add_batch(X[:30], Y[:30])
    gp.refactor()
    gp.log_marginal_likelihood()
    gp.fit_hyperparameters(X, Y, maxiter=2)
    assert seen.keys() == {"refactor", "add_batch", "log_marginal_likelihood", "fit_hyperparameters"}
    assert all(set(counts) == {1} for counts in seen.values()), seen
    assert set(_blas_threads()) == {2}
