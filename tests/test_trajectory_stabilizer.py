"""TrajectoryStabilizer: the command formula, the switch to the goal regulator, wrapping and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.systems.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle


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
