"""Global protocol (v3): uptime score on hand-computed records, the drawn reset schedule, bad inputs.

Conventions checked here (from the DFKI sources, see ``fl_drake.analysis.uptime``): the tip must be *strictly* above
``0.9 (l1 + l2)``; sample ``k`` stands for the interval ``(T[k−1], T[k]]`` that ends at it; resets at
``k · 60 / 16 ± U[−1, 1)`` s, positions ``U[−π, π)``, zero velocities, 0.2 s each.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fl_drake.analysis import (
    GLOBAL_RESET_DURATION,
    GLOBAL_RESETS,
    GLOBAL_T_FINAL,
    GlobalResets,
    draw_global_resets,
    uptime_s,
    uptime_score,
)

L1, L2 = 0.2, 0.3                       # DFKI design C.0 / C.1 link lengths [m], threshold line 0.45 m
UP = (math.pi, 0.0, 0.0, 0.0)           # tip at 0.5 m
DOWN = (0.0, 0.0, 0.0, 0.0)             # tip at −0.5 m
Q_LINE = math.acos(-0.9)                # q2 = 0: tip exactly at 0.45 m (up to rounding)


def _states(flags) -> np.ndarray:
    return np.array([UP if f else DOWN for f in flags], dtype=float)


# --- uptime -----------------------------------------------------------------------------------------------------


def test_one_second_up_out_of_four_is_a_quarter():
    t = np.arange(401) * 0.01                                          # 0 … 4 s
    x = _states((t > 1.0 + 1e-9) & (t < 2.0 + 1e-9))                   # samples 1.01 … 2.00: the interval (1, 2]
    assert uptime_s(t, x, L1, L2) == pytest.approx(1.0, abs=1e-12)
    assert uptime_score(t, x, L1, L2) == pytest.approx(0.25, abs=1e-12)


def test_uneven_steps_weight_each_sample_by_the_interval_ending_at_it():
    t = np.array([0.0, 0.5, 0.6, 2.0, 3.0])
    x = _states([False, False, True, True, False])
    assert uptime_s(t, x, L1, L2) == pytest.approx(0.1 + 1.4, abs=1e-12)   # not 1.4 + 1.0 (forward hold)
    assert uptime_score(t, x, L1, L2) == pytest.approx(1.5 / 3.0, abs=1e-12)
    x0 = _states([True, False, False, False, False])                   # sample 0 carries no time
    assert uptime_s(t, x0, L1, L2) == 0.0


def test_a_record_not_starting_at_zero_is_scored_over_its_span():
    t = np.array([10.0, 11.0, 13.0])
    assert uptime_score(t, _states([True, True, False]), L1, L2) == pytest.approx(1.0 / 3.0)


def test_tip_exactly_on_the_line_is_not_above():
    t = np.array([0.0, 1.0, 2.0])
    x = _states([True, True, True])                                    # tip 0.2 + 0.3 = 0.5 m exactly
    assert -L1 * math.cos(math.pi) - L2 * math.cos(math.pi) == 1.0 * (L1 + L2)
    assert uptime_score(t, x, L1, L2, height_fraction=1.0) == 0.0
    assert uptime_score(t, x, L1, L2, height_fraction=0.999) == 1.0


def test_threshold_is_045_m_on_the_dfki_geometry():
    t = np.array([0.0, 1.0, 2.0])
    x = np.zeros((3, 4))
    x[1, 0] = Q_LINE + 1e-6                                            # tip just above 0.45 m
    x[2, 0] = Q_LINE - 1e-6                                            # just below
    assert -L1 * math.cos(x[1, 0]) - L2 * math.cos(x[1, 0]) > 0.45 > -L1 * math.cos(x[2, 0]) - L2 * math.cos(x[2, 0])
    assert uptime_s(t, x, L1, L2) == pytest.approx(1.0)


def test_all_below_and_all_above():
    t = np.array([0.0, 0.3, 1.0, 1.1, 5.0])
    assert uptime_score(t, _states([False] * 5), L1, L2) == 0.0
    assert uptime_score(t, _states([True] * 5), L1, L2) == 1.0
    assert uptime_s(t, _states([True] * 5), L1, L2) == pytest.approx(5.0)


def test_relative_elbow_angle_and_wrapped_angles():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    x = np.array([DOWN, (3 * math.pi, 0, 0, 0), (-math.pi, 2 * math.pi, 0, 0), (0.0, math.pi, 0, 0),
                  (math.pi / 2, math.pi / 2, 0, 0)])                   # up, up, elbow folded (0.1 m), tip 0.3 m
    assert uptime_s(t, x, L1, L2) == pytest.approx(2.0)
    assert uptime_s(t, x[:, :2], L1, L2) == pytest.approx(2.0)          # (N, 2) positions are enough


def test_duration_s_reproduces_the_benchmark_normaliser():
    t = np.arange(30000) * 0.002                                       # the benchmark's record: 0 … 59.998 s
    x = np.tile(UP, (t.size, 1))
    assert uptime_score(t, x, L1, L2) == pytest.approx(1.0)
    assert uptime_score(t, x, L1, L2, duration_s=60.0) == pytest.approx(59.998 / 60.0, abs=1e-12)


# --- reset schedule ---------------------------------------------------------------------------------------------


def test_default_schedule_matches_the_benchmark_description():
    r = draw_global_resets(0)
    assert isinstance(r, GlobalResets)
    assert r.times.shape == (GLOBAL_RESETS,) == (15,) and r.states.shape == (15, 4)
    assert r.reset_duration_s == GLOBAL_RESET_DURATION == 0.2 and r.duration_s == GLOBAL_T_FINAL == 60.0
    nominal = 3.75 * np.arange(1, 16)
    assert np.all(np.abs(r.times - nominal) <= 1.0)
    assert np.all(np.diff(r.times) >= 3.75 - 2.0)                      # sorted, at least 1.75 s apart
    assert r.times[0] > 0.0 and r.times[-1] + 0.2 < 60.0
    assert np.all(r.states[:, 2:] == 0.0)
    assert np.all(np.abs(r.states[:, :2]) <= math.pi)


def test_draws_spread_over_the_documented_ranges():
    draws = [draw_global_resets(seed) for seed in range(200)]
    offsets = np.concatenate([d.times - 3.75 * np.arange(1, 16) for d in draws])
    q = np.concatenate([d.states[:, :2].ravel() for d in draws])
    assert offsets.min() < -0.95 and offsets.max() > 0.95 and abs(offsets.mean()) < 0.05
    assert q.min() < -3.1 and q.max() > 3.1 and abs(q.mean()) < 0.1
    assert abs(np.mean(np.abs(q)) - math.pi / 2) < 0.05              # uniform on [−π, π): E|q| = π/2


def test_same_seed_same_draw_different_seed_different_draw():
    a, b, c = draw_global_resets(7), draw_global_resets(7), draw_global_resets(8)
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.times, c.times) and not np.array_equal(a.states, c.states)


def test_custom_schedule_without_jitter_is_the_nominal_grid():
    r = draw_global_resets(3, resets=3, duration_s=10.0, jitter_s=0.0, reset_duration_s=0.5)
    np.testing.assert_allclose(r.times, [2.5, 5.0, 7.5])
    assert r.reset_duration_s == 0.5 and r.duration_s == 10.0


def test_schedule_arrays_are_read_only():
    r = draw_global_resets(0)
    with pytest.raises(ValueError):
        r.times[0] = 1.0
    with pytest.raises(ValueError):
        r.states[0, 0] = 1.0


def test_reset_index_finds_the_window_containing_a_time():
    r = GlobalResets(times=np.array([1.0, 3.0]), states=np.zeros((2, 4)), reset_duration_s=0.2, duration_s=5.0)
    assert r.reset_index(0.5) is None
    assert r.reset_index(1.0) == 0 and r.reset_index(1.19) == 0
    assert r.reset_index(1.2) is None and r.reset_index(2.9) is None
    assert r.reset_index(3.1) == 1 and r.reset_index(4.9) is None


# --- bad inputs -------------------------------------------------------------------------------------------------

T3 = np.array([0.0, 1.0, 2.0])
X3 = np.zeros((3, 4))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"times": [0.0, 1.0, 1.0]}, r"uptime_score\.times: expected a strictly increasing .* does not increase"),
    ({"times": [0.0]}, r"uptime_score\.times: expected .*N >= 2, received an array of 1 samples"),
    ({"times": np.zeros((3, 1))}, r"uptime_score\.times: expected a finite \(N,\) array .* shape \(3, 1\)"),
    ({"times": ["a", "b", "c"]}, r"uptime_score\.times: expected .*received \['a', 'b', 'c'\]"),
    ({"states": np.zeros((2, 4))}, r"uptime_score\.states: expected a finite \(3, 4\) .*received shape \(2, 4\)"),
    ({"states": np.zeros((3, 1))}, r"uptime_score\.states: expected .*received shape \(3, 1\)"),
    ({"states": np.full((3, 4), np.nan)}, r"uptime_score\.states: expected .*non-finite"),
    ({"l1": 0.0}, r"uptime_score\.l1: expected a finite number > 0 \[m\], received 0\.0"),
    ({"l2": -0.3}, r"uptime_score\.l2: expected a finite number > 0 \[m\], received -0\.3"),
    ({"height_fraction": 0.0}, r"uptime_score\.height_fraction: expected a finite number > 0 and <= 1, received 0"),
    ({"height_fraction": 1.5}, r"uptime_score\.height_fraction: expected .* <= 1, received 1\.5"),
    ({"height_fraction": "0.9"}, r"uptime_score\.height_fraction: expected a finite number .*received '0\.9'"),
    ({"duration_s": 1.5}, r"uptime_score\.duration_s: expected None or a duration >= the record's span 2 s, "
                          r"received 1\.5"),
    ({"duration_s": -1.0}, r"uptime_score\.duration_s: expected a finite number > 0 \[s\], received -1\.0"),
])
def test_uptime_score_rejects_bad_input(kwargs, match):
    args = {"times": T3, "states": X3, "l1": L1, "l2": L2} | kwargs
    with pytest.raises(ValueError, match=match):
        uptime_score(**args)


def test_uptime_s_names_itself_in_errors():
    with pytest.raises(ValueError, match=r"uptime_s\.l1: expected"):
        uptime_s(T3, X3, 0.0, L2)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"seed": -1}, r"draw_global_resets\.seed: expected an int >= 0, received -1"),
    ({"seed": 1.5}, r"draw_global_resets\.seed: expected an int >= 0, received 1\.5"),
    ({"seed": True}, r"draw_global_resets\.seed: expected an int >= 0, received True"),
    ({"resets": 0}, r"draw_global_resets\.resets: expected an int >= 1, received 0"),
    ({"duration_s": 0.0}, r"draw_global_resets\.duration_s: expected a finite number > 0 \[s\], received 0\.0"),
    ({"jitter_s": -0.1}, r"draw_global_resets\.jitter_s: expected a finite number >= 0 \[s\], received -0\.1"),
    ({"jitter_s": 1.8}, r"draw_global_resets\.jitter_s: expected at most .* = 1\.775 s .*received 1\.8"),
    ({"reset_duration_s": 0.0}, r"draw_global_resets\.reset_duration_s: expected a finite number > 0"),
    ({"reset_duration_s": 4.0}, r"draw_global_resets\.reset_duration_s: expected at most .* = 3\.75 s, "
                                r"received 4\.0"),
])
def test_draw_global_resets_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        draw_global_resets(**({"seed": 0} | kwargs))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"times": np.array([1.0, 1.1])}, r"GlobalResets\.times: expected increasing times >= 0 s, 0\.2 s apart"),
    ({"times": np.array([4.9, 5.5])}, r"GlobalResets\.times: expected .*ending by duration_s = 5 s"),
    ({"states": np.zeros((2, 2))}, r"GlobalResets\.states: expected a finite \(2, 4\) .*received shape \(2, 2\)"),
    ({"duration_s": 0.0}, r"GlobalResets\.duration_s: expected a finite number > 0"),
])
def test_global_resets_rejects_bad_input(kwargs, match):
    args = {"times": np.array([1.0, 3.0]), "states": np.zeros((2, 4)), "reset_duration_s": 0.2,
            "duration_s": 5.0} | kwargs
    with pytest.raises(ValueError, match=match):
        GlobalResets(**args)
