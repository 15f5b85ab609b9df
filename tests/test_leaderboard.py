"""Leaderboard criteria and scores on records whose values are known in closed form, published scores, bad inputs.

Conventions checked here (from the DFKI sources, see ``fl_drake.analysis.leaderboard``): the scored record has
5000 samples ``t = 0 … 9.998`` s and the sums run over its 4999 intervals, so a full record integrates over
``(5000 − 1) · 0.002 = 9.998`` s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fl_drake.analysis import (
    LeaderboardScores,
    benchmark_final_state_success,
    leaderboard_score,
    leaderboard_scores,
    resample_record,
)
from fl_drake.choices import ScoreVersion

L1, L2 = 0.2, 0.3                       # DFKI design C.0 / C.1 link lengths [m]
DT_REC = 0.001                          # record step of the synthetic runs [s]
SPAN = 4999 * 0.002                     # time covered by the benchmark sums [s]


def _times(t_end: float = 10.0, dt: float = DT_REC) -> np.ndarray:
    return np.arange(round(t_end / dt) + 1) * dt


def _record(q1, q2=None, v1=None, v2=None, tau=0.0, t_end=10.0):
    t = _times(t_end)
    x = np.zeros((t.size, 4))
    for i, f in enumerate((q1, q2, v1, v2)):
        if f is not None:
            x[:, i] = f(t)
    u = np.broadcast_to(np.asarray(tau(t) if callable(tau) else tau, dtype=float), t.shape).copy()
    return t, x, u


def _ramp_up(t):                        # q1 from 0 to π over [0, 3] s, then upright
    return math.pi * np.minimum(t / 3.0, 1.0)


# Tip above 0.9 (l1 + l2) with q2 = 0  <=>  cos q1 < −0.9  <=>  q1 > arccos(−0.9); on the ramp t > 3 arccos(−0.9)/π.
T_UP = 3.0 * math.acos(-0.9) / math.pi
T_UP_GRID = math.ceil(T_UP / 0.002) * 0.002


# --- resampling -------------------------------------------------------------------------------------------------


def test_resample_full_record_has_dfki_layout():
    t, x, u = _record(lambda s: np.sin(s), v1=lambda s: np.cos(3 * s), tau=lambda s: np.round(s / DT_REC))
    T, X, U = resample_record(t, x, u)
    assert T.shape == (5000,) and X.shape == (5000, 4) and U.shape == (5000,)
    assert T[0] == 0.0 and T[-1] == pytest.approx(9.998, abs=1e-12)
    np.testing.assert_allclose(np.diff(T), 0.002, atol=1e-12)
    np.testing.assert_allclose(X[:, 0], np.sin(T), atol=1e-12)          # grid points are record samples
    np.testing.assert_allclose(X[:, 2], np.cos(3 * T), atol=1e-12)
    np.testing.assert_array_equal(U, 2.0 * np.arange(5000))              # torque[j] = j, held: j = 2k


def test_resample_interpolates_states_and_holds_torque_between_samples():
    t = np.arange(0, 3334) * 0.003                                      # 3-ms record, coarser than the grid
    x = np.column_stack([2.0 * t - 1.0, -t, 0.5 * t, np.full_like(t, 0.7)])
    u = np.arange(t.size, dtype=float)
    T, X, U = resample_record(t, x, u)
    assert T[-1] == pytest.approx(9.998)
    np.testing.assert_allclose(X, np.column_stack([2 * T - 1, -T, 0.5 * T, np.full_like(T, 0.7)]), atol=1e-12)
    np.testing.assert_array_equal(U, np.floor(np.arange(T.size) * 2 / 3 + 1e-9))   # last 3-ms sample <= T[k]


def test_resample_truncates_where_the_record_ends_and_ignores_what_follows_t_final():
    t, x, u = _record(lambda s: s, t_end=9.0)
    T, _, _ = resample_record(t, x, u)
    assert T.size == 4501 and T[-1] == pytest.approx(9.0)
    t, x, u = _record(lambda s: s, t_end=12.0)
    T, X, _ = resample_record(t, x, u)
    assert T.size == 5000 and X[-1, 0] == pytest.approx(9.998)


# --- criteria in closed form ------------------------------------------------------------------------------------


@pytest.mark.parametrize("tau0", [1.5, -0.8])
def test_constant_torque_criteria(tau0):
    s = leaderboard_scores(*_record(lambda t: 0.0 * t, tau=tau0), L1, L2)
    assert s.max_tau == pytest.approx(abs(tau0))
    assert s.integ_tau == pytest.approx(abs(tau0) * SPAN)
    assert s.tau_cost == pytest.approx(tau0**2 * SPAN)
    assert s.tau_smoothness == pytest.approx(0.0, abs=1e-12)
    assert s.energy == 0.0 and s.velocity_cost == 0.0
    assert not s.success and s.score == 0.0                               # hanging: never up
    assert s.swingup_time == pytest.approx(9.998)                         # benchmark reports T[-1] then


def test_ramp_energy_is_torque_times_total_angle():
    tau0 = -2.0
    s = leaderboard_scores(*_record(lambda t: 0.4 * t - 1.0, tau=tau0), L1, L2)
    assert s.energy == pytest.approx(abs(tau0) * 0.4 * SPAN)              # |τ0| · |q1(9.998) − q1(0)|


def test_constant_velocities_cost():
    s = leaderboard_scores(*_record(lambda t: 0.0 * t, v1=lambda t: 0.0 * t + 1.5, v2=lambda t: 0.0 * t - 2.0),
                           L1, L2)
    assert s.velocity_cost == pytest.approx((1.5**2 + 2.0**2) * SPAN)


def test_torque_smoothness_is_std_of_the_changes():
    # A torque alternating +a, −a every grid step: changes ±2a alternating, population std 2a (mean ~0).
    a = 0.3
    s = leaderboard_scores(*_record(lambda t: 0.0 * t, tau=lambda t: a * (-1.0) ** np.floor(t / 0.002 + 1e-6)),
                           L1, L2)
    n = 4999                                                                # changes: +−... starting with −2a
    changes = -2 * a * (-1.0) ** np.arange(n)
    assert s.tau_smoothness == pytest.approx(math.sqrt(np.mean(changes**2) - np.mean(changes) ** 2), rel=1e-9)
    assert s.tau_smoothness == pytest.approx(2 * a, rel=1e-6)


def test_swingup_time_when_rising_and_staying():
    s = leaderboard_scores(*_record(_ramp_up), L1, L2)
    assert s.swingup_time == pytest.approx(T_UP_GRID, abs=1e-9)
    assert s.success and s.n_samples == 5000 and s.t_end == pytest.approx(9.998)


def test_swingup_uses_relative_elbow_angle():
    # q1 = π − 0.3, q2 = 0.3 (link 2 vertical): y = l1 cos 0.3 + l2 = 0.491 > 0.45, up from t = 2 s.
    # (With q2 read as absolute the tip would be at l1 cos 0.3 − l2 cos 0.3 < 0.)
    q1 = lambda t: np.where(t < 2.0, 0.0, math.pi - 0.3)                   # noqa: E731
    q2 = lambda t: np.where(t < 2.0, 0.0, 0.3)                             # noqa: E731
    s = leaderboard_scores(*_record(q1, q2), L1, L2)
    assert s.success and s.swingup_time == pytest.approx(2.0, abs=1e-9)
    folded = leaderboard_scores(*_record(lambda t: 0 * t + math.pi, lambda t: 0 * t + math.pi), L1, L2)
    assert not folded.success                                               # y = l1 − l2 < 0


def test_a_run_that_falls_again_is_no_success():
    down = lambda t: _ramp_up(t) * (t < 8.0)                               # noqa: E731
    s = leaderboard_scores(*_record(down, tau=1.0), L1, L2)
    assert not s.success and s.score == 0.0
    assert s.swingup_time == pytest.approx(9.998)
    assert leaderboard_scores(*_record(down, tau=1.0), L1, L2, version="v1").score == 0.0


def test_a_record_shorter_than_99_percent_has_infinite_swingup_time():
    s = leaderboard_scores(*_record(_ramp_up, tau=1.0, t_end=9.8), L1, L2)
    assert s.swingup_time == math.inf and not s.success and s.score == 0.0
    assert s.n_samples == 4901
    assert leaderboard_scores(*_record(_ramp_up, tau=1.0, t_end=9.8), L1, L2, version="v1").score == 0.0
    ok = leaderboard_scores(*_record(_ramp_up, tau=1.0, t_end=9.92), L1, L2)   # >= 9.9 s still counts
    assert ok.success and ok.swingup_time == pytest.approx(T_UP_GRID, abs=1e-9)


# --- scores -----------------------------------------------------------------------------------------------------


def test_scores_by_hand_from_the_published_weights():
    tau0 = 1.2
    s = leaderboard_scores(*_record(_ramp_up, v1=lambda t: np.where(t < 3.0, math.pi / 3.0, 0.0), tau=tau0),
                           L1, L2, version=ScoreVersion.V1)
    t_su, e, itau, tcost, vcost = T_UP_GRID, tau0 * math.pi, tau0 * SPAN, tau0**2 * SPAN, 3.0 * (math.pi / 3) ** 2
    assert (s.swingup_time, s.energy, s.velocity_cost) == pytest.approx((t_su, e, vcost), rel=1e-9)
    # v1 weights / normalisers: time 0.2/10, max_tau 0.1/6, energy 0.1/100, integ 0.1/60, tau_cost 0.1/360,
    # smoothness 0.2/12, velocity 0.2/1000.
    v1 = 1 - (0.2 * t_su / 10 + 0.1 * tau0 / 6 + 0.1 * e / 100 + 0.1 * itau / 60 + 0.1 * tcost / 360
              + 0.2 * 0.0 / 12 + 0.2 * vcost / 1000)
    assert s.score == pytest.approx(v1, rel=1e-9)
    # v2: five criteria with weight 1 — time /20, energy /60, tau_cost /20, smoothness /0.1, velocity /400.
    v2 = 1 - (math.tanh(math.pi * t_su / 20) + math.tanh(math.pi * e / 60) + math.tanh(math.pi * tcost / 20)
              + math.tanh(math.pi * 0.0 / 0.1) + math.tanh(math.pi * vcost / 400)) / 5
    s2 = leaderboard_scores(*_record(_ramp_up, v1=lambda t: np.where(t < 3.0, math.pi / 3.0, 0.0), tau=tau0),
                            L1, L2)
    assert s2.version is ScoreVersion.V2 and s2.score == pytest.approx(v2, rel=1e-9)


def test_published_tvlqr_scores():
    # real_ai_gym_leaderboard data/pendubot/simulation/ilqr_tvlqr_lqr/scores.csv (v1) and
    # data/pendubot/simulation_v2/ilqr_tvlqr_lqr/scores.csv (v2), criteria and RealAI score as published.
    v1 = leaderboard_score(swingup_time=4.19799999999976, max_tau=2.816722638804815, energy=9.06135935960232,
                           integ_tau=2.5738424573504757, tau_cost=2.002500534863623,
                           tau_smoothness=0.030757738369551386, velocity_cost=137.307955114075, success=True,
                           version="v1")
    assert v1 == pytest.approx(0.8272130557538573, abs=1e-12)
    v2 = leaderboard_score(swingup_time=4.129999999999767, max_tau=6.0, energy=9.531744032050831, integ_tau=3.0,
                           tau_cost=1.2566299624568558, tau_smoothness=0.006820170383116629,
                           velocity_cost=211.1212410729301, success=True, version="v2")
    assert v2 == pytest.approx(0.5263820174708814, abs=1e-12)             # max_tau, integ_tau: weight 0 in v2


def test_scores_dataclass_is_frozen_and_serialises():
    s = leaderboard_scores(*_record(_ramp_up, tau=0.5), L1, L2)
    assert isinstance(s, LeaderboardScores)
    with pytest.raises(AttributeError):
        s.score = 1.0                                                       # type: ignore[misc]
    d = s.as_dict()
    assert d["version"] == "v2" and d["success"] is True and d["swingup_time"] == s.swingup_time


# --- robustness success -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(("state", "ok"), [
    ((math.pi, 0, 0, 0), True),
    ((math.pi + 6 * math.pi, 0, 0, 0), True),           # q1 mod 2π
    ((-math.pi, 0, 0, 0), True),                        # −π mod 2π = π
    ((math.pi - 0.34, 2 * math.pi + 0.34, 0.99, -0.99), True),
    ((math.pi + 0.36, 0, 0, 0), False),
    ((math.pi, -0.36, 0, 0), False),
    ((math.pi, 0, 1.0, 0), False),                      # strict inequality
    ((0.0, 0, 0, 0), False),                            # hanging
])
def test_final_state_success_v2(state, ok):
    assert benchmark_final_state_success(state) is ok


def test_final_state_success_v1_tolerance():
    from fl_drake.analysis import ROBUSTNESS_TOLERANCE_V1

    assert ROBUSTNESS_TOLERANCE_V1 == (0.1, 0.1, 0.5, 0.5)
    assert benchmark_final_state_success((math.pi + 0.05, 0.05, 0.4, -0.4), tolerance=ROBUSTNESS_TOLERANCE_V1)
    assert not benchmark_final_state_success((math.pi + 0.2, 0, 0, 0), tolerance=ROBUSTNESS_TOLERANCE_V1)


# --- bad inputs -------------------------------------------------------------------------------------------------


def test_bad_inputs():
    t, x, u = _record(_ramp_up)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.times"):
        leaderboard_scores(t[::-1], x, u, L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.times: expected a record starting at t = 0"):
        leaderboard_scores(t + 0.5, x, u, L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.states"):
        leaderboard_scores(t, x[:, :3], u, L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.states"):
        leaderboard_scores(t, x[:-1], u, L1, L2)
    bad = x.copy()
    bad[10, 2] = np.nan
    with pytest.raises(ValueError, match=r"leaderboard_scores\.states: .*non-finite"):
        leaderboard_scores(t, bad, u, L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.torques"):
        leaderboard_scores(t, x, np.column_stack([u, u]), L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.torques"):
        leaderboard_scores(t, x, "1.0", L1, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.l1"):
        leaderboard_scores(t, x, u, 0.0, L2)
    with pytest.raises(ValueError, match=r"leaderboard_scores\.l2"):
        leaderboard_scores(t, x, u, L1, "0.3")
    with pytest.raises(ValueError, match=r"leaderboard_scores\.version"):
        leaderboard_scores(t, x, u, L1, L2, version="v3")
    with pytest.raises(ValueError, match=r"resample_record\.dt"):
        resample_record(t, x, u, dt=0.0)
    with pytest.raises(ValueError, match=r"resample_record\.t_final: expected a positive multiple"):
        resample_record(t, x, u, dt=0.003, t_final=10.0)
    with pytest.raises(ValueError, match=r"leaderboard_score\.energy"):
        leaderboard_score(swingup_time=1.0, max_tau=1.0, energy=-1.0, integ_tau=1.0, tau_cost=1.0,
                          tau_smoothness=0.0, velocity_cost=1.0, success=True)
    with pytest.raises(ValueError, match=r"leaderboard_score\.swingup_time"):
        leaderboard_score(swingup_time=math.inf, max_tau=1.0, energy=1.0, integ_tau=1.0, tau_cost=1.0,
                          tau_smoothness=0.0, velocity_cost=1.0, success=True)
    with pytest.raises(ValueError, match=r"benchmark_final_state_success\.final_state"):
        benchmark_final_state_success((math.pi, 0, 0))
    with pytest.raises(ValueError, match=r"benchmark_final_state_success\.final_state"):
        benchmark_final_state_success((math.pi, 0, np.nan, 0))
    with pytest.raises(ValueError, match=r"benchmark_final_state_success\.tolerance"):
        benchmark_final_state_success((math.pi, 0, 0, 0), tolerance=(0.35, 0.35, 1.0, 0.0))
