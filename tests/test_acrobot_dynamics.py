"""The acrobot (elbow actuated, shoulder passive) in the closed-form model, its derivatives and the planner.

Checked against Drake's MultibodyPlant of the same robot with the actuator on the elbow (an independent
computation of the dynamics), against central differences, and by one swing-up plan on the exact DFKI C.0 model.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _helpers import random_pendubot_gp
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant
from scipy.integrate import solve_ivp

from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot, pendubot_urdf
from fl_drake.planning import (
    ACROBOT,
    FeedbackConfig,
    PendubotDynamics,
    SwingUpConfig,
    SwingUpPlanner,
    actuated_joint_of_plant,
    pendubot_parameters_from_plant,
    sampled_plan_torque,
    swing_up_feedback,
)
from fl_drake.planning.pendubot_derivatives import (
    pfl_dynamics_and_jacobians,
    pfl_torque_and_jacobians,
    pfl_torque_values,
    torque_dynamics_and_jacobians,
)
from fl_drake.planning.residual_dynamics import PendubotResidualDynamics_
from fl_drake.planning.transcription import HermiteSimpsonTranscription
from fl_drake.residual.reduced_model import actuated_and_passive_indices

C0 = PendubotParameters.dfki_c0()
DAMPED = PendubotParameters(b1=0.02, b2=0.03)  # damping in both joints, to see it in the right rows


def _acrobot_plant(params: PendubotParameters, torque_limit: float = 1e3):
    """The plant of ``params`` with the elbow actuated; Drake clamps the actuation at the effort limit, so the
    dynamics checks raise it (``torque_limit``)."""
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, replace(params, torque_limit=torque_limit), actuated_joint=ACROBOT)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def _plant_derivative(plant, context, x, tau):
    plant.SetPositionsAndVelocities(context, x)
    plant.get_actuation_input_port().FixValue(context, [tau])
    return plant.EvalTimeDerivatives(context).CopyToVector()


def _random_states(rng, num):
    return rng.uniform(-1.0, 1.0, size=(num, 4)) * np.array([np.pi, np.pi, 6.0, 6.0])


def _random_gp(seed: int, output_scale: float) -> OnlineGaussianProcess:
    return random_pendubot_gp(seed, output_scale, 60)


def test_the_acrobot_plant_has_its_actuator_on_the_elbow():
    plant, context = _acrobot_plant(C0, torque_limit=6.0)
    actuated, passive = actuated_and_passive_indices(plant)
    assert actuated.tolist() == [1] and passive.tolist() == [0]
    assert actuated_joint_of_plant(plant) == ACROBOT
    read = pendubot_parameters_from_plant(plant, context, C0)
    assert read.torque_limit == pytest.approx(6.0)
    assert 'robot name="acrobot"' in pendubot_urdf(C0, actuated_joint=1)
    pendubot = MultibodyPlant(0.0)
    add_pendubot(pendubot, C0)
    pendubot.Finalize()
    assert actuated_joint_of_plant(pendubot) == 0


@pytest.mark.parametrize("params", [C0, DAMPED], ids=["dfki_c0", "damped"])
def test_acrobot_accelerations_match_the_plant_with_the_elbow_actuated(params):
    plant, context = _acrobot_plant(params)
    dynamics = PendubotDynamics(params, actuated_joint=ACROBOT)
    rng = np.random.default_rng(0)
    for x in _random_states(rng, 8):
        tau = rng.uniform(-10.0, 10.0)
        expected = _plant_derivative(plant, context, x, tau)
        assert np.allclose(dynamics.state_derivative(x, tau), expected, rtol=1e-10, atol=1e-10)
        M = plant.CalcMassMatrix(context)
        m_aa, m_au, m_uu = dynamics.mass_matrix_entries(x[1])
        assert np.allclose([m_aa, m_au, m_uu], [M[1, 1], M[0, 1], M[0, 0]], rtol=1e-12)
        # the batched model agrees
        F = torque_dynamics_and_jacobians(dynamics, x[None, :], np.array([tau]))[0][0]
        assert np.allclose(F, expected, rtol=1e-10, atol=1e-10)


def test_pfl_torque_gives_the_commanded_elbow_acceleration_on_the_plant():
    plant, context = _acrobot_plant(C0)
    dynamics = PendubotDynamics(C0, actuated_joint=ACROBOT)
    rng = np.random.default_rng(1)
    X, U = _random_states(rng, 6), rng.uniform(-20.0, 20.0, size=6)
    taus = pfl_torque_values(dynamics, X, U)
    for x, u, tau in zip(X, U, taus, strict=True):
        assert dynamics.pfl_torque(x, u) == pytest.approx(tau, rel=1e-12, abs=1e-12)
        qdd = _plant_derivative(plant, context, x, tau)[2:]
        assert qdd[1] == pytest.approx(u, abs=1e-9)
        assert qdd[0] == pytest.approx(dynamics.passive_acceleration_prediction(x, u), abs=1e-9)
        assert np.allclose(dynamics.pfl_state_derivative(x, u)[2:], qdd, atol=1e-9)


def _central(function, X, U, step=1e-6):
    """Central differences of function(X, U) (values (m, r) or (m,)) along every state and the input."""
    columns = []
    for j in range(5):
        e = np.zeros(5)
        e[j] = step
        plus = function(X + e[:4], U + e[4])
        minus = function(X - e[:4], U - e[4])
        columns.append((plus - minus) / (2.0 * step))
    return np.stack(columns, axis=-1)


@pytest.mark.parametrize("with_gp", [False, True], ids=["nominal", "gp"])
def test_closed_form_derivatives_match_central_differences(with_gp):
    gps = (_random_gp(0, 2.0), _random_gp(1, 0.5)) if with_gp else (None, None)
    dynamics = PendubotDynamics(C0, *gps, actuated_joint=ACROBOT)
    rng = np.random.default_rng(2)
    X, U = _random_states(rng, 5), rng.uniform(-5.0, 5.0, size=5)
    for function in (pfl_dynamics_and_jacobians, torque_dynamics_and_jacobians, pfl_torque_and_jacobians):
        values, d_x, d_u = function(dynamics, X, U)
        fd = _central(lambda x, u, f=function: f(dynamics, x, u)[0], X, U)
        analytic = np.concatenate([d_x, d_u[..., None]], axis=-1)
        assert np.allclose(analytic, fd, rtol=1e-6, atol=1e-6), function.__name__
        # and the scalar model (the one the AutoDiff paths use) gives the same values
        scalar = {pfl_dynamics_and_jacobians: dynamics.pfl_state_derivative,
                  torque_dynamics_and_jacobians: dynamics.state_derivative,
                  pfl_torque_and_jacobians: dynamics.pfl_torque}[function]
        assert np.allclose([scalar(x, u) for x, u in zip(X, U, strict=True)], values, rtol=1e-10, atol=1e-10)
    # the linearisation of the PFL closed loop (AutoDiffXd through the scalar model) agrees with the batched one
    A, B = dynamics.pfl_linearization(X[0], U[0])
    _, Fx, Fu = pfl_dynamics_and_jacobians(dynamics, X[:1], U[:1])
    assert np.allclose(A, Fx[0], atol=1e-9) and np.allclose(B[:, 0], Fu[0], atol=1e-9)


def test_the_drake_system_converts_to_autodiff_with_the_acrobot_layout():
    dynamics = PendubotDynamics(C0, actuated_joint=ACROBOT)
    system = PendubotResidualDynamics_[AutoDiffXd](dynamics, "torque")
    context = system.CreateDefaultContext()
    x = np.array([0.3, -0.7, 1.0, -2.0])
    context.SetContinuousState([AutoDiffXd(v) for v in x])
    system.get_input_port_of_model().FixValue(context, [AutoDiffXd(1.5)])
    xdot = system.EvalTimeDerivatives(context).CopyToVector()
    assert np.allclose([e.value() for e in xdot], dynamics.state_derivative(x, 1.5), atol=1e-12)


def test_the_energy_cost_prices_the_elbow_power():
    config = SwingUpConfig(num_knots=6, cost="energy", time_weight=0.0, effort_regularization=0.0)
    X = np.zeros((6, 4))
    X[:, 2] = np.linspace(1.0, 2.0, 6)  # only the passive shoulder moves: no actuator power
    U = np.full(6, 2.0)
    acrobot = HermiteSimpsonTranscription(PendubotDynamics(C0, actuated_joint=ACROBOT), config, 5.4)
    pendubot = HermiteSimpsonTranscription(PendubotDynamics(C0), config, 5.4)
    z = acrobot.join(0.1, X, U)
    assert acrobot.cost_value_and_gradient(z)[0] == pytest.approx(0.0, abs=1e-12)
    assert pendubot.cost_value_and_gradient(z)[0] > 0.5
    X[:, [2, 3]] = X[:, [3, 2]]  # the same motion on the elbow: the acrobot pays what the Pendubot paid
    value, gradient = acrobot.cost_value_and_gradient(acrobot.join(0.1, X, U))
    expected, expected_gradient = pendubot.cost_value_and_gradient(z)
    assert value == pytest.approx(expected, rel=1e-12)
    swapped = gradient[1:].reshape(6, 5)[:, [0, 1, 3, 2, 4]]
    assert np.allclose(swapped, expected_gradient[1:].reshape(6, 5), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def acrobot_plan():
    dynamics = PendubotDynamics(C0, actuated_joint=ACROBOT)
    planner = SwingUpPlanner(dynamics, SwingUpConfig(num_starts=2, seed=1))
    return planner, planner.plan()


def test_an_acrobot_swing_up_is_planned_on_the_exact_dfki_c0_model(acrobot_plan):
    planner, plan = acrobot_plan
    cfg = planner.config
    assert planner.planned_torque_limit == pytest.approx(0.9 * 6.0)
    assert np.allclose(plan.states[:, 0], (0.0, 0.0, 0.0, 0.0), atol=1e-6)
    assert np.allclose(plan.states[:, -1], (np.pi, 0.0, 0.0, 0.0), atol=1e-6)
    assert cfg.min_duration - 1e-6 <= plan.duration <= cfg.max_duration + 1e-6
    _, tau = sampled_plan_torque(planner.dynamics, plan)
    assert np.abs(tau).max() <= planner.planned_torque_limit + 1e-6
    # integrating the plant (torque on the elbow) from each knot under the plan's torque lands near the next knot
    plant, context = _acrobot_plant(C0, torque_limit=6.0)
    errors = []
    for i in range(plan.times.size - 1):
        sol = solve_ivp(lambda t, x: _plant_derivative(plant, context, x, plan.input_trajectory.value(t)[0, 0]),
                        (plan.times[i], plan.times[i + 1]), plan.states[:, i], rtol=1e-9, atol=1e-11)
        errors.append(np.abs(sol.y[:, -1] - plan.states[:, i + 1]))
    errors = np.array(errors)
    assert errors[:, :2].max() < 0.15 and errors[:, :2].mean() < 0.02


def test_the_feedback_along_the_acrobot_plan_is_finite_and_the_goal_lqr_stabilises(acrobot_plan):
    planner, plan = acrobot_plan
    schedule = swing_up_feedback(planner.dynamics, plan, FeedbackConfig(sample_period=0.02))
    assert np.all(np.isfinite(schedule.gains))
    A, B = planner.dynamics.pfl_linearization(schedule.goal_state, 0.0)
    assert np.all(np.linalg.eigvals(A - B @ schedule.goal_gain).real < 0.0)
    # the commands are the elbow accelerations of the plan's torques
    x, tau = schedule.states[3], schedule.torques[3, 0]
    assert schedule.commands[3, 0] == pytest.approx(planner.dynamics.actuated_acceleration(x, tau), rel=1e-9)


@pytest.mark.parametrize("value", [2, -1, True, 1.0, "elbow", None])
def test_a_bad_actuated_joint_is_rejected(value):
    with pytest.raises(ValueError, match=r"actuated_joint: expected 0 .* or 1 .*, received") as info:
        PendubotDynamics(C0, actuated_joint=value)
    assert repr(value) in str(info.value)
    with pytest.raises(ValueError, match="actuated_joint"):
        pendubot_urdf(C0, actuated_joint=value)


def test_the_default_is_the_pendubot_and_the_two_robots_differ():
    pendubot, acrobot = PendubotDynamics(C0), PendubotDynamics(C0, actuated_joint=ACROBOT)
    assert pendubot.actuated_joint == 0 and pendubot.passive_joint == 1
    assert acrobot.actuated_joint == 1 and acrobot.passive_joint == 0
    x = np.array([0.4, 0.9, -1.0, 2.0])
    assert not np.allclose(pendubot.state_derivative(x, 1.0), acrobot.state_derivative(x, 1.0))
    gp = _random_gp(3, 1.0)
    again = acrobot.with_residuals(gp)
    assert again.actuated_joint == ACROBOT and again.residual is gp and again.params is C0
