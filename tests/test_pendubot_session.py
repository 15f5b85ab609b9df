"""Learning across trials driven from outside: a foreign 2-ms RK4 loop (not Drake) drives a PendubotLearningSession
through DfkiPendubotController on the DFKI C.0 robot; the session's record layouts, refusals and the user's own
nominal model (``PendubotSwingUpConfig(nominal_parameters=...)``).

The robot of the foreign loop is written here from its equations (DFKI's ``double_pendulum`` model: pivot inertias,
q1 from hanging down, q2 relative), with the identified C.0 / 3.0 parameters of ``benchmarks.md`` §2 and their
damping b = 0.001 N·m·s/rad, no Coulomb friction or rotor inertia (the simulation board), integrated with a
fixed-step RK4 at the benchmark's 2 ms, the torque held over each step and clipped at 6 N·m as DFKI's simulator does.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fl_drake import PendubotLearningSession
from fl_drake.experiments import PendubotSwingUpConfig, SwingUpPolicy
from fl_drake.experiments.pendubot_learning import nominal_parameters
from fl_drake.interfaces.dfki import DfkiPendubotController
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics

DT = 0.002
C0 = {"m1": 0.64169, "m2": 0.56394, "l1": 0.2, "l2": 0.3, "r1": 0.2, "r2": 0.32127, "I1": 0.026711,
      "I2": 0.053878, "b": 0.001, "g": 9.81, "torque_limit": 6.0}


def robot_derivative(x: np.ndarray, tau: float, p: dict = C0) -> np.ndarray:
    """ẋ of DFKI's double pendulum: M(q) q̈ + C(q, q̇) q̇ − τ_g(q) + b q̇ = (τ, 0), I about the pivots."""
    q1, q2, w1, w2 = x
    c2, s2 = np.cos(q2), np.sin(q2)
    h = p["m2"] * p["l1"] * p["r2"]
    M = np.array([[p["I1"] + p["I2"] + p["m2"] * p["l1"] ** 2 + 2 * h * c2, p["I2"] + h * c2],
                  [p["I2"] + h * c2, p["I2"]]])
    coriolis = np.array([-2 * h * s2 * w1 * w2 - h * s2 * w2**2, h * s2 * w1**2])
    gravity = np.array([-p["m1"] * p["g"] * p["r1"] * np.sin(q1)
                        - p["m2"] * p["g"] * (p["l1"] * np.sin(q1) + p["r2"] * np.sin(q1 + q2)),
                        -p["m2"] * p["g"] * p["r2"] * np.sin(q1 + q2)])
    qdd = np.linalg.solve(M, np.array([tau, 0.0]) - coriolis + gravity - p["b"] * np.array([w1, w2]))
    return np.array([w1, w2, qdd[0], qdd[1]])


def foreign_trial(controller: DfkiPendubotController, duration_s: float):
    """One trial from rest hanging down, DFKI's Simulator.simulate layout: N + 1 times and states, N torques."""
    steps = int(round(duration_s / DT))
    x, t = np.zeros(4), 0.0
    times, states, torques = [t], [x], []
    controller.init_()
    for _ in range(steps):
        u = np.clip(controller.get_control_output_(x, t), -C0["torque_limit"], C0["torque_limit"])
        k1 = robot_derivative(x, u[0])
        k2 = robot_derivative(x + 0.5 * DT * k1, u[0])
        k3 = robot_derivative(x + 0.5 * DT * k2, u[0])
        k4 = robot_derivative(x + DT * k3, u[0])
        x = x + DT / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += DT
        times.append(t)
        states.append(x)
        torques.append(u)
        if np.abs(x[2:]).max() > 60.0:  # diverged: the record ends early (the trial fails)
            break
    return np.array(times), np.array(states), np.array(torques)


def learn_in_the_foreign_loop(config: PendubotSwingUpConfig) -> PendubotLearningSession:
    session = PendubotLearningSession(config)
    while not session.done:
        controller = session.controller()
        assert controller.loop.period_s == DT and controller.policy is session.policy
        session.finish_trial(*foreign_trial(controller, session.trial_duration_s))
    return session


def test_the_foreign_robot_is_fl_drakes_dfki_c0_in_the_same_convention():
    # DFKI's identified I2_pivot < m2 r2²: fl_drake's C.0 is the physical equivalent with the same M(q), g(q)
    model = PendubotDynamics(replace(PendubotParameters.dfki_c0(), b1=C0["b"], b2=C0["b"]))
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, tau = rng.uniform(-3, 3, 4), rng.uniform(-6, 6)
        np.testing.assert_allclose(robot_derivative(x, tau), model.state_derivative(x, tau), rtol=1e-9, atol=1e-9)
    # a wrong entry would show: the check can fail
    other = dict(C0, r2=0.3)
    assert np.abs(robot_derivative(x, tau, other) - model.state_derivative(x, tau)).max() > 1e-3


def test_a_foreign_2ms_loop_learns_the_swing_up_on_dfki_c0_from_a_30_percent_wrong_model():
    config = PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), mismatch=0.3, seed=0,
                                   period_s=DT, max_iterations=5)
    session = learn_in_the_foreign_loop(config)
    assert session.success and session.done and session.trials <= 5
    history = session.history
    assert len(history) == session.trials and history[-1].success and not any(h.success for h in history[:-1])
    last = history[-1]
    assert last.leaderboard.success and last.leaderboard.n_samples == 5000 and last.leaderboard.score > 0.5
    assert last.benchmark_success and last.times[-1] >= 10.0 - 1e-9  # the final state at 10 s is kept
    assert last.times[1] - last.times[0] == pytest.approx(DT) and last.record.states.shape[1] == 4
    assert isinstance(session.policy, SwingUpPolicy) and session.policy.settings.period_s == DT
    assert session.policy.plan is last.plan  # the policy of the last trial once done
    assert history[0].nominal_parameters == nominal_parameters(PendubotParameters.dfki_c0(), 0.3, 0)
    assert session.nominal_parameters == last.nominal_parameters  # refitted between trials
    with pytest.raises(ValueError, match=r"PendubotLearningSession.controller: expected a session with a next trial"):
        session.controller()
    with pytest.raises(ValueError, match=r"PendubotLearningSession.finish_trial: expected a session with a next"):
        session.finish_trial(last.times, last.actual, last.torque)
    result = session.result()
    assert result.iterations_to_success == session.trials and result.policy is session.policy


@pytest.mark.slow
def test_the_same_with_the_users_own_nominal_model():
    # a model the user wrote down (rounded masses, a point-mass link 2): no (mismatch, seed) perturbation
    user = PendubotParameters(m1=0.5, m2=0.7, l1=0.2, l2=0.3, lc1=0.2, lc2=0.28, I1=0.002, I2=0.0, b1=0.0, b2=0.0,
                              torque_limit=6.0)
    session = learn_in_the_foreign_loop(PendubotSwingUpConfig(nominal_parameters=user, period_s=DT,
                                                              max_iterations=5))
    assert session.success and session.trials <= 5
    assert session.history[0].nominal_parameters == user


@pytest.fixture(scope="module")
def planned() -> PendubotLearningSession:
    return PendubotLearningSession(PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), period_s=DT,
                                                         max_iterations=1))


def test_a_record_off_the_sessions_grid_is_refused_and_changes_nothing(planned):
    times = np.arange(101) * 1e-3  # a 1-ms record for a 2-ms session
    with pytest.raises(ValueError, match=r"PendubotLearningSession.finish_trial.times: expected one sample every "
                                         r"control period 0.002 s"):
        planned.finish_trial(times, np.zeros((101, 4)), np.zeros(100))
    with pytest.raises(ValueError, match=r"PendubotLearningSession.finish_trial.torques"):
        planned.finish_trial(times[::2], np.zeros((51, 4)), np.zeros(20))
    assert planned.trials == 0 and not planned.done and planned.history == ()
    with pytest.raises(ValueError, match=r"DfkiPendubotController.dt: expected the policy's control period 0.002 s"):
        DfkiPendubotController(planned, dt=1e-3)


def test_a_controller_of_the_session_runs_its_next_trial_and_a_stopped_trial_fails(planned):
    controller = planned.controller()
    times, states, torques = foreign_trial(controller, 0.2)  # stopped early: the trial failed
    assert controller.restarts == 0 and torques.shape == (100, 2) and np.all(torques[:, 1] == 0.0)
    result = planned.finish_trial(times, states[:, :2], torques)  # positions only, DFKI's N + 1 layout
    assert not result.success and planned.done and planned.trials == 1  # max_iterations = 1
    assert result.record.times.size == 101 and result.record.times[0] == 0.0  # the final state is kept
    assert not result.outcome.balanced and result.leaderboard.score == 0.0


def test_the_users_nominal_model_overrides_the_perturbation_and_is_reported():
    c0 = PendubotParameters.dfki_c0()
    user = replace(c0, m1=0.5, m2=0.7, I1=0.002)
    config = PendubotSwingUpConfig(true_parameters=c0, nominal_parameters=user, mismatch=0.3, seed=4)
    resolved = config.resolved()
    assert resolved.nominal_parameters == user and resolved.true_parameters == c0
    session = PendubotLearningSession(replace(config, period_s=DT, max_iterations=1))
    assert session.nominal_parameters == user and session.policy.nominal_parameters == user
    summary = session.result().summary()
    assert summary["nominal_parameters"] == user.as_dict() and summary["true_parameters"] == c0.as_dict()
    # without a stated true robot, fl_drake's own simulation runs on the stated model
    assert PendubotSwingUpConfig(nominal_parameters=user).resolved().true_parameters == user
    assert PendubotSwingUpConfig(true_parameters=c0).resolved().nominal_parameters is None
    with pytest.raises(ValueError, match=r"PendubotSwingUpConfig.nominal_parameters: expected the link lengths of "
                                         r"true_parameters \(l1, l2\) = \(0.2, 0.3\) m, received '\(l1, l2\) = "
                                         r"\(0.5, 0.5\) m'"):
        PendubotSwingUpConfig(true_parameters=c0, nominal_parameters=PendubotParameters())
    with pytest.raises(ValueError, match=r"nominal_parameters: expected a PendubotParameters or None"):
        PendubotSwingUpConfig(nominal_parameters={"m1": 1.0})
