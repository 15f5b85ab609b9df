"""Feedback for executing a swing-up plan under collocated PFL: time-varying LQR along the plan, LQR at the goal.

Under an exact PFL the closed loop is ẋ = f(x, u) with q̈_a = u and q̈_u = q̈_u^pred(q, q̇, u) + ε_u
(:meth:`~fl_drake.planning.residual_dynamics.PendubotDynamics.pfl_state_derivative`). Linearising along the plan
(x_d(t), u_d(t) = planned q̈_a: the plan's input, or M̄⁻¹(τ_d − n̄) for a torque plan) gives A(t), B(t); Drake's
``FiniteHorizonLinearQuadraticRegulator`` integrates the Riccati equation −Ṡ = Q + SA + AᵀS − S B R⁻¹ Bᵀ S
backward from S(T) = S_goal (the goal LQR's cost-to-go) and returns K(t) = R⁻¹ Bᵀ S(t), sampled here into the
schedule's arrays.

Drake is given the linearisation, not the nonlinear model: A(t), B(t) are computed in one vectorised call
(:func:`~fl_drake.planning.pendubot_derivatives.pfl_dynamics_and_jacobians`, analytic, GP gradients included) on a
grid of half the schedule's sample period and enter a C++ ``TrajectoryLinearSystem`` (first-order holds of A and
B), so Drake's Riccati integration never calls Python. The nonlinear route -- the same regulator on
:class:`~fl_drake.planning.residual_dynamics.PendubotResidualDynamics_` with ``x0``, ``u0`` = the plan, Drake
linearising by AutoDiffXd -- gives the same gains (to 1.1e-4 of the largest) but every Riccati evaluation is a
Python AutoDiff call of the model (350–430 µs with a 300-point GP, whose gradient alone is ~120 µs): measured on a
4.5-s plan (2 shared cores, drake 1.51.1) 1.3 s with ``runge_kutta5`` at 1e-5 and 4.7 s with Drake's default
(``runge_kutta3`` at 1e-4, ~14,000 evaluations), against 0.14 s on the linearisation.

Build time and accuracy (measured on four swing-ups with 300-point GPs, default and DFKI robots, effort and
leaderboard costs, T = 3.4–6.3 s, largest gains 360–6200): Drake 0.14–0.33 s per schedule, the hand-written
``solve_ivp`` Riccati ODE it replaces 0.05–0.08 s. The Riccati equation is stiff along some plans; Drake's error
control is stricter than ``solve_ivp``'s at equal nominal tolerance, which is where the time goes (``runge_kutta5``
needed 570–1500 steps, RK45 about 500). Against a DOP853 reference (rtol 1e-10) both are within 1e-4 of the largest gain
(Drake at ``riccati_accuracy`` = 1e-5: 0.6–9e-5; the ODE: 4–8e-5), and they differ from each other by 0.8–1.0e-4 of
the largest gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.controllers import (
    FiniteHorizonLinearQuadraticRegulator,
    FiniteHorizonLinearQuadraticRegulatorOptions,
    LinearQuadraticRegulator,
)
from pydrake.systems.primitives import TrajectoryLinearSystem
from pydrake.trajectories import PiecewisePolynomial

from fl_drake import _validation as v
from fl_drake.choices import InputKind
from fl_drake.planning.pendubot_derivatives import pfl_dynamics_and_jacobians, pfl_torque_values
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.swing_up import SwingUpPlan

__all__ = ["FeedbackConfig", "FeedbackSchedule", "swing_up_feedback"]


@dataclass(frozen=True)
class FeedbackConfig:
    """Weights of the swing-up feedback (validated: wrong types or values raise ``ValueError`` naming the field).

    Parameters
    ----------
    state_weights : tuple[float, float, float, float]
        Diagonal of Q along the plan, for (q1, q2, q̇1, q̇2) errors; > 0.
    input_weight : float
        R along the plan [per (rad/s²)²]; > 0.
    goal_state_weights : tuple[float, float, float, float]
        Diagonal of Q of the goal LQR; > 0.
    goal_input_weight : float
        R of the goal LQR; > 0.
    sample_period : float
        Spacing of the gain schedule [s]; > 0.
    riccati_accuracy : float
        Accuracy of Drake's error-controlled ``runge_kutta5`` integration of the Riccati equation, in (0, 1)
        (1e-5: gains within ~1e-4 of the largest gain of a tight reference, see the module docstring).
    """

    state_weights: tuple[float, float, float, float] = (50.0, 50.0, 1.0, 1.0)
    input_weight: float = 0.1
    goal_state_weights: tuple[float, float, float, float] = (10.0, 10.0, 1.0, 1.0)
    goal_input_weight: float = 0.1
    sample_period: float = 0.005
    riccati_accuracy: float = 1e-5

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("state_weights", "goal_state_weights"):
            object.__setattr__(self, name, v.real_tuple(owner, name, getattr(self, name), 4, 0.0, low_open=True))
        for name in ("input_weight", "goal_input_weight"):
            object.__setattr__(self, name, v.positive(owner, name, getattr(self, name)))
        object.__setattr__(self, "sample_period", v.positive(owner, "sample_period", self.sample_period, unit="s"))
        object.__setattr__(self, "riccati_accuracy", v.real(owner, "riccati_accuracy", self.riccati_accuracy, 0.0, 1.0,
                                                            low_open=True, high_open=True))


@dataclass(frozen=True, eq=False)
class FeedbackSchedule:
    """Sampled plan and gains for :class:`~fl_drake.controller.trajectory_stabilizer.TrajectoryStabilizer` (numpy only).

    Attributes
    ----------
    times : numpy.ndarray
        (N,) [s].
    states : numpy.ndarray
        (N, 4) x_d.
    commands : numpy.ndarray
        (N, 1) u_d = planned q̈_a [rad/s²].
    torques : numpy.ndarray
        (N, 1) planned torque τ_d [N·m].
    gains : numpy.ndarray
        (N, 1, 4) K(t).
    goal_state : numpy.ndarray
        (4,).
    goal_gain : numpy.ndarray
        (1, 4) goal LQR gain.
    """

    times: np.ndarray
    states: np.ndarray
    commands: np.ndarray
    torques: np.ndarray
    gains: np.ndarray
    goal_state: np.ndarray
    goal_gain: np.ndarray

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every field by name (copies), for ``numpy.savez``."""
        return {f.name: np.array(getattr(self, f.name), dtype=float) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays) -> FeedbackSchedule:
        """Rebuild a schedule written by :meth:`to_arrays`.

        Parameters
        ----------
        arrays : Mapping[str, numpy.ndarray]
            One entry per field.
        """
        missing = [f.name for f in fields(cls) if f.name not in arrays]
        if missing:
            raise ValueError(f"arrays: expected entries {missing}, received keys {sorted(arrays)}")
        return cls(**{f.name: np.array(arrays[f.name], dtype=float) for f in fields(cls)})


def _reference(dynamics: PendubotDynamics, plan: SwingUpPlan, times: np.ndarray):
    """x_d (m, 4), u_d (m,) = planned q̈_a and τ_d (m,) of ``plan`` at ``times``."""
    states, inputs = plan.sample(times)
    if plan.input_kind == InputKind.ACCELERATION:
        return states, inputs, pfl_torque_values(dynamics, states, inputs)
    return states, np.asarray(dynamics.actuated_acceleration(states.T, inputs), dtype=float), inputs


def _linear_system(grid: np.ndarray, A_grid: np.ndarray, B_grid: np.ndarray) -> TrajectoryLinearSystem:
    """The continuous system ẋ = A(t) x + B(t) u (no outputs), A and B first-order holds of their grid values."""
    A = PiecewisePolynomial.FirstOrderHold(grid, list(A_grid))
    B = PiecewisePolynomial.FirstOrderHold(grid, [b[:, None] for b in B_grid])
    return TrajectoryLinearSystem(A, B, PiecewisePolynomial(np.zeros((0, 4))), PiecewisePolynomial(np.zeros((0, 1))))


def _time_varying_gains(system: TrajectoryLinearSystem, duration: float, config: FeedbackConfig,
                        S_final: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Drake's finite-horizon LQR of ``system`` on [0, duration] with S(T) = ``S_final``: K at ``times``, (m, 1, 4)."""
    options = FiniteHorizonLinearQuadraticRegulatorOptions()
    options.Qf = np.asarray(S_final)
    options.simulator_config = SimulatorConfig(integration_scheme="runge_kutta5", max_step_size=0.1,
                                               accuracy=config.riccati_accuracy, use_error_control=True)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, [0.0])
    try:
        result = FiniteHorizonLinearQuadraticRegulator(system, context, 0.0, duration, np.diag(config.state_weights),
                                                       np.array([[config.input_weight]]), options)
    except RuntimeError as error:
        raise ValueError(f"plan: the Riccati equation along it could not be integrated ({error})") from None
    gains = np.array([np.asarray(result.K.value(t)) for t in times]).reshape(-1, 1, 4)
    if not np.all(np.isfinite(gains)):
        raise ValueError("plan: the Riccati equation along it could not be integrated (non-finite gains)")
    return gains


def swing_up_feedback(
    dynamics: PendubotDynamics, plan: SwingUpPlan, config: FeedbackConfig | None = None
) -> FeedbackSchedule:
    """Time-varying LQR gains along ``plan`` (Drake's finite-horizon LQR) and the goal LQR, on the PFL closed loop of
    ``dynamics``.

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model the plan was made with (nominal + learned ε_u).
    plan : SwingUpPlan
        The plan to stabilise; its final knot state is the goal.
    config : FeedbackConfig, optional
        Weights; defaults to ``FeedbackConfig()``.

    Returns
    -------
    FeedbackSchedule
        Samples every ``config.sample_period`` (and at the plan's end).

    Raises
    ------
    ValueError
        If ``plan`` or ``config`` has the wrong type, or the Riccati equation along the plan cannot be integrated.
    """
    config = FeedbackConfig() if config is None else config
    if not isinstance(config, FeedbackConfig):
        raise ValueError(f"config: expected FeedbackConfig, received {type(config).__name__}")
    if not isinstance(plan, SwingUpPlan):
        raise ValueError(f"plan: expected SwingUpPlan, received {type(plan).__name__}")
    goal = plan.states[:, -1].copy()
    A_goal, B_goal = dynamics.pfl_linearization(goal, 0.0)
    K_goal, S_goal = LinearQuadraticRegulator(
        A_goal, B_goal, np.diag(config.goal_state_weights), np.array([[config.goal_input_weight]])
    )
    T = plan.duration
    num = max(int(math.ceil(T / config.sample_period)), 1) + 1
    times = np.linspace(0.0, T, num)
    grid = np.linspace(0.0, T, 2 * num - 1)
    x_grid, u_grid, _ = _reference(dynamics, plan, grid)
    _, A_grid, B_grid = pfl_dynamics_and_jacobians(dynamics, x_grid, u_grid)
    gains = _time_varying_gains(_linear_system(grid, A_grid, B_grid), T, config, S_goal, times)
    states, commands, torques = x_grid[::2], u_grid[::2], _reference(dynamics, plan, times)[2]
    return FeedbackSchedule(
        times=times,
        states=states,
        commands=commands[:, None],
        torques=torques[:, None],
        gains=gains,
        goal_state=goal,
        goal_gain=np.asarray(K_goal),
    )
