"""Drake where Drake has it: DirectCollocation as a cross-check of the fast transcription, Drake's TVLQR gains."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pydrake.planning import DirectCollocation
from pydrake.systems.controllers import LinearQuadraticRegulator
from pydrake.systems.primitives import FirstOrderTaylorApproximation
from scipy.integrate import solve_ivp

from fl_drake.choices import Transcription
from fl_drake.experiments._pendubot_defaults import default_planner
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig, ReplanningConfig
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup
from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters
from fl_drake.planning import FeedbackConfig, SwingUpConfig, SwingUpPlanner, swing_up_feedback
from fl_drake.planning import swing_up as swing_up_module
from fl_drake.planning.drake_transcription import DrakeCollocationTranscription
from fl_drake.planning.pendubot_derivatives import pfl_dynamics_and_jacobians, pfl_torque_values
from fl_drake.planning.residual_dynamics import PendubotDynamics, PendubotResidualDynamics
from fl_drake.planning.stabilization import _reference

FEASIBILITY = 1e-7
"""SNOPT's tolerance in these tests: it is relative to the size of the solution, and at the default 1e-6 the physical
defects of these plans reached 5e-6; at 1e-7 they stay below 1e-6 (measured 1e-8 to 7e-7)."""


def _gp(seed: int, scale: float) -> OnlineGaussianProcess:
    """A 100-point GP on (q, q̇, q̈_a) whose mean and gradient are of the order of the nominal terms."""
    rng = np.random.default_rng(seed)
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((2.0, 2.0, 10.0, 10.0, 50.0), 1.0),
                               GPConfig(capacity=100))
    X = rng.uniform(-4.0, 4.0, size=(100, 5))
    gp.add_batch(X, scale * np.cos(X[:, :1]) + 0.01 * scale * X[:, 4:5])
    return gp


def _dynamics(params: PendubotParameters) -> PendubotDynamics:
    """Nominal model with a non-empty ε_u (0.5 rad/s²) and ε_a (10 % of the torque limit)."""
    return PendubotDynamics(params, _gp(2, 0.5), _gp(3, 0.1 * params.torque_limit))


# rest-to-rest moves with one optimum (cold solves of both transcriptions from the same seeded guess meet); the torque
# bound is active in "acceleration_torque_bound" (the sampled |τ| reaches 1.0014× the bound between bound points)
PROBLEMS = {
    "torque_effort": (PendubotParameters(), {"input_kind": "torque", "x_goal": (0.6, 0.0, 0.0, 0.0),
                                             "min_duration": 1.0, "max_duration": 3.0}),
    "acceleration_torque_bound": (PendubotParameters(), {"input_kind": "acceleration", "x_goal": (0.8, -0.4, 0.0, 0.0),
                                                         "min_duration": 0.5, "max_duration": 3.0,
                                                         "torque_limit": 1.5}),
    "dfki_acceleration": (PendubotParameters.dfki_c0(), {"input_kind": "acceleration",
                                                         "x_goal": (-0.5, 0.4, 0.0, 0.0), "min_duration": 1.0,
                                                         "max_duration": 3.0}),
    "torque_leaderboard": (PendubotParameters(), {"input_kind": "torque", "x_goal": (1.0, 0.0, 0.0, 0.0),
                                                  "min_duration": 1.0, "max_duration": 4.0, "cost": "leaderboard"}),
}


def _violation(dynamics: PendubotDynamics, config: SwingUpConfig, plan, bound: float) -> float:
    """Largest violation, in physical units, of the problem's constraints by ``plan``, computed independently of
    both transcriptions: Drake's Hermite–Simpson midpoint defects written out with the scalar model, boundary states,
    duration, position/velocity bounds and |τ| ≤ bound at the knots and the plan's torque-bound points."""
    acceleration = config.input_kind == "acceleration"
    f = dynamics.pfl_state_derivative if acceleration else dynamics.state_derivative
    h, X, U = plan.times[1], plan.states, plan.inputs[0]
    F = [np.asarray(f(X[:, k], U[k]), dtype=float) for k in range(X.shape[1])]
    worst = 0.0
    for k in range(X.shape[1] - 1):
        xc = 0.5 * (X[:, k] + X[:, k + 1]) + h / 8.0 * (F[k] - F[k + 1])
        xdot_c = -1.5 * (X[:, k] - X[:, k + 1]) / h - 0.25 * (F[k] + F[k + 1])
        worst = max(worst, np.abs(xdot_c - np.asarray(f(xc, 0.5 * (U[k] + U[k + 1])), dtype=float)).max())
    worst = max(worst, np.abs(X[:, 0] - config.x_start).max(), np.abs(X[:, -1] - config.x_goal).max(),
                config.min_duration - plan.duration, plan.duration - config.max_duration,
                np.abs(X[:2]).max() - config.position_bound, np.abs(X[2:]).max() - config.velocity_bound)
    torque = plan.torques[0]
    if acceleration:
        assert np.allclose(torque, pfl_torque_values(dynamics, X.T, U), atol=1e-9)
        k, s = plan.bound_points
        states, inputs = plan.sample((k + s) * h)
        torque = np.r_[torque, pfl_torque_values(dynamics, states, inputs)]
    return max(worst, np.abs(torque).max() - bound, 0.0)


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_both_transcriptions_succeed_and_reach_the_same_cost(name):
    params, options = PROBLEMS[name]
    dynamics = _dynamics(params)
    plans = {}
    for transcription in Transcription:
        config = SwingUpConfig(num_knots=21, num_starts=1, max_starts=2, seed=0, feasibility_tolerance=FEASIBILITY,
                               transcription=transcription, **options)
        planner = SwingUpPlanner(dynamics, config)
        plan = planner.plan()
        assert all(a.success and "kSolutionFound" in a.status for a in plan.attempts), plan.attempts
        assert _violation(dynamics, config, plan, planner.planned_torque_limit) <= 1e-6
        plans[transcription] = plan
    program = planner.transcription
    assert isinstance(program, DrakeCollocationTranscription) and isinstance(program.collocation, DirectCollocation)
    # the same optimum: costs within 1 % was asked for; they agree to 1e-7 here (and the violation check above is
    # what fails when Drake's program misses ε_u or the torque bound: those shift the cost by only 0.07-1.8 %)
    fast, drake = plans[Transcription.FAST], plans[Transcription.DRAKE]
    assert drake.cost == pytest.approx(fast.cost, rel=1e-4)
    assert drake.duration == pytest.approx(fast.duration, rel=1e-3)
    assert np.abs(drake.states - fast.states).max() < 0.02  # measured up to 4.4e-3: the cost is flat near the optimum


@pytest.fixture(scope="module")
def swing_up():
    """A swing-up of the default robot with ε_u and ε_a (fast transcription, 21 knots)."""
    dynamics = _dynamics(PendubotParameters())
    config = SwingUpConfig(input_kind="acceleration", num_knots=21, num_starts=1, max_duration=8.0, seed=0,
                           feasibility_tolerance=FEASIBILITY)
    return dynamics, config, SwingUpPlanner(dynamics, config).plan()


def test_drake_program_keeps_the_swing_up_optimum_of_the_fast_one(swing_up):
    # on the swing-up, cold solves of the two transcriptions end in different local optima (costs 5-120 % apart on
    # seeds 0-2); started from the fast optimum, SNOPT on Drake's program stays there: same problem, same optimum
    dynamics, config, fast = swing_up
    drake = SwingUpPlanner(dynamics, replace(config, transcription="drake")).plan(fast)
    assert drake.attempts[0].kind == "warm" and drake.attempts[0].success
    assert drake.cost == pytest.approx(fast.cost, rel=1e-3)
    assert np.abs(drake.states - fast.states).max() < 1e-3
    assert _violation(dynamics, config, drake, (1.0 - config.torque_margin) * dynamics.params.torque_limit) <= 1e-6


def _ode_gains(dynamics: PendubotDynamics, plan, config: FeedbackConfig, times: np.ndarray, S_goal: np.ndarray):
    """The hand-written Riccati ODE this project used before Drake's regulator: A, B on a grid of half the sample
    period, interpolated linearly, ``solve_ivp`` (RK45, rtol 1e-6) backward from S_goal; K = R⁻¹ Bᵀ S."""
    grid = np.linspace(0.0, plan.duration, 2 * times.size - 1)
    x_grid, u_grid, _ = _reference(dynamics, plan, grid)
    _, A_grid, B_grid = pfl_dynamics_and_jacobians(dynamics, x_grid, u_grid)
    Q, r = np.diag(config.state_weights), config.input_weight
    spacing = grid[1]

    def riccati(t, s):
        position = min(max(t / spacing, 0.0), grid.size - 1.0)
        i = min(int(position), grid.size - 2)
        w = position - i
        A = (1.0 - w) * A_grid[i] + w * A_grid[i + 1]
        B = ((1.0 - w) * B_grid[i] + w * B_grid[i + 1])[:, None]
        S = s.reshape(4, 4)
        return (-(Q + S @ A + A.T @ S - S @ B @ B.T @ S / r)).ravel()

    solution = solve_ivp(riccati, (plan.duration, 0.0), S_goal.ravel(), dense_output=True, rtol=1e-6, atol=1e-8)
    S = solution.sol(times).T.reshape(-1, 4, 4)
    return np.einsum("ni,nij->nj", B_grid[::2], 0.5 * (S + np.transpose(S, (0, 2, 1))))[:, None, :] / r


def test_drake_tvlqr_gains_match_the_riccati_ode(swing_up):
    dynamics, _, plan = swing_up
    config = FeedbackConfig()
    schedule = swing_up_feedback(dynamics, plan, config)
    num = math.ceil(plan.duration / config.sample_period) + 1
    assert schedule.times.shape == (num,) and schedule.gains.shape == (num, 1, 4)
    assert schedule.states.shape == (num, 4) and schedule.commands.shape == (num, 1)
    # the linearisation Drake's regulator integrates is the model's own: Drake's Taylor expansion of the continuous
    # system at the plan's points (AutoDiff through the scalar model) gives the same A(t), B(t)
    system = PendubotResidualDynamics(dynamics, "acceleration")
    context = system.CreateDefaultContext()
    _, A_grid, B_grid = pfl_dynamics_and_jacobians(dynamics, schedule.states, schedule.commands[:, 0])
    for i in np.linspace(0, num - 1, 7).astype(int):
        context.SetContinuousState(schedule.states[i])
        system.get_input_port().FixValue(context, schedule.commands[i])
        taylor = FirstOrderTaylorApproximation(system, context)
        assert np.allclose(taylor.A(), A_grid[i], atol=1e-9) and np.allclose(taylor.B()[:, 0], B_grid[i], atol=1e-9)
    # each method's gains are within ~1e-4 of the largest gain of a DOP853 reference (rtol 1e-10), measured on four
    # swing-ups: 0.6-9e-5 (Drake, runge_kutta5 at 1e-5) and 4-8e-5 (this ODE); 1e-3 leaves a 10x margin
    A, B = dynamics.pfl_linearization(plan.states[:, -1], 0.0)
    K_goal, S_goal = LinearQuadraticRegulator(A, B, np.diag(config.goal_state_weights),
                                              np.array([[config.goal_input_weight]]))
    assert np.allclose(schedule.goal_gain, K_goal, atol=1e-12)
    ode = _ode_gains(dynamics, plan, config, schedule.times, np.asarray(S_goal))
    norm = np.linalg.norm(ode[:, 0], axis=1)
    difference = np.linalg.norm((schedule.gains - ode)[:, 0], axis=1)
    assert difference.max() <= 1e-3 * norm.max()
    assert norm.max() > 50.0  # a schedule with real gains, not a trivially small one


def test_learning_run_with_drakes_transcription_swings_up(monkeypatch):
    # the smallest settings that still swing up: 21 knots, one cold start, the effort cost alone, no shorter horizon
    # first. Seed 2 (30 % mismatch): the first trial fails, the second -- planned by Drake's program on the model with
    # the ε_u learned from the first -- succeeds (seeds 0, 1, 3 succeed at once)
    residual_samples = []

    class Spy(DrakeCollocationTranscription):
        def __init__(self, dynamics, *args, **kwargs):
            super().__init__(dynamics, *args, **kwargs)
            residual_samples.append(0 if dynamics.residual is None else dynamics.residual.n_samples)

    monkeypatch.setattr(swing_up_module, "DrakeCollocationTranscription", Spy)
    planner = replace(default_planner(), num_knots=21, num_starts=1, cold_starts_with_warm=0, cost="effort",
                      transcription="drake")
    config = PendubotSwingUpConfig(seed=2, max_iterations=3,
                                   planning=ReplanningConfig(planner=planner, seed_cost=None, horizons_s=()))
    result = run_pendubot_swingup(config)
    assert result.success, [it.summary() for it in result.iterations]
    assert result.config.planning.planner.transcription is Transcription.DRAKE
    assert residual_samples and max(residual_samples) > 0  # Drake planned with a learned, non-empty ε_u
    last = result.iterations[-1]
    assert last.outcome.reached_goal and last.outcome.balanced and last.benchmark_success
    assert np.all(np.abs(last.outcome.final_state_error[:2]) <= result.config.criteria.position_tolerance)


@pytest.mark.parametrize(("kwargs", "pattern"), [
    ({"transcription": "casadi"},
     r"SwingUpConfig\.transcription: expected one of \('fast', 'drake'\), received 'casadi'"),
    ({"transcription": 1}, r"SwingUpConfig\.transcription: expected one of"),
    ({"feasibility_tolerance": 0.0}, r"SwingUpConfig\.feasibility_tolerance: expected a finite number > 0"),
    ({"feasibility_tolerance": "1e-6"}, r"SwingUpConfig\.feasibility_tolerance: expected .*received '1e-6'"),
])
def test_bad_planner_settings_are_rejected(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        SwingUpConfig(**kwargs)


@pytest.mark.parametrize("value", [0.0, 1.0, "1e-5", math.nan])
def test_bad_riccati_accuracy_is_rejected(value):
    with pytest.raises(ValueError, match=r"FeedbackConfig\.riccati_accuracy: expected a finite number > 0 and < 1"):
        FeedbackConfig(riccati_accuracy=value)


def test_strings_become_the_transcription_enum():
    assert SwingUpConfig(transcription="drake").transcription is Transcription.DRAKE
    assert SwingUpConfig().transcription is Transcription.FAST
