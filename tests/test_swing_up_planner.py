"""SwingUpPlanner on the true model, the torque bound along the executed plan, costs, plans as arrays, configs."""

from __future__ import annotations

import math
import pickle
from dataclasses import replace

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant
from scipy.integrate import solve_ivp

from fl_drake.choices import InputKind, PlannerCost, Solver
from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.planning import FeedbackConfig, FeedbackSchedule, swing_up_feedback
from fl_drake.planning.costs import LEADERBOARD_V2, plan_cost
from fl_drake.planning.residual_dynamics import (
    PendubotDynamics,
    PendubotResidualDynamics,
    pendubot_parameters_from_plant,
)
from fl_drake.planning.swing_up import PlanningError, SwingUpConfig, SwingUpPlan, SwingUpPlanner

TRUE = PendubotParameters()


@pytest.fixture(scope="module")
def true_plan():
    planner = SwingUpPlanner(PendubotDynamics(TRUE), SwingUpConfig(num_starts=3, seed=0))
    return planner, planner.plan()


def _plant_and_context(params: PendubotParameters | None = None):
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, params)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def _true_plant_derivative():
    plant, context = _plant_and_context()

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
    assert np.allclose(np.diff(plan.times), plan.times[1])  # equal steps, T = (N - 1) h
    assert plan.attempts and any(a.success for a in plan.attempts)
    assert plan.cost == pytest.approx(min(a.cost for a in plan.attempts), rel=1e-9)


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
    # one knot interval (~0.1 s, up to ~1.5 rad of travel at the 12 rad/s velocity bound) of integration from each
    # knot lands near the next knot; the worst interval is the fastest one (measured 0.11 rad, mean 0.004 rad)
    assert errors[:, :2].max() < 0.15
    assert errors[:, :2].mean() < 0.02
    assert errors[:, 2:].max() < 2.5
    assert errors[:, 2:].mean() < 0.2


def test_collocation_midpoint_defects_vanish_with_drakes_hermite_simpson_formula(true_plan):
    # Drake's DirectCollocation constraint, written out from the plan's knots and the true plant's derivative
    _, plan = true_plan
    f = _true_plant_derivative()
    h = plan.times[1]
    worst = 0.0
    for k in range(plan.times.size - 1):
        x0, x1 = plan.states[:, k], plan.states[:, k + 1]
        u0, u1 = plan.inputs[0, k], plan.inputs[0, k + 1]
        f0, f1 = f(x0, u0), f(x1, u1)
        xc = 0.5 * (x0 + x1) + h / 8.0 * (f0 - f1)
        xdot_c = -1.5 * (x0 - x1) / h - 0.25 * (f0 + f1)
        worst = max(worst, np.abs(xdot_c - f(xc, 0.5 * (u0 + u1))).max())
    assert worst < 1e-4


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
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.attempts == info.value.attempts


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"num_knots": 3}, "num_knots"), ({"min_duration": 5.0, "max_duration": 2.0}, "min_duration"),
     ({"torque_margin": 1.0}, "torque_margin"), ({"solver": "gurobi"}, "solver"), ({"num_starts": 0}, "num_starts"),
     ({"x_goal": (1.0, 2.0)}, "x_goal"), ({"bound_midpoint_torque": 1}, "bound_midpoint_torque"),
     ({"time_weight": "1"}, "SwingUpConfig.time_weight"), ({"num_knots": 41.0}, "num_knots"),
     ({"cost": "fastest"}, "cost"), ({"torque_samples_per_interval": -1}, "torque_samples_per_interval"),
     ({"torque_limit": "6"}, "torque_limit"), ({"x_start": (0, 0, 0, math.nan)}, "x_start"),
     ({"torque_check_step": 0.0}, "torque_check_step"), ({"power_smoothing": 0.0}, "power_smoothing"),
     ({"residual_variance_weight": -1.0, "input_kind": "acceleration"}, "residual_variance_weight"),
     ({"residual_variance_weight": 5.0, "input_kind": "torque"}, "residual_variance_weight")],
)
def test_bad_config_is_rejected(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SwingUpConfig(**kwargs)


def test_config_accepts_plain_strings_and_normalises_to_enums():
    cfg = SwingUpConfig(solver="ipopt", input_kind="acceleration", cost="energy", time_weight=2)
    assert cfg.solver is Solver.IPOPT and cfg.input_kind is InputKind.ACCELERATION and cfg.cost is PlannerCost.ENERGY
    assert isinstance(cfg.time_weight, float) and cfg.cost == "energy"
    assert pickle.loads(pickle.dumps(cfg)) == cfg
    assert SwingUpConfig().cost is PlannerCost.EFFORT


@pytest.mark.parametrize(("kwargs", "field"), [({"input_weight": "1"}, "FeedbackConfig.input_weight"),
                                               ({"state_weights": (1.0, 1.0, 1.0)}, "state_weights"),
                                               ({"sample_period": -1e-3}, "sample_period")])
def test_bad_feedback_config_is_rejected(kwargs, field):
    with pytest.raises(ValueError, match=field):
        FeedbackConfig(**kwargs)


def test_closed_form_matches_plant_and_parameters_roundtrip():
    plant, context = _plant_and_context()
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


def _gp(seed: int, scale: float, lengthscales=(2.0, 2.0, 10.0, 10.0, 50.0)) -> OnlineGaussianProcess:
    rng = np.random.default_rng(seed)
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel(lengthscales, 1.0), GPConfig(capacity=60))
    X = rng.uniform(-4.0, 4.0, size=(60, 5))
    gp.add_batch(X, scale * np.cos(X[:, :1]) + 0.01 * scale * X[:, 4:5])
    return gp


def _needed_torque(params: PendubotParameters, gp: OnlineGaussianProcess | None):
    """Independent torque: the plant's inverse dynamics for q̈_a = u with the passive row free, plus ε_a."""
    plant, context = _plant_and_context(params)

    def torque(x, u):
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        bias = (plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
                + np.array([params.b1, params.b2]) * x[2:])
        qdd_u = -(bias[1] + M[1, 0] * u) / M[1, 1]
        return M[0, 0] * u + M[0, 1] * qdd_u + bias[0] + (0.0 if gp is None else gp.predict(np.r_[x, u])[0])

    return torque


def test_acceleration_plan_bounds_the_torque_the_pfl_needs_including_eps_a():
    gp = _gp(1, 0.3)
    dynamics = PendubotDynamics(TRUE, actuated_residual=gp)
    planner = SwingUpPlanner(dynamics, SwingUpConfig(input_kind="acceleration", num_starts=1, seed=0))
    plan = planner.plan()
    assert plan.input_kind == "acceleration"
    assert np.allclose(plan.states[:, 0], planner.config.x_start, atol=1e-6)
    assert np.allclose(plan.states[:, -1], planner.config.x_goal, atol=1e-6)
    needed_torque = _needed_torque(TRUE, gp)
    torques = np.array([needed_torque(plan.states[:, i], plan.inputs[0, i]) for i in range(plan.times.size)])
    assert np.allclose(plan.torques[0], torques, atol=1e-8)
    assert np.abs(torques).max() <= planner.planned_torque_limit + 1e-5
    # the plan's dynamics are the exact-PFL model: the Hermite state trajectory's q̈_a at every knot is the input,
    # and its q̈_u is the nominal passive prediction (no ε_u here)
    plant, context = _plant_and_context()
    xdot = plan.state_trajectory.derivative(1)
    for i in range(plan.times.size):
        d = np.asarray(xdot.value(plan.times[i])).ravel()
        x, u = plan.states[:, i], plan.inputs[0, i]
        assert d[2] == pytest.approx(u, abs=1e-6)
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context) + 5e-3 * x[2:]
        assert d[3] == pytest.approx(-(bias[1] + M[1, 0] * u) / M[1, 1], abs=1e-6)
    again = planner.plan(plan)
    assert again.attempts[0].kind == "warm" and again.attempts[0].success


TORQUE_TOLERANCE = 0.003
"""Allowed excess of the 1-ms torque samples over the planned bound, relative: SwingUpConfig.torque_check_tolerance
(0.2 %, where the refinement stops) plus 0.1 % for the solver's feasibility tolerance."""


@pytest.mark.parametrize(("robot", "seed", "time_weight", "min_duration"),
                         [("default", 0, 1.0, 2.0), ("dfki_c0", 0, 50.0, 0.5)])
def test_torque_bound_holds_along_the_executed_plan_with_gp_residuals(robot, seed, time_weight, min_duration):
    # measured on these cases: bounding τ at the knots only gives 2.09× (default) and 1.0056× (DFKI, a fast 0.8-s
    # swing-up pushed by the time weight) the bound along the executed plan
    params = PendubotParameters() if robot == "default" else PendubotParameters.dfki_c0()
    eps_u, eps_a = _gp(2, 0.5), _gp(3, 0.1 * params.torque_limit)
    dynamics = PendubotDynamics(params, eps_u, eps_a)
    config = SwingUpConfig(input_kind="acceleration", max_duration=8.0, min_duration=min_duration, seed=seed,
                           time_weight=time_weight)
    planner = SwingUpPlanner(dynamics, config)
    plan = planner.plan()
    # what the stabilizer follows: Drake's cubic Hermite of the knots and the first-order-hold input, every 1 ms
    needed_torque = _needed_torque(params, eps_a)
    times = np.arange(0.0, plan.duration, 1e-3)
    torques = np.array([needed_torque(np.asarray(plan.state_trajectory.value(t)).ravel(),
                                      float(plan.input_trajectory.value(t)[0, 0])) for t in times])
    bound = (1.0 - planner.config.torque_margin) * params.torque_limit
    assert np.abs(torques).max() <= bound * (1.0 + TORQUE_TOLERANCE)
    assert plan.max_torque == pytest.approx(np.abs(torques).max(), rel=1e-3)
    assert np.abs(torques).max() > 0.99 * bound  # the bound is active in this swing-up


def test_plan_pickles_and_round_trips_through_npz(true_plan, tmp_path):
    _, plan = true_plan
    before = np.asarray(plan.state_trajectory.value(0.37)).ravel()  # builds the (unpicklable) trajectory
    again = pickle.loads(pickle.dumps(plan))
    assert np.allclose(np.asarray(again.state_trajectory.value(0.37)).ravel(), before, atol=0.0)
    np.savez(tmp_path / "plan.npz", **plan.to_arrays())
    with np.load(tmp_path / "plan.npz", allow_pickle=False) as data:
        loaded = SwingUpPlan.from_arrays({k: data[k] for k in data.files})
    for name in ("times", "states", "inputs", "torques", "state_derivatives"):
        assert np.array_equal(getattr(loaded, name), getattr(plan, name))
    assert loaded.cost == plan.cost and loaded.input_kind == plan.input_kind and loaded.attempts == plan.attempts
    t = np.linspace(0.0, plan.duration, 17)
    reference = np.array([np.asarray(plan.state_trajectory.value(ti)).ravel() for ti in t])
    assert np.allclose(loaded.sample(t)[0], reference, atol=1e-12)
    assert np.allclose(loaded.sample(t)[1], [plan.input_trajectory.value(ti)[0, 0] for ti in t], atol=1e-12)
    with pytest.raises(ValueError, match="times"):
        SwingUpPlan.from_arrays({"states": plan.states})


def test_feedback_along_a_plan_that_rests_at_the_goal_is_the_goal_lqr():
    # at rest at the goal A, B are constant and S(T) is the LQR's stationary cost-to-go: S(t) = S_goal, K(t) = K_goal
    n = 11
    goal = np.array([np.pi, 0.0, 0.0, 0.0])
    plan = SwingUpPlan(times=np.linspace(0.0, 1.0, n), states=np.tile(goal[:, None], (1, n)),
                       inputs=np.zeros((1, n)), cost=0.0, solve_time=0.0, solver="none", attempts=(),
                       torques=np.zeros((1, n)), input_kind="acceleration", state_derivatives=np.zeros((4, n)))
    config = FeedbackConfig(state_weights=(10.0, 10.0, 1.0, 1.0), input_weight=0.1)
    schedule = swing_up_feedback(PendubotDynamics(TRUE), plan, config)
    assert schedule.gains.shape == (schedule.times.size, 1, 4)
    assert np.allclose(schedule.gains, schedule.goal_gain[None], rtol=1e-4, atol=1e-6)
    again = FeedbackSchedule.from_arrays(pickle.loads(pickle.dumps(schedule.to_arrays())))
    assert np.array_equal(again.gains, schedule.gains)


def test_cost_values_against_hand_computed_integrals():
    # constant torque 2 N·m and shoulder velocity 3 rad/s over T = 4 s (N = 5 knots, h = 1 s)
    n, h, tau, v = 5, 1.0, 2.0, 3.0
    X = np.zeros((n, 4))
    X[:, 2], X[:, 3] = v, -1.0
    taus, dtau = np.full(n, tau), np.zeros((n, 5))
    T = (n - 1) * h
    assert plan_cost(PlannerCost.EFFORT, h, X, taus, dtau, 0.5, 0.0, 1e-9)[0] == pytest.approx(tau**2 * T + 0.5 * T)
    assert plan_cost(PlannerCost.ENERGY, h, X, taus, dtau, 0.0, 0.0, 1e-9)[0] == pytest.approx(tau * v * T, rel=1e-6)
    assert plan_cost(PlannerCost.MIN_TIME, h, X, taus, dtau, 9.0, 0.01, 1e-9)[0] == pytest.approx(T + 0.01 * 16)
    criteria = {"swingup_time": T, "energy": tau * v * T, "tau_cost": tau**2 * T, "tau_smoothness": 0.0,
                "velocity_cost": (v**2 + 1.0) * T}
    score = np.mean([np.tanh(np.pi * criteria[k] / LEADERBOARD_V2[k]) for k in criteria])
    assert plan_cost(PlannerCost.LEADERBOARD, h, X, taus, dtau, 0.0, 0.0, 1e-9)[0] == pytest.approx(score, rel=1e-5)
    # a ramp Δτ = 1 per knot at rest: trapezoidal ∫τ² = 0/2 + 1 + 4 + 9 + 16/2 = 22; RMS of the 2-ms torque steps over
    # the 10-s record = 0.002·√(Σ Δτ² / (h·10)) = 0.002·√0.4; no velocity, no power
    ramp = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    expected = np.tanh(np.pi * 0.002 * math.sqrt(0.4) / 0.1) / 5
    zero = np.zeros((n, 4))
    assert plan_cost(PlannerCost.LEADERBOARD, h, zero, ramp, dtau, 0.0, 0.0, 1e-9)[0] == pytest.approx(
        expected + np.tanh(np.pi * T / 20.0) / 5 + np.tanh(np.pi * 22.0 / 20.0) / 5, rel=1e-5)


def test_min_time_plan_is_not_longer_than_the_effort_plan():
    dynamics = PendubotDynamics(PendubotParameters.dfki_c0())
    base = SwingUpConfig(input_kind="acceleration", min_duration=1.0, num_starts=2, seed=0)
    effort = SwingUpPlanner(dynamics, base).plan()
    fastest = SwingUpPlanner(dynamics, replace(base, cost="min_time")).plan(effort)
    assert fastest.cost_kind == "min_time"
    assert fastest.duration <= effort.duration + 1e-6


def test_bad_input_kind_and_residual_are_rejected():
    with pytest.raises(ValueError, match="input_kind"):
        SwingUpConfig(input_kind="jerk")
    with pytest.raises(ValueError, match="actuated_residual"):
        PendubotDynamics(TRUE, actuated_residual="gp")
    with pytest.raises(ValueError, match="previous"):
        SwingUpPlanner(PendubotDynamics(TRUE)).plan(previous="plan")
