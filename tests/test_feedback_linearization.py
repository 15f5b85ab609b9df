"""The FL law τ = M̂u + n̂ + ε (Python LeafSystem and C++ Diagram) against independent computations, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import damped_two_link_urdf, iiwa_plant, pendubot_plant, signs_perturbed_context, two_link_plant
from pydrake.multibody.plant import MultibodyPlant

from fl_drake.controller.feedback_linearization import FLGains
from fl_drake.controller.fl_law import FeedbackLinearizationLaw

LAWS = pytest.mark.parametrize("law", [FeedbackLinearizationLaw], ids=["law"])

# The damped two-link arm (damping: part of the nominal model n̂), both joints actuated in joint order.
TWO_LINK_DAMPED = damped_two_link_urdf()


def _two_link() -> MultibodyPlant:
    return two_link_plant(TWO_LINK_DAMPED)


def _nominal_iiwa(seed: int = 3):
    plant = iiwa_plant()
    return plant, signs_perturbed_context(plant, seed)


def _evaluate(controller, x, desired, eps):
    """(actuation, clipped generalized force, u, requested force before clipping)."""
    context = controller.CreateDefaultContext()
    controller.get_estimated_state_input_port().FixValue(context, x)
    controller.get_desired_state_input_port().FixValue(context, desired)
    controller.get_correction_input_port().FixValue(context, eps)
    return (
        controller.get_actuation_output_port().Eval(context),
        controller.get_generalized_force_output_port().Eval(context),
        controller.get_commanded_acceleration_output_port().Eval(context),
        controller.get_requested_force_output_port().Eval(context),
    )


@LAWS
def test_torque_equals_mass_matrix_times_u_plus_bias_plus_correction_on_iiwa(law):
    plant, context = _nominal_iiwa()
    gains = FLGains(kp=tuple(range(50, 120, 10)), kd=15.0)
    controller = law(plant, context, gains)
    rng = np.random.default_rng(0)
    x = np.concatenate((rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)))
    desired = rng.uniform(-1, 1, 21)
    eps = rng.uniform(-2, 2, 7)
    actuation, tau, u, requested = _evaluate(controller, x, desired, eps)

    kp = np.array([50.0, 60, 70, 80, 90, 100, 110])
    u_expected = desired[14:] + 15.0 * (desired[7:14] - x[7:]) + kp * (desired[:7] - x[:7])
    reference = plant.CreateDefaultContext()
    reference.SetTimeStateAndParametersFrom(context)  # the nominal (perturbed) parameters
    plant.SetPositionsAndVelocities(reference, x)
    M = plant.CalcMassMatrix(reference)
    Cv = plant.CalcBiasTerm(reference)
    g = plant.CalcGravityGeneralizedForces(reference)
    np.testing.assert_allclose(u, u_expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tau, M @ u_expected + Cv - g + eps, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(actuation, tau)  # identity actuation matrix
    np.testing.assert_array_equal(requested, tau)  # nothing clipped


@LAWS
def test_damping_of_the_nominal_model_is_compensated(law):
    plant = _two_link()
    controller = law(plant, None, FLGains(kp=(30.0, 40.0), kd=(5.0, 6.0)))
    x = np.array([0.4, -0.7, 1.5, -2.0])
    desired = np.array([0.5, -0.6, 1.0, -1.0, 0.3, 0.8])
    eps = np.array([0.1, -0.2])
    _, tau, u, _ = _evaluate(controller, x, desired, eps)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    u_expected = desired[4:] + np.array([5.0, 6.0]) * (desired[2:4] - x[2:]) + np.array([30.0, 40.0]) * (
        desired[:2] - x[:2])
    expected = (plant.CalcMassMatrix(context) @ u_expected + plant.CalcBiasTerm(context)
                - plant.CalcGravityGeneralizedForces(context) + np.array([0.4, 0.15]) * x[2:] + eps)
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)


@LAWS
def test_saturation_clips_at_the_effort_limits(law):
    """The URDF's effort limits are 30 and 12 N·m; the requested force keeps the unclipped value."""
    plant = _two_link()
    controller = law(plant)
    x = np.zeros(4)
    desired = np.zeros(6)
    context = plant.CreateDefaultContext()
    gravity = -plant.CalcGravityGeneralizedForces(context)
    actuation, tau, _, requested = _evaluate(controller, x, desired, np.array([100.0, -50.0]))
    np.testing.assert_allclose(actuation, [30.0, -12.0])
    np.testing.assert_allclose(tau, [30.0, -12.0])
    np.testing.assert_allclose(requested, gravity + [100.0, -50.0], atol=1e-12)
    unsaturated = law(plant, saturate=False)
    actuation, _, _, _ = _evaluate(unsaturated, x, desired, np.array([100.0, -50.0]))
    assert actuation[0] > 30.0


def test_the_law_clips_at_the_effort_limits_and_reports_the_request():
    controller = FeedbackLinearizationLaw(_two_link())
    context = controller.CreateDefaultContext()
    controller.get_estimated_state_input_port().FixValue(context, np.zeros(4))
    controller.get_desired_state_input_port().FixValue(context, np.zeros(6))
    controller.get_correction_input_port().FixValue(context, np.array([100.0, 0.0]))
    requested = controller.get_requested_force_output_port().Eval(context)
    clipped = controller.get_generalized_force_output_port().Eval(context)
    assert requested[0] > controller.effort_limits[0] and clipped[0] == controller.effort_limits[0]
    controller.get_correction_input_port().FixValue(context, np.zeros(2))
    np.testing.assert_array_equal(controller.get_requested_force_output_port().Eval(context),
                                  controller.get_generalized_force_output_port().Eval(context))


@LAWS
def test_pd_mode_is_pd_with_nominal_gravity_compensation(law):
    plant, context = _nominal_iiwa()
    plant.SetPositions(context, np.full(7, 0.3))
    controller = law(plant, context, FLGains(), mode="pd")
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.5, 0.5, 14)
    desired = rng.uniform(-0.5, 0.5, 21)
    _, tau, _, _ = _evaluate(controller, x, desired, np.zeros(7))
    reference = context.Clone()
    inertia = np.diag(plant.CalcMassMatrix(reference))
    plant.SetPositions(reference, x[:7])
    expected = inertia * (100.0 * (desired[:7] - x[:7]) + 20.0 * (desired[7:14] - x[7:])) - (
        plant.CalcGravityGeneralizedForces(reference))
    limits = np.array([176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0])  # the iiwa 7's joint torque limits
    np.testing.assert_allclose(tau, np.clip(expected, -limits, limits), rtol=1e-12, atol=1e-12)


@LAWS
def test_u_does_not_feed_through_the_correction_but_tau_does(law):
    plant, context = _nominal_iiwa()
    controller = law(plant, context)
    eps_in = controller.get_correction_input_port().get_index()
    assert not controller.HasDirectFeedthrough(eps_in, controller.get_commanded_acceleration_output_port().get_index())
    assert controller.HasDirectFeedthrough(eps_in, controller.get_actuation_output_port().get_index())


def test_callers_context_is_not_mutated():
    plant, context = _nominal_iiwa()
    before = plant.GetPositionsAndVelocities(context).copy()
    controller = FeedbackLinearizationLaw(plant, context)
    _evaluate(controller, np.ones(14), np.zeros(21), np.zeros(7))
    np.testing.assert_array_equal(plant.GetPositionsAndVelocities(context), before)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": -1.0}, "FLGains.kp"),
        ({"kd": (1.0, 0.0)}, "FLGains.kd"),
        ({"kp": float("nan")}, "FLGains.kp"),
        ({"kd": "fast"}, "FLGains.kd"),
    ],
)
def test_bad_gains_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FLGains(**kwargs)


def test_gains_of_the_wrong_dimension_raise():
    plant, context = _nominal_iiwa()
    with pytest.raises(ValueError, match=r"FLGains\.kp: expected 7 values"):
        FeedbackLinearizationLaw(plant, context, FLGains(kp=(1.0, 2.0)))


def test_bad_plants_and_modes_raise():
    unfinalized = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match="plant: expected a finalized"):
        FeedbackLinearizationLaw(unfinalized)
    pendubot = pendubot_plant()
    with pytest.raises(ValueError, match="plant: expected a fully actuated"):
        FeedbackLinearizationLaw(pendubot)
    with pytest.raises(ValueError, match="FeedbackLinearizationLaw.mode: expected one of"):
        FeedbackLinearizationLaw(_two_link(), mode="sliding")
    with pytest.raises(ValueError, match="FeedbackLinearizationLaw.gains: expected a FLGains"):
        FeedbackLinearizationLaw(_two_link(), gains=(100.0, 20.0))
    with pytest.raises(ValueError, match="FeedbackLinearizationLaw.mode: expected one of"):
        FeedbackLinearizationLaw(_two_link(), mode="sliding")
    with pytest.raises(ValueError, match="plant: expected a fully actuated"):
        FeedbackLinearizationLaw(pendubot)
