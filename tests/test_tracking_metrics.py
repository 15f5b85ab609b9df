"""Tracking metrics on synthetic error signals whose moving RMS, recovery time and peak are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fl_drake.analysis import moving_rms, peak_after, recovery_time

DT = 1e-3
C = 1e-4          # pre-change error norm
A = 5e-3          # transient amplitude after the change
TAU = 0.1         # transient time constant [s]
T_CHANGE = 2.0
W = 0.2           # window [s]


def _exponential_record(t_end: float = 4.0, amplitude: float = A, tau: float = TAU):
    """Error norm C before the change, C + A exp(−(t − c)/τ) after; split 0.6 / 0.8 over two joints."""
    t = np.arange(round(t_end / DT) + 1) * DT
    s = np.maximum(t - T_CHANGE, 0.0)
    norm = C + amplitude * np.exp(-s / tau) * (t >= T_CHANGE - 1e-12)
    return t, np.column_stack([0.6 * norm, 0.8 * norm])


def _expected_recovery(factor: float = 2.0, amplitude: float = A, tau: float = TAU) -> float:
    """First k with mean over samples k..k+M of (C + A q^j)² <= (factor C)², q = exp(−dt/τ), M = w/dt.

    Mean = C² + 2 C A x S1/(M+1) + A² x² S2/(M+1) with x = q^k and the geometric sums S1 = Σ q^j, S2 = Σ q^2j.
    """
    q, m1 = math.exp(-DT / tau), round(W / DT) + 1
    s1, s2 = (1 - q**m1) / (1 - q), (1 - q ** (2 * m1)) / (1 - q**2)
    a, b, c = amplitude**2 * s2 / m1, 2 * C * amplitude * s1 / m1, C**2 - (factor * C) ** 2
    x = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    k = math.ceil(math.log(x) / math.log(q))
    assert abs(math.log(x) / math.log(q) - round(math.log(x) / math.log(q))) > 1e-6   # not on a rounding edge
    return k * DT


def test_recovery_time_of_an_exponential_transient():
    t, e = _exponential_record()
    expected = _expected_recovery()
    assert 0.2 < expected < 1.0
    assert recovery_time(t, e, T_CHANGE, W) == pytest.approx(expected, abs=1e-9)
    # A trailing window holds the same samples one window later: it would report the recovery w too late.
    trailing = moving_rms(t, e, W, forward=False)
    first = np.flatnonzero((t >= T_CHANGE) & (trailing <= 2 * C))[0]
    assert t[first] - T_CHANGE == pytest.approx(expected + W, abs=1e-9)


def test_recovery_time_with_given_pre_value_and_factor():
    t, e = _exponential_record()
    assert recovery_time(t, e, T_CHANGE, W, pre_value=2 * C, factor=1.0) == pytest.approx(_expected_recovery(),
                                                                                           abs=1e-9)
    assert recovery_time(t, e, T_CHANGE, W, factor=3.0) == pytest.approx(_expected_recovery(3.0), abs=1e-9)


def test_no_recovery_returns_none():
    t, e = _exponential_record(amplitude=1.0, tau=50.0)                   # still far above 2 C at the end
    assert recovery_time(t, e, T_CHANGE, W) is None
    t, e = _exponential_record(t_end=2.1)                                  # no complete forward window qualifies
    assert recovery_time(t, e, T_CHANGE, W) is None


def test_immediate_recovery_when_nothing_changes():
    t = np.arange(3001) * DT
    e = np.full((t.size, 3), C / math.sqrt(3))
    assert recovery_time(t, e, 1.5, 0.5) == pytest.approx(0.0, abs=1e-12)


def test_moving_rms_forward_and_trailing_on_a_step():
    dt, w = 0.01, 0.1                                                      # 11 samples per window
    t = np.arange(201) * dt
    e = (np.arange(201) >= 100).astype(float)                              # step from 0 to 1 at t = 1 s
    fwd = moving_rms(t, e, w)
    back = moving_rms(t, e, w, forward=False)
    # Sample 95: window 95..105 holds 6 ones; trailing at 105: 95..105 holds the same 6.
    assert fwd[95] == pytest.approx(math.sqrt(6 / 11)) and back[105] == pytest.approx(math.sqrt(6 / 11))
    assert fwd[80] == 0.0 and fwd[100] == 1.0 and back[99] == 0.0 and back[110] == 1.0
    assert np.all(np.isnan(fwd[191:])) and np.all(np.isfinite(fwd[:191]))   # incomplete windows at the end
    assert np.all(np.isnan(back[:10])) and np.all(np.isfinite(back[10:]))   # ... and at the start (trailing)


def test_moving_rms_uses_the_euclidean_norm_over_joints():
    t = np.arange(101) * 0.01
    e = np.column_stack([np.full(101, 3.0), np.full(101, 4.0)])
    np.testing.assert_allclose(moving_rms(t, e, 0.5)[:51], 5.0)


def test_peak_after_ignores_what_came_before():
    t, e = _exponential_record()
    e[500] = (10.0, 0.0)                                                   # a spike at t = 0.5 s, before the change
    assert peak_after(t, e, T_CHANGE) == pytest.approx(C + A)
    assert peak_after(t, e, 0.0) == pytest.approx(10.0)


def test_bad_inputs():
    t, e = _exponential_record()
    with pytest.raises(ValueError, match=r"moving_rms\.window_s"):
        moving_rms(t, e, 0.0)
    with pytest.raises(ValueError, match=r"moving_rms\.times"):
        moving_rms(t[::-1], e, W)
    with pytest.raises(ValueError, match=r"moving_rms\.error"):
        moving_rms(t, e[:-1], W)
    with pytest.raises(ValueError, match=r"moving_rms\.error: .*non-finite"):
        moving_rms(t, np.where(t[:, None] > 1, np.inf, e), W)
    with pytest.raises(ValueError, match=r"moving_rms\.forward"):
        moving_rms(t, e, W, forward="yes")
    with pytest.raises(ValueError, match=r"recovery_time\.change_time_s"):
        recovery_time(t, e, 5.0, W)
    with pytest.raises(ValueError, match=r"recovery_time\.window_s: expected the pre-change window"):
        recovery_time(t, e, 0.1, W)
    with pytest.raises(ValueError, match=r"recovery_time\.factor"):
        recovery_time(t, e, T_CHANGE, W, factor=0.0)
    with pytest.raises(ValueError, match=r"recovery_time\.pre_value"):
        recovery_time(t, e, T_CHANGE, W, pre_value=-1.0)
    with pytest.raises(ValueError, match=r"peak_after\.change_time_s"):
        peak_after(t, e, -1.0)
    with pytest.raises(ValueError, match=r"peak_after\.error"):
        peak_after(t, "error", T_CHANGE)
