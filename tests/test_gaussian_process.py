"""Tests of fl_drake.learning.gaussian_process: online sliding window == batch GP, gradients, policies, state and
file format, validation."""

from __future__ import annotations

import json
import math
import pickle
import re
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fl_drake.choices import Selection
from fl_drake.learning import GPConfig, GPFileError, OnlineGaussianProcess, SquaredExponentialKernel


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


def test_deferred_updates_on_a_larger_window_stay_exact():
    """2000 slides of a 40-sample window, no refactorisation: 500 batched dsyr2k flushes of deferred pairs."""
    rng = np.random.default_rng(21)
    gp = make_gp(d=3, p=3, capacity=40, noise=1e-3, refactor_every=10**9, out_scale=np.array([1.0, 2.0, 0.5]))
    X = rng.uniform(-2, 2, size=(2040, 3))
    gp.add_batch(X, target(X))
    assert_matches_batch(gp, rng.uniform(-2, 2, size=(8, 3)), 1e-9)  # previous rank-2-per-step code: ~7e-13 here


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


def batch_mean(gp, Xq):
    """Posterior mean from the independent batch formula (numpy solve), at the GP's current dataset."""
    k = gp.kernel
    return batch_gp(gp.X, gp.Y, Xq, np.array(k.lengthscales), k.signal_variance, gp.config.noise_variance,
                    gp.config.jitter, gp.input_scale, gp.output_scale)[0]


@pytest.mark.parametrize("p, offset", [(1, 0.0), (3, 0.0), (2, 40.0)])
def test_batched_mean_gradient_matches_finite_differences_of_the_batch_gp(p, offset):
    """(m, d) queries -> (m, p, d); each slice = central differences of the independent batch mean (also far from
    the origin, where a naive G - mean * z would cancel)."""
    rng = np.random.default_rng(11)
    d = 4
    gp = make_gp(d=d, p=p, capacity=25, in_scale=np.array([1.0, 2.0, 0.5, 1.5]), out_scale=np.linspace(0.5, 2, p))
    X = offset + rng.normal(size=(35, d))  # window full and sliding
    gp.add_batch(X, target(X)[:, :p])
    Xq = offset + rng.normal(size=(6, d))
    J = gp.mean_gradient(Xq)
    assert J.shape == (6, p, d)
    h = 1e-5
    for a, x in enumerate(Xq):
        J_fd = np.stack([(batch_mean(gp, x + h * e)[0] - batch_mean(gp, x - h * e)[0]) / (2 * h) for e in np.eye(d)],
                        axis=-1)
        np.testing.assert_allclose(J[a], J_fd, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(gp.mean_gradient(x), J[a], rtol=0, atol=1e-11 * np.abs(J).max())  # (d,) -> (p, d)
    mean, grad = gp.predict_with_gradient(Xq)
    np.testing.assert_allclose(mean, batch_mean(gp, Xq), rtol=0, atol=1e-8)
    np.testing.assert_array_equal(grad, J)
    m1, g1 = gp.predict_with_gradient(Xq[0])
    assert m1.shape == (p,) and g1.shape == (p, d)
    np.testing.assert_allclose(m1, mean[0], atol=1e-12)


def test_gradient_of_an_empty_gp_is_zero():
    gp = make_gp(d=3, p=2)
    assert gp.mean_gradient(np.ones(3)).shape == (2, 3)
    mean, grad = gp.predict_with_gradient(np.ones((4, 3)))
    np.testing.assert_array_equal(mean, np.zeros((4, 2)))
    np.testing.assert_array_equal(grad, np.zeros((4, 2, 3)))


def test_validate_false_gives_bit_identical_updates():
    rng = np.random.default_rng(12)
    checked, fast = make_gp(capacity=9), make_gp(capacity=9)
    X = rng.normal(size=(40, 2))
    Y = target(X)[:, :2]
    for x, y in zip(X, Y, strict=True):
        assert checked.add(x, y) == fast.add(x, y, validate=False)
    Xq = rng.normal(size=(5, 2))
    for a, b in zip(checked.predict(Xq, return_std=True), fast.predict(Xq, return_std=True), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("cfg", [{}, {"decimation": 3}, {"selection": "variance", "variance_threshold": 0.02}])
def test_add_and_predict_is_add_then_predict_and_matches_the_batch_gp(cfg):
    """Filling, then sliding (the one-product kernel rows of the steady state), across refactors and flushes; the
    fast single-query predict(validate=False) too."""
    rng = np.random.default_rng(21)
    fused = make_gp(d=3, p=3, capacity=12, refactor_every=37, out_scale=np.array([1.0, 2.0, 0.5]), **cfg)
    reference = fused.copy()
    X, Xq = rng.normal(size=(120, 3)), rng.normal(size=(120, 3))
    Y = target(X)
    for x, y, q in zip(X, Y, Xq, strict=True):
        mean = fused.add_and_predict(x, y, q)
        reference.add(x, y)
        np.testing.assert_allclose(mean, reference.predict(q), rtol=0, atol=1e-11)
        np.testing.assert_array_equal(reference.predict(q, validate=False), reference.predict(q))
    assert fused.n_samples == reference.n_samples == 12
    np.testing.assert_array_equal(fused.X, reference.X)
    assert_matches_batch(fused, Xq[:5], 1e-7)


def test_add_and_predict_validates_its_arguments():
    gp = make_gp()
    with pytest.raises(ValueError, match=r"^OnlineGaussianProcess\.add_and_predict\.query: expected a finite array"):
        gp.add_and_predict(np.zeros(2), np.zeros(2), [np.nan, 0.0])
    with pytest.raises(ValueError, match=r"^OnlineGaussianProcess\.add_and_predict\.x: "):
        gp.add_and_predict(np.zeros(3), np.zeros(2), np.zeros(2))
    assert gp.n_samples == 0


def test_variance_policy_at_capacity_matches_batch():
    """The variance test uses Kinv @ k with deferred rank-2 updates once the window is full."""
    rng = np.random.default_rng(13)
    gp = make_gp(capacity=6, selection="variance", variance_threshold=0.05, refactor_every=10**9)
    X = rng.uniform(-3, 3, size=(200, 2))
    accepted = 0
    for x in X:
        before = gp.predict(x, return_std=True)[1][0] / gp.output_scale[0]
        took = gp.add(x, target(x)[0, :2])
        assert took == (before > 0.05)  # the std the policy sees is the one predict reports
        accepted += took
    assert accepted > 6  # the window slid
    assert_matches_batch(gp, rng.normal(size=(5, 2)), 1e-8)


def test_public_refactor_keeps_the_posterior():
    rng = np.random.default_rng(14)
    gp = make_gp(capacity=20, refactor_every=10**9)
    X = rng.normal(size=(75, 2))
    gp.add_batch(X, target(X)[:, :2])
    Xq = rng.normal(size=(5, 2))
    before = gp.predict(Xq, return_std=True)
    gp.refactor()
    for a, b in zip(before, gp.predict(Xq, return_std=True), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    assert_matches_batch(gp, Xq, 1e-9)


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


def _fill(gp, rng, m):
    X = rng.normal(size=(m, gp.input_dim))
    gp.add_batch(X, target(X)[:, : gp.output_dim])


def assert_same_state(a, b):
    sa, sb = a.to_state(), b.to_state()
    assert sa["meta"] == sb["meta"]
    assert sa["arrays"].keys() == sb["arrays"].keys()
    for name in sa["arrays"]:
        np.testing.assert_array_equal(sa["arrays"][name], sb["arrays"][name], err_msg=name)


@pytest.mark.parametrize("m", [0, 7, 12, 37, 43])  # empty, filling, just full, sliding with deferred pairs
def test_save_load_round_trip_is_bit_identical(tmp_path, m):
    rng = np.random.default_rng(4)
    gp = make_gp(d=3, p=2, capacity=12, decimation=2, refactor_every=23, in_scale=np.array([1.0, 2.0, 3.0]),
                 out_scale=np.ones(2) * 4)
    _fill(gp, rng, m)
    path = tmp_path / "gp.npz"
    gp.save(path, metadata={"robot": "iiwa7", "inputs": ["q", "qdot", "u"], "period_s": 0.001})
    loaded = OnlineGaussianProcess.load(path)
    assert loaded.kernel == gp.kernel and loaded.config == gp.config
    np.testing.assert_array_equal(loaded.input_scale, gp.input_scale)
    np.testing.assert_array_equal(loaded.X, gp.X)
    assert_same_state(loaded, gp)
    Xq = rng.normal(size=(5, 3))
    for a, b in zip(loaded.predict(Xq, return_std=True), gp.predict(Xq, return_std=True), strict=True):
        np.testing.assert_array_equal(a, b)
    X2 = rng.normal(size=(100, 3))  # 100 offers, decimation 2: 50 further adds, through refactors and flushes
    Y2 = target(X2)[:, :2]
    assert [loaded.add(x, y) for x, y in zip(X2, Y2, strict=True)] == [
        gp.add(x, y) for x, y in zip(X2, Y2, strict=True)
    ]
    assert_same_state(loaded, gp)
    np.testing.assert_array_equal(loaded.predict(Xq, return_std=True)[1], gp.predict(Xq, return_std=True)[1])
    np.testing.assert_array_equal(loaded.mean_gradient(Xq), gp.mean_gradient(Xq))


def test_state_round_trip_copy_and_pickle_are_bit_identical():
    rng = np.random.default_rng(15)
    gp = make_gp(capacity=9, refactor_every=31)
    _fill(gp, rng, 20)
    state = gp.to_state()
    json.dumps(state["meta"])  # JSON-ready
    assert state["meta"]["config"]["selection"] == "fifo" and state["arrays"]["kinv_pairs"].shape[1] > 0
    twin, clone, pickled = OnlineGaussianProcess.from_state(state), gp.copy(), pickle.loads(pickle.dumps(gp))
    for other in (twin, clone, pickled):  # e.g. sent to a worker process
        _fill(other, np.random.default_rng(16), 30)
    _fill(gp, np.random.default_rng(16), 30)
    for other in (twin, clone, pickled):
        assert_same_state(other, gp)
    # the exported inverse is the inverse of the regularised kernel matrix (independent numpy inverse)
    s = gp.to_state()
    pairs = s["arrays"]["kinv_pairs"]
    Kinv = s["arrays"]["kinv_base"] + pairs[:, 1::2] @ pairs[:, 1::2].T - pairs[:, 0::2] @ pairs[:, 0::2].T
    Z = s["arrays"]["X"] / np.array(gp.kernel.lengthscales)
    K = gp.kernel.signal_variance * np.exp(-0.5 * ((Z[:, None] - Z[None]) ** 2).sum(-1))
    A = K + (gp.config.noise_variance + gp.config.jitter) * np.eye(len(Z))
    np.testing.assert_allclose(Kinv, np.linalg.inv(A), rtol=0, atol=1e-8 * np.abs(Kinv).max())


def test_metadata_round_trip_without_building_the_gp(tmp_path):
    gp = make_gp()
    _fill(gp, np.random.default_rng(17), 4)
    meta = {"robot": "iiwa7", "inputs": ["q", "qdot", "u"], "period_s": 0.001, "nested": {"n": 3, "ok": True}}
    path = tmp_path / "learned.gp"  # no suffix is appended
    gp.save(path, metadata=meta)
    assert OnlineGaussianProcess.read_metadata(path) == meta
    assert OnlineGaussianProcess.read_metadata(str(path)) == meta
    gp.save(path)  # overwrite, no metadata
    assert OnlineGaussianProcess.read_metadata(path) == {}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["learned.gp"]  # no temporary file left behind
    with zipfile.ZipFile(path) as archive:  # format name and version inside the file
        header = json.loads(str(np.load(archive.open("format.npy"), allow_pickle=False)))
    assert header["format"] == "fl_drake.OnlineGaussianProcess" and header["version"] == 1


@pytest.mark.parametrize("metadata", [["robot"], {1: "a"}, {"x": object()}, {"x": math.nan}])
def test_bad_metadata_is_refused_and_nothing_is_written(tmp_path, metadata):
    with pytest.raises(ValueError, match=r"^OnlineGaussianProcess\.save\.metadata: expected"):
        make_gp().save(tmp_path / "gp.npz", metadata=metadata)
    assert list(tmp_path.iterdir()) == []


def _rewrite(src, dst, change):
    """Copy the npz archive ``src`` to ``dst`` with ``change(members)`` applied to its dict of arrays."""
    with np.load(src, allow_pickle=False) as data:
        members = {name: data[name] for name in data.files}
    change(members)
    with open(dst, "wb") as f:
        np.savez(f, **members)


def _header(name="fl_drake.OnlineGaussianProcess", version=1):
    return np.array(json.dumps({"format": name, "version": version}))


def _corrupt_member(good, bad, name):
    """Copy ``good`` to ``bad`` with the stored bytes of member ``name`` flipped (CRC no longer matches)."""
    raw = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as archive:
        info = archive.getinfo(name + ".npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    raw[start : start + 8] = bytes(255 - v for v in raw[start : start + 8])
    bad.write_bytes(bytes(raw))


def _patched_meta(**changes):
    return lambda m: m.update(state_meta=np.array(json.dumps({**json.loads(str(m["state_meta"])), **changes})))


# (make the bad file from a good one, expected message, whether read_metadata still succeeds)
BAD_FILES = {
    "missing": (lambda good, bad: None, "no such file", False),
    "truncated_half": (lambda good, bad: bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2]),
                       r"not an \.npz archive \(not a zip file, or truncated\)", False),
    "truncated_last_byte": (lambda good, bad: bad.write_bytes(good.read_bytes()[:-1]), "truncated", False),
    "text_file": (lambda good, bad: bad.write_text("robot: iiwa7\n"), r"not an \.npz archive", False),
    "npy_file": (lambda good, bad: np.save(open(bad, "wb"), np.ones(3)), r"not an \.npz archive", False),
    "folder": (lambda good, bad: bad.mkdir(), "not a regular file", False),
    "other_npz": (lambda good, bad: np.savez(open(bad, "wb"), X=np.ones(3)), "no 'format' member", False),
    "wrong_format": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(format=_header("other.Model"))),
                     r"format 'other\.Model' is not 'fl_drake\.OnlineGaussianProcess'", False),
    "wrong_version": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(format=_header(version=2))),
                      "format version 2 is not supported", False),
    "header_not_json": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(format=np.array("{no"))),
                        "'format' is not valid JSON", False),
    "header_not_text": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(format=np.ones(2))),
                        "'format' is not a JSON text", False),
    "damaged_member": (lambda good, bad: _corrupt_member(good, bad, "kinv_base"), "'kinv_base' is damaged", True),
    "missing_array": (lambda good, bad: _rewrite(good, bad, lambda m: m.pop("alpha")),
                      r"inconsistent GP state .*without \['alpha'\]", True),
    "wrong_shape": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(alpha=m["alpha"][:3])),
                    r"inconsistent GP state .*\['alpha'\]: expected a finite array of shape \(10, 2\)", True),
    "inconsistent_norms": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(X=m["X"] + 1.0)),
                           r"\['sq_norms'\]: expected the squared norms", True),
    "bad_counter": (lambda good, bad: _rewrite(good, bad, _patched_meta(head=99)),
                    r"\['meta'\]\['head'\]: expected an int in \[0, 9\], received 99", True),
    "other_capacity": (lambda good, bad: _rewrite(good, bad, _patched_meta(n_samples=11)),
                       r"\['n_samples'\]: expected an int in \[0, 10\], received 11", True),
    "state_meta_not_object": (lambda good, bad: _rewrite(good, bad, lambda m: m.update(state_meta=np.array("[1]"))),
                              "member 'state_meta' is not a JSON object", True),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_raise_gp_file_error_naming_path_and_problem(tmp_path, case):
    make_bad, match, metadata_readable = BAD_FILES[case]
    good, bad = tmp_path / "good.npz", tmp_path / "bad.npz"
    gp = make_gp(capacity=10)
    _fill(gp, np.random.default_rng(18), 14)
    gp.save(good, metadata={"robot": "pendubot"})
    make_bad(good, bad)
    readers = [OnlineGaussianProcess.load] + ([] if metadata_readable else [OnlineGaussianProcess.read_metadata])
    for read in readers:
        with pytest.raises(GPFileError, match=match) as info:
            read(bad)
        assert isinstance(info.value, ValueError)
        assert str(info.value).startswith(f"{bad}: ")
    if metadata_readable:
        assert OnlineGaussianProcess.read_metadata(bad) == {"robot": "pendubot"}


def test_metadata_that_is_not_a_json_object_is_refused_by_read_metadata_only(tmp_path):
    good, bad = tmp_path / "good.npz", tmp_path / "bad.npz"
    gp = make_gp(capacity=10)
    _fill(gp, np.random.default_rng(18), 14)
    gp.save(good, metadata={"robot": "pendubot"})
    _rewrite(good, bad, lambda m: m.update(metadata=np.array('["pendubot"]')))
    with pytest.raises(GPFileError, match=f"^{re.escape(str(bad))}: member 'metadata' is not a JSON object$"):
        OnlineGaussianProcess.read_metadata(bad)
    np.testing.assert_array_equal(OnlineGaussianProcess.load(bad).predict(gp.X), gp.predict(gp.X))


def test_from_state_names_the_wrong_entry():
    gp = make_gp(capacity=4)
    _fill(gp, np.random.default_rng(19), 6)
    state = gp.to_state()
    with pytest.raises(ValueError, match=r"^OnlineGaussianProcess\.from_state\.state: expected a Mapping"):
        OnlineGaussianProcess.from_state([1, 2])
    bad = {"meta": {**state["meta"], "config": {**state["meta"]["config"], "capacity": 0}}, "arrays": state["arrays"]}
    with pytest.raises(ValueError, match=r"^GPConfig\.capacity: expected an int >= 1, received 0$"):
        OnlineGaussianProcess.from_state(bad)
    arrays = dict(state["arrays"], kinv_base=state["arrays"]["kinv_base"] + np.triu(np.ones((4, 4)), 1))
    with pytest.raises(ValueError, match=r"\['kinv_base'\]: expected a symmetric matrix"):
        OnlineGaussianProcess.from_state({"meta": state["meta"], "arrays": arrays})
    arrays = dict(state["arrays"], kinv_pairs=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"\['kinv_pairs'\]: expected a finite array of shape \(4, 2 r\)"):
        OnlineGaussianProcess.from_state({"meta": state["meta"], "arrays": arrays})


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


def test_singular_kernel_matrix_is_refactored_with_jitter():
    """Exact duplicates with negligible regularisation: the bordering update is refused and the Cholesky
    refactorisation needs extra jitter; the posterior still interpolates the (consistent) target."""
    gp = OnlineGaussianProcess(2, 1, SquaredExponentialKernel((1.0, 1.0)),
                               GPConfig(capacity=4, noise_variance=0.0, jitter=1e-300))
    x = np.array([0.1, 0.2])
    for _ in range(9):  # filling, then sliding; whether a slide is refused depends on the round-off of s ≈ 0
        assert gp.add(x, np.array([3.0]))
        mean, std = gp.predict(x, return_std=True)
        # The jittered refactorisation (jitter from 1e-12 of the mean diagonal, growing tenfold) shifts the
        # interpolant by a relative 2e-4 here; an accepted bordering update keeps it to round-off.
        np.testing.assert_allclose(mean, [3.0], rtol=1e-3)
        assert np.isfinite(std).all() and std[0] < 0.05


def _snapshot(gp):
    return gp.n_samples, gp.X.copy(), gp.Y.copy(), gp.predict(np.zeros(gp.input_dim))


_SHAPE2 = r"expected a finite array of shape \(2,\)"


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda gp: gp.add([np.nan, 0.0], [0.0, 0.0]), rf"^OnlineGaussianProcess\.add\.x: {_SHAPE2}, received non-fin"),
        (lambda gp: gp.add([0.0, 0.0], [np.inf, 0.0]), rf"^OnlineGaussianProcess\.add\.y: {_SHAPE2}, received non-fin"),
        (lambda gp: gp.add([0.0, 0.0, 0.0], [0.0, 0.0]), rf"add\.x: {_SHAPE2}, received an array of shape \(3,\)$"),
        (lambda gp: gp.add([0.0, 0.0], [[0.0, 0.0]]), r"add\.y: .*received an array of shape \(1, 2\)$"),
        (lambda gp: gp.add("ab", [0.0, 0.0]), r"add\.x: .*received 'ab'$"),
        (lambda gp: gp.add_batch(np.zeros((3, 2)), np.zeros((2, 2))), r"add_batch\.Y: .*shape \(3, 2\), received"),
        (lambda gp: gp.add_batch(np.zeros((3, 4)), np.zeros((3, 2))), r"add_batch\.X: .*shape \(m, 2\), received"),
        (lambda gp: gp.add_batch(np.full((1, 2), np.nan), np.zeros((1, 2))), r"add_batch\.X: .*non-finite"),
        (lambda gp: gp.predict(np.zeros(3)), r"predict\.X: .*\(2,\) or \(m, 2\), received an array of shape \(3,\)"),
        (lambda gp: gp.predict(np.zeros((4, 1))), r"predict\.X: .*received an array of shape \(4, 1\)"),
        (lambda gp: gp.predict([np.nan, 1.0]), r"predict\.X: .*non-finite entries at 0"),
        (lambda gp: gp.predict([0.0, 1.0], return_std="yes"), r"predict\.return_std: expected a bool"),
        (lambda gp: gp.mean_gradient(np.zeros(5)), r"mean_gradient\.x: .*received an array of shape \(5,\)"),
        (lambda gp: gp.predict_with_gradient(np.zeros((2, 2, 2))), r"predict_with_gradient\.X: .*\(2, 2, 2\)"),
        (lambda gp: gp.fit_hyperparameters(np.zeros((1, 2)), np.zeros((1, 2))), r"fit_hyperparameters\.X: .*2 rows"),
        (
            lambda gp: gp.fit_hyperparameters(np.zeros((3, 2)), np.zeros((3, 2)), lengthscale_bounds=(0.0, 1.0)),
            r"fit_hyperparameters\.lengthscale_bounds: expected a \(low, high\) pair",
        ),
        (
            lambda gp: gp.fit_hyperparameters(np.zeros((3, 2)), np.zeros((3, 2)), n_restarts="2"),
            r"fit_hyperparameters\.n_restarts: expected an int >= 0, received '2'",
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
    "field, value, message",
    [
        ("capacity", 0, "GPConfig.capacity: expected an int >= 1, received 0"),
        ("capacity", 2.5, "GPConfig.capacity: expected an int >= 1, received 2.5"),
        ("capacity", True, "GPConfig.capacity: expected an int >= 1, received True"),
        ("capacity", "200", "GPConfig.capacity: expected an int >= 1, received '200'"),
        ("noise_variance", -1.0, "GPConfig.noise_variance: expected a finite number >= 0, received -1.0"),
        ("noise_variance", np.nan, "GPConfig.noise_variance: expected a finite number >= 0, received nan"),
        ("noise_variance", "1e-4", "GPConfig.noise_variance: expected a finite number >= 0, received '1e-4'"),
        ("selection", "random", "GPConfig.selection: expected one of ('fifo', 'variance'), received 'random'"),
        ("decimation", 0, "GPConfig.decimation: expected an int >= 1, received 0"),
        ("variance_threshold", -0.1, "GPConfig.variance_threshold: expected a finite number >= 0, received -0.1"),
        ("refactor_every", 0, "GPConfig.refactor_every: expected an int >= 1, received 0"),
        ("jitter", float("inf"), "GPConfig.jitter: expected a finite number >= 0, received inf"),
        ("jitter", -1e-9, "GPConfig.jitter: expected a finite number >= 0, received -1e-09"),
    ],
)
def test_bad_config_fields_raise(field, value, message):
    with pytest.raises(ValueError) as info:
        GPConfig(**{field: value})
    assert str(info.value) == message


def test_zero_noise_and_jitter_rejected():
    with pytest.raises(ValueError, match=r"^GPConfig\.jitter: expected > 0 when noise_variance = 0\.0 .*received 0\.0"):
        GPConfig(noise_variance=0.0, jitter=0.0)


def test_selection_is_stored_as_the_enum_member():
    config = GPConfig(selection="variance")
    assert config.selection is Selection.VARIANCE
    assert GPConfig().selection is Selection.FIFO
    assert GPConfig(selection=Selection.VARIANCE) == config


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lengthscales": (1.0, 0.0)}, r"^SquaredExponentialKernel\.lengthscales: expected a sequence of finite num"),
        ({"lengthscales": (np.nan,)}, r"^SquaredExponentialKernel\.lengthscales: expected"),
        ({"lengthscales": ()}, r"^SquaredExponentialKernel\.lengthscales: expected"),
        ({"lengthscales": "1.0"}, r"^SquaredExponentialKernel\.lengthscales: expected .*, received '1\.0'$"),
        ({"lengthscales": (1.0,), "signal_variance": 0.0}, r"^SquaredExponentialKernel\.signal_variance: expected a "
                                                           r"finite number > 0, received 0\.0$"),
        ({"lengthscales": (1.0,), "signal_variance": "1"}, r"^SquaredExponentialKernel\.signal_variance: .*'1'$"),
    ],
)
def test_bad_kernel_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SquaredExponentialKernel(**kwargs)


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((0, 1), {}, r"^OnlineGaussianProcess\.input_dim: expected an int >= 1, received 0$"),
        (("2", 1), {}, r"^OnlineGaussianProcess\.input_dim: expected an int >= 1, received '2'$"),
        ((2, 0), {}, r"^OnlineGaussianProcess\.output_dim: expected an int >= 1, received 0$"),
        ((3, 1), {}, r"^OnlineGaussianProcess\.kernel: expected a SquaredExponentialKernel with 3 lengthscales"),
        ((2, 1), {"config": {"capacity": 3}}, r"^OnlineGaussianProcess\.config: expected a GPConfig, received"),
        ((2, 1), {"input_scale": np.ones(3)}, r"^OnlineGaussianProcess\.input_scale: .*shape \(2,\), received an "
                                              r"array of shape \(3,\)$"),
        ((2, 2), {"output_scale": [1.0, -1.0]}, r"^OnlineGaussianProcess\.output_scale: .* entries > 0, received"),
    ],
)
def test_bad_constructor_arguments_raise(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        OnlineGaussianProcess(*args, SquaredExponentialKernel((1.0, 1.0)), **kwargs)
    with pytest.raises(ValueError, match=r"^OnlineGaussianProcess\.kernel: expected a SquaredExponentialKernel"):
        OnlineGaussianProcess(2, 1, (1.0, 1.0))


def test_kernel_helpers():
    k = SquaredExponentialKernel((1.0, 2.0), 3.0)
    A = np.array([[0.0, 0.0], [1.0, 2.0]])
    K = k.evaluate(A, A[:1])
    np.testing.assert_allclose(K[:, 0], [3.0, 3.0 * np.exp(-0.5 * 2.0)])
    assert k.with_lengthscales([4.0, 5.0]).lengthscales == (4.0, 5.0)
    assert k.with_signal_variance(2.0).signal_variance == 2.0
