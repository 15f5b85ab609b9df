"""SwingUpPlanner on the true model, PlanningError, config validation, and the AutoDiff residual dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant
from scipy.integrate import solve_ivp

from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.planning.residual_dynamics import (
    PendubotDynamics,
    PendubotResidualDynamics,
    pendubot_parameters_from_plant,
)
from fl_drake.planning.swing_up import PlanningError, SwingUpConfig, SwingUpPlanner

TRUE = PendubotParameters()


@pytest.fixture(scope="module")
def true_plan():
    planner = SwingUpPlanner(PendubotDynamics(TRUE), SwingUpConfig(num_starts=3, seed=0))
    return planner, planner.plan()


def _true_plant_derivative():
    plant = MultibodyPlant(0.0)
    add_pendubot(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()

    def f(x, tau):
        plant.SetPositionsAndVelocities(context, x)
        plant.get_actuation_input_port().FixValue(context, [tau])
        return plant.EvalTimeDerivatives(context).CopyToVector()

    return f


def test_plan_meets_boundary_conditions_limits_and_duration(true_plan):
    planner, plan = true_plan
    cfg = planner.config
    assert np.allclose(plan.states[:, 0], cfg.x_start, atol=1e-6)
    assert np.allclose(plan.states[:, -1], cfg.x_goal, atol=1e-6)
    assert np.all(np.abs(plan.inputs) <= planner.planned_torque_limit + 1e-6)
    assert planner.planned_torque_limit == pytest.approx(0.9 * TRUE.torque_limit)
    assert cfg.min_duration - 1e-6 <= plan.duration <= cfg.max_duration + 1e-6
    assert plan.attempts and any(a.success for a in plan.attempts)
    assert plan.cost == min(a.cost for a in plan.attempts)


def test_plan_defects_are_small_against_the_true_plant(true_plan):
    _, plan = true_plan
    f = _true_plant_derivative()
    errors = []
    for i in range(plan.times.size - 1):
        t0, t1 = plan.times[i], plan.times[i + 1]
        sol = solve_ivp(lambda t, x: f(x, plan.input_trajectory.value(t)[0, 0]), (t0, t1), plan.states[:, i],
                        rtol=1e-9, atol=1e-11)
        errors.append(np.abs(sol.y[:, -1] - plan.states[:, i + 1]))
    errors = np.array(errors)
    # one knot interval (~0.1 s, up to ~1.5 rad of travel) of integration from each knot lands near the next knot
    assert errors[:, :2].max() < 0.1
    assert errors[:, :2].mean() < 0.02
    assert errors[:, 2:].max() < 2.5
    assert errors[:, 2:].mean() < 0.2


def test_warm_start_is_tried_first(true_plan):
    planner, plan = true_plan
    again = planner.plan(plan)
    assert again.attempts[0].kind == "warm"
    assert again.attempts[0].success
    assert again.cost == pytest.approx(plan.cost, rel=1e-3)


def test_tiny_torque_limit_raises_planning_error():
    cfg = SwingUpConfig(torque_limit=0.05, num_starts=1, max_starts=1, max_duration=3.0, max_solver_iterations=50)
    with pytest.raises(PlanningError, match="no feasible swing-up") as info:
        SwingUpPlanner(PendubotDynamics(TRUE), cfg).plan()
    assert "0.045" in str(info.value)
    assert info.value.status.startswith("snopt")
    assert len(info.value.attempts) == 1 and not info.value.attempts[0].success


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"num_knots": 3}, "num_knots"), ({"min_duration": 5.0, "max_duration": 2.0}, "min_duration"),
     ({"torque_margin": 1.0}, "torque_margin"), ({"solver": "gurobi"}, "solver"), ({"num_starts": 0}, "num_starts"),
     ({"x_goal": (1.0, 2.0)}, "x_goal"), ({"bound_midpoint_torque": 1}, "bound_midpoint_torque")],
)
def test_bad_config_is_rejected(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SwingUpConfig(**kwargs)


def test_closed_form_matches_plant_and_parameters_roundtrip():
    plant = MultibodyPlant(0.0)
    add_pendubot(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    params = pendubot_parameters_from_plant(plant, context)
    for name in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "b1", "b2", "gravity", "torque_limit"):
        assert getattr(params, name) == pytest.approx(getattr(TRUE, name), rel=1e-12)
    f = _true_plant_derivative()
    dynamics = PendubotDynamics(params)
    x = np.array([0.4, -1.2, 0.7, 2.0])
    assert np.allclose(dynamics.state_derivative(x, 0.8), f(x, 0.8), atol=1e-10)


def test_autodiff_gradient_with_gp_matches_finite_differences():
    rng = np.random.default_rng(0)
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0, 1.0, 1.0, 1.0, 50.0), 1.0), GPConfig(capacity=50))
    X = rng.normal(size=(40, 5))
    gp.add_batch(X, np.sin(X[:, :1]) + X[:, 4:5])
    system = PendubotResidualDynamics(PendubotDynamics(TRUE, gp))
    ad_system = system.ToAutoDiffXd()
    context = ad_system.CreateDefaultContext()
    x0, tau0 = np.array([0.3, -0.5, 0.2, 0.1]), 0.7
    z = [AutoDiffXd(v, np.eye(5)[i]) for i, v in enumerate(np.r_[x0, tau0])]
    context.SetContinuousState(z[:4])
    ad_system.get_torque_input_port().FixValue(context, [z[4]])
    derivs = ad_system.EvalTimeDerivatives(context).CopyToVector()
    jac = np.array([d.derivatives() for d in derivs])
    dyn = PendubotDynamics(TRUE, gp)
    h = 1e-6
    fd = np.column_stack([
        (dyn.state_derivative(x0 + h * e[:4], tau0 + h * e[4]) - dyn.state_derivative(x0 - h * e[:4], tau0 - h * e[4]))
        / (2 * h) for e in np.eye(5)
    ])
    assert np.allclose(jac, fd, atol=1e-5)
    nominal = PendubotDynamics(TRUE)
    fd0 = np.column_stack([
        (nominal.state_derivative(x0 + h * e[:4], tau0 + h * e[4])
         - nominal.state_derivative(x0 - h * e[:4], tau0 - h * e[4])) / (2 * h) for e in np.eye(5)
    ])
    assert np.abs(jac - fd0).max() > 1e-2  # the GP's gradient is really in the Jacobian


def _actuated_gp():
    rng = np.random.default_rng(1)
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((2.0, 2.0, 10.0, 10.0, 50.0), 1.0), GPConfig(capacity=60))
    X = rng.uniform(-4.0, 4.0, size=(60, 5))
    gp.add_batch(X, 0.3 * np.cos(X[:, :1]) + 0.01 * X[:, 4:5])
    return gp


def test_acceleration_plan_bounds_the_torque_the_pfl_needs_including_eps_a():
    gp = _actuated_gp()
    dynamics = PendubotDynamics(TRUE, actuated_residual=gp)
    planner = SwingUpPlanner(dynamics, SwingUpConfig(input_kind="acceleration", num_starts=1, seed=0))
    plan = planner.plan()
    assert plan.input_kind == "acceleration"
    assert np.allclose(plan.states[:, 0], planner.config.x_start, atol=1e-6)
    assert np.allclose(plan.states[:, -1], planner.config.x_goal, atol=1e-6)
    # independent torque: the true plant's inverse dynamics for q̈_a = u with the passive row free, plus ε_a
    plant = MultibodyPlant(0.0)
    add_pendubot(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()

    def damping(x):
        return np.array([TRUE.b1, TRUE.b2]) * x[2:]

    def needed_torque(x, u):
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context) + damping(x)
        qdd_u = -(bias[1] + M[1, 0] * u) / M[1, 1]
        return M[0, 0] * u + M[0, 1] * qdd_u + bias[0] + gp.predict(np.r_[x, u])[0]

    torques = np.array([needed_torque(plan.states[:, i], plan.inputs[0, i]) for i in range(plan.times.size)])
    assert np.allclose(plan.torques[0], torques, atol=1e-8)
    assert np.abs(torques).max() <= planner.planned_torque_limit + 1e-5
    # bound_midpoint_torque: the executed (cubic-Hermite state, first-order-hold input) plan also respects the bound
    # halfway between the knots
    mids = 0.5 * (plan.times[:-1] + plan.times[1:])
    mid_torques = np.array([needed_torque(np.asarray(plan.state_trajectory.value(t)).ravel(),
                                          float(plan.input_trajectory.value(t)[0, 0])) for t in mids])
    assert np.abs(mid_torques).max() <= planner.planned_torque_limit + 1e-5
    # the plan's dynamics are the exact-PFL model: the Hermite state trajectory's q̈_a at every knot is the input,
    # and its q̈_u is the nominal passive prediction (no ε_u here)
    xdot = plan.state_trajectory.derivative(1)
    for i in range(plan.times.size):
        d = np.asarray(xdot.value(plan.times[i])).ravel()
        x, u = plan.states[:, i], plan.inputs[0, i]
        assert d[2] == pytest.approx(u, abs=1e-6)
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context) + damping(x)
        assert d[3] == pytest.approx(-(bias[1] + M[1, 0] * u) / M[1, 1], abs=1e-6)
    again = planner.plan(plan)
    assert again.attempts[0].kind == "warm" and again.attempts[0].success


def test_pfl_torque_autodiff_gradient_includes_eps_a():
    gp = _actuated_gp()
    dyn = PendubotDynamics(TRUE, actuated_residual=gp)
    z0 = np.array([0.3, -0.5, 0.2, 0.1, 1.5])
    z = [AutoDiffXd(v, np.eye(5)[i]) for i, v in enumerate(z0)]
    tau = dyn.pfl_torque(np.array(z[:4], dtype=object), z[4])
    h = 1e-6
    fd = np.array([(dyn.pfl_torque(z0[:4] + h * e[:4], z0[4] + h * e[4])
                    - dyn.pfl_torque(z0[:4] - h * e[:4], z0[4] - h * e[4])) / (2 * h) for e in np.eye(5)])
    assert tau.value() == pytest.approx(dyn.pfl_torque(z0[:4], z0[4]), abs=1e-12)
    assert np.allclose(tau.derivatives(), fd, atol=1e-6)
    nominal = PendubotDynamics(TRUE).pfl_torque(z0[:4], z0[4])
    assert dyn.pfl_torque(z0[:4], z0[4]) - nominal == pytest.approx(gp.predict(z0)[0], abs=1e-12)


def test_bad_input_kind_and_residual_are_rejected():
    with pytest.raises(ValueError, match="input_kind"):
        SwingUpConfig(input_kind="jerk")
    with pytest.raises(ValueError, match="actuated_residual"):
        PendubotDynamics(TRUE, actuated_residual="gp")
