"""TrajectoryStabilizer: the command formula, the switch to the goal regulator, wrapping and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.controller.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle


def _system():
    times = np.array([0.0, 1.0, 2.0])
    states = np.array([[0, 0, 0, 0], [1.0, 0.5, 0.2, 0.1], [np.pi, 0, 0, 0]])
    commands = np.array([[1.0], [2.0], [0.0]])
    gains = np.array([[[1.0, 2.0, 3.0, 4.0]], [[3.0, 2.0, 1.0, 0.0]], [[5.0, 5.0, 5.0, 5.0]]])
    goal_gain = np.array([[10.0, 20.0, 1.0, 2.0]])
    return TrajectoryStabilizer(times, states, commands, gains, np.array([np.pi, 0, 0, 0]), goal_gain)


def _eval(system, t, x):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    system.get_estimated_state_input_port().FixValue(context, x)
    return system.get_acceleration_command_output_port().Eval(context)[0]


def test_command_interpolates_plan_and_gain():
    system = _system()
    x = np.array([0.6, 0.3, 0.0, 0.0])
    x_ref = 0.5 * np.array([1.0, 0.5, 0.2, 0.1])
    K = 0.5 * (np.array([1.0, 2.0, 3.0, 4.0]) + np.array([3.0, 2.0, 1.0, 0.0]))
    assert _eval(system, 0.5, x) == pytest.approx(1.5 - K @ (x - x_ref), abs=1e-12)


def test_goal_regulator_after_the_plan_with_wrapped_angles():
    system = _system()
    x = np.array([-np.pi + 0.1, 0.05, 0.2, -0.1])  # same as pi + 0.1
    error = np.array([0.1, 0.05, 0.2, -0.1])
    assert _eval(system, 2.5, x) == pytest.approx(-np.array([10.0, 20.0, 1.0, 2.0]) @ error, abs=1e-9)
    assert wrap_angle(np.array([3 * np.pi - 0.1]))[0] == pytest.approx(np.pi - 0.1)


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match="gains"):
        TrajectoryStabilizer(np.array([0.0, 1.0]), np.zeros((2, 4)), np.zeros((2, 1)), np.zeros((2, 1, 3)),
                             np.zeros(4), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="times"):
        TrajectoryStabilizer(np.array([1.0, 0.0]), np.zeros((2, 4)), np.zeros((2, 1)), np.zeros((2, 1, 4)),
                             np.zeros(4), np.zeros((1, 4)))


def test_command_follows_time_with_a_fixed_input():
    # one context, one fixed estimate, two times: the output cache must not return the first command again
    times = np.array([0.0, 1.0, 2.0])
    states = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.5, 0.2, 0.1], [3.0, -0.5, 0.0, 0.3]])
    commands = np.array([[1.0], [2.0], [-4.0]])
    gains = np.array([[[1.0, 2.0, 3.0, 4.0]], [[3.0, 2.0, 1.0, 0.0]], [[5.0, -5.0, 5.0, 5.0]]])
    system = TrajectoryStabilizer(times, states, commands, gains, np.array([np.pi, 0, 0, 0]), gains[-1])
    context = system.CreateDefaultContext()
    x = np.array([0.6, 0.3, 0.1, -0.2])
    system.get_estimated_state_input_port().FixValue(context, x)
    port = system.get_acceleration_command_output_port()
    values = []
    for t in (0.5, 1.5):
        context.SetTime(t)
        values.append(port.Eval(context)[0])
        i, s = int(t), t - int(t)  # linear interpolation of the schedule, written out
        x_d = (1 - s) * states[i] + s * states[i + 1]
        u_d = (1 - s) * commands[i, 0] + s * commands[i + 1, 0]
        K = (1 - s) * gains[i, 0] + s * gains[i + 1, 0]
        assert values[-1] == pytest.approx(u_d - K @ (x - x_d), abs=1e-12)
        reference = system.get_reference_state_output_port().Eval(context)
        assert np.allclose(reference, x_d, atol=1e-12)
    assert values[0] != pytest.approx(values[1], abs=1e-3)


def test_velocity_lag_compares_the_estimate_with_the_plan_velocity_of_its_own_time():
    """With δ = 0.25 s the velocity error at t = 1.5 is q̂̇ − q̇_d(1.25); positions, command and gain stay at t = 1.5;
    the reference output reports what the estimate is compared with; after the plan the goal is unchanged."""
    times = np.array([0.0, 1.0, 2.0])
    states = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.5, 0.2, 0.1], [3.0, -0.5, 0.6, 0.3]])
    commands = np.array([[1.0], [2.0], [-4.0]])
    gains = np.array([[[1.0, 2.0, 3.0, 4.0]], [[3.0, 2.0, 1.0, 0.0]], [[5.0, -5.0, 5.0, 5.0]]])
    goal, goal_gain = np.array([np.pi, 0, 0, 0]), np.array([[10.0, 20.0, 1.0, 2.0]])
    system = TrajectoryStabilizer(times, states, commands, gains, goal, goal_gain, velocity_lag_s=0.25)
    assert system.velocity_lag_s == 0.25
    x = np.array([2.1, 0.2, 0.4, -0.2])
    x_ref = np.concatenate([0.5 * (states[1, :2] + states[2, :2]), 0.75 * states[1, 2:] + 0.25 * states[2, 2:]])
    K = 0.5 * (gains[1, 0] + gains[2, 0])
    assert _eval(system, 1.5, x) == pytest.approx(-1.0 - K @ (x - x_ref), abs=1e-12)
    context = system.CreateDefaultContext()
    context.SetTime(1.5)
    np.testing.assert_allclose(system.get_reference_state_output_port().Eval(context), x_ref, atol=1e-12)
    x_goal = np.array([np.pi + 0.1, 0.05, 0.2, -0.1])
    assert _eval(system, 2.5, x_goal) == pytest.approx(-goal_gain[0] @ np.array([0.1, 0.05, 0.2, -0.1]), abs=1e-9)


@pytest.mark.parametrize("lag", [-1e-3, float("nan"), True, "0.001"])
def test_bad_velocity_lag_is_refused(lag):
    with pytest.raises(ValueError, match=r"velocity_lag_s: expected a finite value >= 0 \[s\]"):
        TrajectoryStabilizer(np.array([0.0, 1.0]), np.zeros((2, 4)), np.zeros((2, 1)), np.zeros((2, 1, 4)),
                             np.zeros(4), np.zeros((1, 4)), velocity_lag_s=lag)
