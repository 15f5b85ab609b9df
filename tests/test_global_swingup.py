"""The global protocol ("v3") harness: its RK4 plant against independent formulas, the reset PID and its windows, the
uptime bookkeeping on hand-computed runs, refusals, and a short closed-loop run of the committed policy.

The double pendulum is written here from its Lagrangian (COM distances lc, COM inertias I, q2 relative), not from
fl_drake's model: ``T = ½ m1 (lc1 q̇1)² + ½ I1 q̇1² + ½ m2 |v_c2|² + ½ I2 (q̇1 + q̇2)²``,
``V = −m1 g lc1 cos q1 − m2 g (l1 cos q1 + lc2 cos(q1 + q2))``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fl_drake.analysis.uptime import GlobalResets
from fl_drake.experiments import SwingUpPolicy, run_global_swingup, simulate_global_protocol
from fl_drake.models import PendubotParameters

POLICY = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"  # DFKI C.0's robustness policy, v1 (1 ms)
C0 = PendubotParameters.dfki_c0()  # no damping (the simulation board's)


class Recording:
    """A DFKI-style controller returning a fixed torque (or a scripted one) and recording its calls."""

    def __init__(self, torque=(0.0, 0.0), script=None):
        self.torque, self.script, self.times, self.inits = torque, script, [], 0

    def init_(self):
        self.inits += 1

    def get_control_output_(self, x, t):
        self.times.append(t)
        return self.script(len(self.times)) if self.script else np.array(self.torque)


def no_resets(duration_s: float) -> GlobalResets:
    return GlobalResets(times=np.empty(0), states=np.empty((0, 4)), duration_s=duration_s)


def energy(states: np.ndarray, p: PendubotParameters) -> np.ndarray:
    q1, q2, w1, w2 = states.T
    vx = p.l1 * np.cos(q1) * w1 + p.lc2 * np.cos(q1 + q2) * (w1 + w2)
    vy = p.l1 * np.sin(q1) * w1 + p.lc2 * np.sin(q1 + q2) * (w1 + w2)
    kinetic = 0.5 * (p.m1 * p.lc1**2 + p.I1) * w1**2 + 0.5 * p.m2 * (vx**2 + vy**2) + 0.5 * p.I2 * (w1 + w2) ** 2
    return kinetic - p.m1 * p.gravity * p.lc1 * np.cos(q1) - p.m2 * p.gravity * (p.l1 * np.cos(q1)
                                                                                 + p.lc2 * np.cos(q1 + q2))


def derivative(x: np.ndarray, tau: np.ndarray, p: PendubotParameters) -> np.ndarray:
    """ẋ from the Lagrangian above: M q̈ + C q̇ + g + b q̇ = τ."""
    q1, q2, w1, w2 = x
    h = p.m2 * p.l1 * p.lc2
    j2 = p.I2 + p.m2 * p.lc2**2
    m = np.array([[p.I1 + p.m1 * p.lc1**2 + j2 + p.m2 * p.l1**2 + 2 * h * np.cos(q2), j2 + h * np.cos(q2)],
                  [j2 + h * np.cos(q2), j2]])
    coriolis = h * np.sin(q2) * np.array([-(2 * w1 * w2 + w2**2), w1**2])
    gravity = gravity_torque(x, p)
    qdd = np.linalg.solve(m, tau - coriolis - gravity - np.array([p.b1 * w1, p.b2 * w2]))
    return np.array([w1, w2, *qdd])


def gravity_torque(x: np.ndarray, p: PendubotParameters) -> np.ndarray:
    s1, s12 = np.sin(x[0]), np.sin(x[0] + x[1])
    return p.gravity * np.array([(p.m1 * p.lc1 + p.m2 * p.l1) * s1 + p.m2 * p.lc2 * s12, p.m2 * p.lc2 * s12])


def pid_torques(states: np.ndarray, target: np.ndarray, dt: float, p: PendubotParameters) -> np.ndarray:
    """The benchmark's point PID (Kp 10, Ki 0.1, Kd 1, D from the third step) + gravity, over one window."""
    errors = target[None, :2] - states[:, :2]                   # not wrapped: DFKI's modulo_angles=False
    out = []
    for k, e in enumerate(errors):
        d = (e - errors[k - 1]) / dt if k >= 2 else 0.0
        pid = np.clip(10.0 * e + 0.1 * errors[:k + 1].sum(axis=0) * dt + 1.0 * d, -p.torque_limit, p.torque_limit)
        out.append(np.clip(pid + gravity_torque(states[k], p), -p.torque_limit, p.torque_limit))
    return np.array(out)


def test_the_frictionless_plant_conserves_the_energy_of_the_formula_written_here():
    result = simulate_global_protocol(Recording(), C0, no_resets(2.0), dt=0.002, x0=(2.0, -1.0, 0.0, 0.0))
    e = energy(result.states, C0)
    kinetic = e - energy(np.c_[result.states[:, :2], np.zeros((len(e), 2))], C0)
    assert kinetic.max() > 4.0  # a real motion (4.06 J at its fastest), not a rest
    # relative to the largest kinetic energy (the total's zero is arbitrary): measured 4.6e-8 at 2 ms
    assert np.abs(e - e[0]).max() < 1e-6 * kinetic.max()


@pytest.mark.parametrize(("joint", "command", "applied"), [
    (0, (0.7, 5.0), (0.7, 0.0)),   # the passive entry is zeroed
    (1, (5.0, -0.7), (0.0, -0.7)),  # the acrobot: the elbow carries it
    (0, (50.0, 0.0), (3.5, 0.0)),  # clipped at the true torque limit
])
def test_one_step_is_the_ode_of_the_formula_with_the_torque_held(joint, command, applied):
    p = PendubotParameters()  # damped (5e-3 N·m·s/rad): checks the sign of the damping too
    x0 = np.array([0.4, -0.9, 1.5, -2.0])
    result = simulate_global_protocol(Recording(command), p, no_resets(0.002), dt=0.002, actuated_joint=joint, x0=x0)
    exact = solve_ivp(lambda t, x: derivative(x, np.array(applied), p), (0.0, 0.002), x0, method="DOP853",
                      rtol=1e-13, atol=1e-13).y[:, -1]
    assert result.times.tolist() == [0.0, 0.002]
    np.testing.assert_array_equal(result.torques, [applied, (0.0, 0.0)])  # the last row is 0
    np.testing.assert_allclose(result.states[1], exact, rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def reset_run():
    targets = np.array([[1.0, -0.8, 0.0, 0.0], [-2.0, 2.5, 0.0, 0.0]])
    controller = Recording()
    resets = GlobalResets(times=np.array([1.0, 3.5]), states=targets, duration_s=6.0)
    return controller, resets, simulate_global_protocol(controller, C0, resets, dt=0.002)


def test_inside_reset_windows_the_pid_drives_both_joints_and_the_controller_is_not_called(reset_run):
    controller, resets, result = reset_run
    grid = result.times[:-1]
    inside = ((grid >= 1.0 - 1e-12) & (grid < 1.2 - 1e-9)) | ((grid >= 3.5 - 1e-12) & (grid < 3.7 - 1e-9))
    assert controller.inits == 1 and inside.sum() == 200
    np.testing.assert_allclose(controller.times, grid[~inside], atol=1e-12)
    np.testing.assert_array_equal(result.controlled[:-1], ~inside)
    assert result.call_times_s.shape == (len(controller.times),)
    np.testing.assert_allclose(result.reset_windows_s, [[1.0, 1.2], [3.5, 3.7]], atol=1e-12)
    for i, (start, end) in enumerate(np.rint(result.reset_windows_s / 0.002).astype(int)):
        np.testing.assert_allclose(result.torques[start:end], pid_torques(result.states[start:end],
                                                                          resets.states[i], 0.002, C0), atol=1e-12)
        assert np.abs(result.torques[start:end, 1]).max() > 1.0  # the passive joint is driven
        np.testing.assert_array_equal(result.hand_back_states[i], result.states[end])
        # The 0.2-s PID does not reach the target: measured (seed-free schedule, from rest / from a free swing)
        # |error| 1.28 -> 0.25 and 2.17 -> 0.24 rad (ratios 0.19, 0.11); over 75 random resets of a zero-torque
        # run the ratio has median 0.37 and exceeds 1 from fast swings. Bound 0.35 leaves a margin on these two.
        error = resets.states[i, :2] - result.states[[start, end], :2]
        assert np.linalg.norm(error[1]) < 0.35 * np.linalg.norm(error[0])
    assert np.all(result.torques[result.controlled] == 0.0)


def test_the_uptime_of_a_run_hanging_still_is_zero_and_the_parts_add_up(reset_run):
    resets = GlobalResets(times=np.array([1.0]), states=np.zeros((1, 4)), duration_s=3.0)  # reset to where it is
    still = simulate_global_protocol(Recording(), C0, resets, dt=0.002)
    assert np.abs(still.states).max() < 1e-12
    assert (still.uptime_s, still.score, still.swingups) == (0.0, 0.0, 0)
    assert np.isnan(still.time_to_up_s).all() and still.segment_uptimes_s.tolist() == [0.0, 0.0]
    _, _, moving = reset_run  # the PID swings it through the line now and then
    for result in (still, moving):
        assert result.segment_uptimes_s.sum() + result.reset_uptimes_s.sum() == pytest.approx(result.uptime_s,
                                                                                               abs=1e-12)
        assert result.score == pytest.approx(result.uptime_s / result.duration_s, rel=1e-12)
        windows = result.reset_windows_s  # segments: from the start and each window's end to the next start
        np.testing.assert_allclose(result.segment_bounds_s, np.c_[[0.0, *windows[:, 1]],
                                                                  [*windows[:, 0], result.duration_s]], atol=1e-12)
    json.dumps(moving.summary())


def test_a_pendulum_kept_upright_is_up_the_whole_run_and_every_segment_is_a_swing_up():
    # without gravity the upright rest is exact; the reset's target is where it is: the PID applies 0
    weightless = replace(C0, gravity=0.0)
    resets = GlobalResets(times=np.array([1.5]), states=np.array([[np.pi, 0.0, 0.0, 0.0]]), duration_s=4.0)
    result = simulate_global_protocol(Recording(), weightless, resets, dt=0.002, x0=(np.pi, 0.0, 0.0, 0.0))
    assert result.uptime_s == pytest.approx(4.0, abs=1e-9) and result.score == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(result.segment_uptimes_s, [1.5, 2.3], atol=1e-9)
    np.testing.assert_allclose(result.reset_uptimes_s, [0.2], atol=1e-9)
    assert result.swingups == 2 and result.time_to_up_s.tolist() == [0.0, 0.0]
    summary = result.summary()
    assert summary["segments"] == 2 and summary["time_to_up_s"] == [0.0, 0.0] and summary["call_time_p99_ms"] > 0


class NoMethods:
    def get_control_output_(self, x, t):
        return np.zeros(2)


@pytest.mark.parametrize(("controller", "kwargs", "match"), [
    (NoMethods(), {}, r"simulate_global_protocol\.controller: expected an object with init_\(\)"),
    (Recording(), {"dt": 0.0}, r"simulate_global_protocol\.dt: expected a finite number > 0"),
    (Recording(), {"dt": -0.002}, r"simulate_global_protocol\.dt: expected a finite number > 0"),
    (Recording(), {"dt": 0.0007}, r"simulate_global_protocol\.dt: expected a step that divides"),
    (Recording(), {"actuated_joint": 2}, r"simulate_global_protocol\.actuated_joint: expected an int in \[0, 1\]"),
    (Recording(), {"x0": (0.0, 0.0)}, r"simulate_global_protocol\.x0: expected 4 values"),
    (Recording(script=lambda n: np.zeros(3)), {}, r"controller: expected a finite \(2,\) torque .* at t = 0 s"),
    (Recording(script=lambda n: np.array([np.nan, 0.0]) if n == 3 else np.zeros(2)), {},
     r"controller: expected a finite \(2,\) torque from get_control_output_ at t = 0\.004 s"),
    (Recording(script=lambda n: "torque"), {}, r"controller: expected a finite \(2,\) torque"),
])
def test_bad_inputs_are_value_errors_naming_them(controller, kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_global_protocol(controller, C0, no_resets(0.01), **{"dt": 0.002, **kwargs})


def test_a_step_longer_than_the_reset_window_and_a_wrong_policy_are_refused():
    resets = GlobalResets(times=np.array([1.0]), states=np.zeros((1, 4)), duration_s=2.0)
    with pytest.raises(ValueError, match=r"\.dt: expected at most resets\.reset_duration_s = 0\.2 s"):
        simulate_global_protocol(Recording(), C0, resets, dt=0.25)
    with pytest.raises(ValueError, match=r"run_global_swingup\.policy: expected a SwingUpPolicy"):
        run_global_swingup("policy")


@pytest.fixture(scope="module")
def policy() -> SwingUpPolicy:
    return SwingUpPolicy.load(POLICY)


def test_the_committed_policy_swings_up_from_hanging_then_is_reset(policy):
    result = run_global_swingup(policy, resets=1, duration_s=6.0, seed=0)
    dt = policy.settings.period_s
    n = 6001
    assert result.times.shape == (n,) and result.states.shape == (n, 4) and result.torques.shape == (n, 2)
    assert np.isfinite(result.states).all() and np.isfinite(result.torques).all()
    start, end = np.rint(result.reset_windows_s[0] / dt).astype(int)
    assert end - start == 200 and result.call_times_s.shape == (n - 1 - 200,)
    np.testing.assert_allclose(result.torques[start:end], pid_torques(result.states[start:end],
                                                                      result.reset_states[0], dt, policy.learned_on),
                               atol=1e-9)
    assert np.all(result.torques[result.controlled, 1] == 0.0)  # the Pendubot's elbow is passive
    # the plan from hanging (1.8 s) puts the tip above the line before the reset (here at 3.27 s) and keeps it
    assert result.segment_uptimes_s[0] > 1.0 and np.isfinite(result.time_to_up_s[0])
    assert result.segment_bounds_s[0, 1] == pytest.approx(result.reset_windows_s[0, 0])
    assert 0.0 < result.score <= 1.0
    json.dumps(result.summary())


def test_an_acrobot_policy_puts_its_torque_on_the_elbow(policy):
    # DfkiPendubotController outputs an acrobot policy's torque as (0, τ2) and the harness keeps entry 1
    # (the Pendubot's plan relabelled as an acrobot's is not a swing-up: only the layout is checked)
    result = run_global_swingup(replace(policy, actuated_joint=1), resets=1, duration_s=4.4, seed=0)
    assert np.all(result.torques[result.controlled, 0] == 0.0)
    assert np.abs(result.torques[result.controlled, 1]).max() > 1.0
