"""Tests of the disturbance LeafSystems: GaussianNoiseSource, TorqueResponse, TorquePulses (formulas, timing)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from fl_drake.config.disturbances import TorquePulse
from fl_drake.world.noise_source import GaussianNoiseSource
from fl_drake.world.torque_pulses import TorquePulses
from fl_drake.world.torque_response import TorqueResponse

TC = 1e-3


# --- GaussianNoiseSource -----------------------------------------------------------------------------------------

def test_noise_statistics_match_sigma():
    """Mean, std, lag-1 and cross correlation over 20000 steps, each against a 4-standard-error bound."""
    sigma = np.array([0.5, 0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0])  # 8 > 4 normals per step: a counter overlap shows
    source = GaussianNoiseSource(tuple(sigma), TC, seed=11, stream=2)
    n = 20000
    x = np.array([source.sample(k) for k in range(n)])
    assert np.all(x[:, 1] == 0.0)
    for j in np.flatnonzero(sigma):
        z = x[:, j] / sigma[j]
        assert abs(z.mean()) < 4.0 / math.sqrt(n)
        assert abs(z.std() - 1.0) < 4.0 / math.sqrt(2 * n)
        for i in np.flatnonzero(sigma):  # no dependence on the previous step, any element
            assert abs(np.corrcoef(x[1:, j], x[:-1, i])[0, 1]) < 4.0 / math.sqrt(n)
    assert abs(np.corrcoef(x[:, 0], x[:, 2])[0, 1]) < 4.0 / math.sqrt(n)


def test_noise_is_a_function_of_seed_stream_and_step():
    a = GaussianNoiseSource(0.3, TC, seed=5, stream=1, size=3)
    context = a.CreateDefaultContext()
    port = a.get_noise_output_port()
    for k in (0, 1, 7, 123):
        expected = a.sample(k)
        for t in (k * TC, (k + 0.5) * TC, (k + 1) * TC - 1e-3 * TC, k * TC - 1e-9 * TC):  # rounding at t_k
            context.SetTime(t)
            np.testing.assert_array_equal(port.Eval(context), expected)
    np.testing.assert_array_equal(GaussianNoiseSource(0.3, TC, seed=5, stream=1, size=3).sample(9), a.sample(9))
    others = [GaussianNoiseSource(0.3, TC, seed=6, stream=1, size=3), GaussianNoiseSource(0.3, TC, seed=5, stream=2,
                                                                                          size=3)]
    for other in others:
        assert not np.allclose(other.sample(9), a.sample(9))
    context.SetTime(-0.5)
    np.testing.assert_array_equal(port.Eval(context), a.sample(0))
    # The definition: Philox keyed (seed, stream + 1), step k in the counter's second word, a fresh generator.
    for k in (0, 3, 2**40 + 17):
        fresh = np.random.Generator(np.random.Philox(key=5 + (2 << 64), counter=k << 64))
        np.testing.assert_array_equal(a.sample(k), 0.3 * fresh.standard_normal(3))
    order = [a.sample(k) for k in (4, 2, 4, 9, 2)]  # no dependence on earlier calls
    np.testing.assert_array_equal(order[0], order[2])
    np.testing.assert_array_equal(order[1], order[4])


def test_noise_bad_inputs():
    with pytest.raises(ValueError, match="size"):
        GaussianNoiseSource(0.1, TC)
    with pytest.raises(ValueError, match="std"):
        GaussianNoiseSource((0.1, -0.1), TC)
    with pytest.raises(ValueError, match="period_s"):
        GaussianNoiseSource((0.1,), 0.0)
    with pytest.raises(ValueError, match="seed"):
        GaussianNoiseSource((0.1,), TC, seed=-1)
    with pytest.raises(ValueError, match="step"):
        GaussianNoiseSource((0.1,), TC).sample(-1)


# --- TorqueResponse ----------------------------------------------------------------------------------------------

def _simulate_response(response, command, steps, noise=None, limits=None):
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(command, dtype=float)))
    motor = builder.AddSystem(TorqueResponse(len(command), response, TC, limits))
    builder.Connect(source.get_output_port(), motor.get_commanded_torque_input_port())
    if noise is not None:
        builder.AddSystem(noise)
        builder.Connect(noise.get_noise_output_port(), motor.get_torque_noise_input_port())
    log = LogVectorOutput(motor.get_motor_torque_output_port(), builder, TC)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo((steps - 1) * TC)
    record = log.FindLog(simulator.get_context())
    return record.sample_times(), record.data().T, simulator, motor


@pytest.mark.parametrize("k_r", [0.5, 1.0, 1.5])
def test_step_response_closed_form(k_r):
    """τ_k = U (1 − (1 − k_r)^{k+1}) at every tick for a step U, per actuator."""
    command = [2.0, -1.0]
    times, torque, simulator, motor = _simulate_response(k_r, command, 12)
    k = np.rint(times / TC)
    expected = np.outer(1.0 - (1.0 - k_r) ** (k + 1), command)
    np.testing.assert_allclose(torque, expected, rtol=1e-13, atol=1e-14)
    if k_r != 1.0:
        assert not np.allclose(torque[0], command)
    # Within the step after the update the held τ_k is output (not a new step of the recursion).
    simulator.AdvanceTo(11.5 * TC)
    held = motor.get_motor_torque_output_port().Eval(motor.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(held, expected[-1], rtol=1e-13)


def test_response_with_noise_and_limits_follows_the_recursion():
    """τ_k = clip(τ_{k−1} + k_r (U − τ_{k−1}) + w_k), τ_{−1} = 0, w_k = the source's sample k, per actuator gains."""
    noise = GaussianNoiseSource((0.4, 0.8), TC, seed=3, stream=3)
    command, gains, limits = np.array([1.0, 5.5]), np.array([0.7, 1.8]), np.array([10.0, 6.0])
    times, torque, _, _ = _simulate_response(tuple(gains), command, 40, noise=noise, limits=tuple(limits))
    previous = np.zeros(2)
    clipped = 0
    for k, tau in zip(np.rint(times / TC).astype(int), torque, strict=True):
        raw = previous + gains * (command - previous) + noise.sample(k)
        expected = np.minimum(np.maximum(raw, -limits), limits)
        clipped += int(np.any(raw != expected))
        np.testing.assert_allclose(tau, expected, rtol=1e-13, atol=1e-14)
        previous = expected
    assert clipped > 0  # the limit was active at some steps


def test_unconnected_noise_counts_as_zero():
    motor = TorqueResponse(1, 0.5, TC)
    context = motor.CreateDefaultContext()
    motor.get_commanded_torque_input_port().FixValue(context, [4.0])
    np.testing.assert_allclose(motor.get_motor_torque_output_port().Eval(context), [2.0])
    motor.get_torque_noise_input_port().FixValue(context, [0.25])
    np.testing.assert_allclose(motor.get_motor_torque_output_port().Eval(context), [2.25])


def test_torque_response_bad_inputs():
    with pytest.raises(ValueError, match="num_inputs"):
        TorqueResponse(0, 1.0, TC)
    with pytest.raises(ValueError, match="response"):
        TorqueResponse(2, (1.0, 2.5), TC)
    with pytest.raises(ValueError, match="response"):
        TorqueResponse(2, (1.0,), TC)
    with pytest.raises(ValueError, match="response"):
        TorqueResponse(1, 0.0, TC)
    with pytest.raises(ValueError, match="period_s"):
        TorqueResponse(1, 1.0, -TC)
    with pytest.raises(ValueError, match="torque_limits"):
        TorqueResponse(2, 1.0, TC, torque_limits=(1.0, 0.0))
    with pytest.raises(ValueError, match="torque_limits"):
        TorqueResponse(2, 1.0, TC, torque_limits=(1.0,))


# --- TorquePulses ------------------------------------------------------------------------------------------------

def test_pulses_closed_form_at_given_times():
    pulses = (TorquePulse(0, 1.0, 0.05, 2.0), TorquePulse(0, 1.08, 0.1, -1.0), TorquePulse(2, 3.0, 0.07, 4.5))
    system = TorquePulses(3, pulses)
    context = system.CreateDefaultContext()
    for t in (0.0, 0.95, 1.0, 1.04, 1.2, 3.0, 3.1, 10.0):
        context.SetTime(t)
        expected = [2.0 * math.exp(-((t - 1.0) ** 2) / (2 * 0.05**2)) - math.exp(-((t - 1.08) ** 2) / (2 * 0.1**2)),
                    0.0,
                    4.5 * math.exp(-((t - 3.0) ** 2) / (2 * 0.07**2))]
        np.testing.assert_allclose(system.get_generalized_force_output_port().Eval(context), expected, rtol=1e-13,
                                   atol=1e-300)
    context.SetTime(3.0)
    assert system.get_generalized_force_output_port().Eval(context)[2] == 4.5  # the peak is the amplitude


def test_pulses_bad_inputs():
    with pytest.raises(ValueError, match="pulses: expected joints < 2"):
        TorquePulses(2, (TorquePulse(2, 1.0, 0.1, 1.0),))
    with pytest.raises(ValueError, match="pulses"):
        TorquePulses(2, ({"joint": 0},))
    with pytest.raises(ValueError, match="num_velocities"):
        TorquePulses(0, ())
