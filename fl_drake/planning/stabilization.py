"""Feedback for executing a swing-up plan under collocated PFL: time-varying LQR along the plan, LQR at the goal.

Under an exact PFL the closed loop is ẋ = f(x, u) with q̈_a = u and q̈_u = q̈_u^pred(q, q̇, u) + ε_u
(:meth:`~fl_drake.planning.residual_dynamics.PendubotDynamics.pfl_state_derivative`). Linearising along the plan
(x_d(t), u_d(t) = planned q̈_a: the plan's input, or M̄⁻¹(τ_d − n̄) for a torque plan) gives A(t), B(t); the
Riccati equation −Ṡ = Q + SA + AᵀS − S B R⁻¹ Bᵀ S is integrated backward from S(T) = S_goal (the goal LQR's
cost-to-go), and K(t) = R⁻¹ Bᵀ S(t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator
from scipy.integrate import solve_ivp

from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.swing_up import SwingUpPlan

__all__ = ["FeedbackConfig", "FeedbackSchedule", "swing_up_feedback"]


@dataclass(frozen=True)
class FeedbackConfig:
    """Weights of the swing-up feedback.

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
    """

    state_weights: tuple[float, float, float, float] = (50.0, 50.0, 1.0, 1.0)
    input_weight: float = 0.1
    goal_state_weights: tuple[float, float, float, float] = (10.0, 10.0, 1.0, 1.0)
    goal_input_weight: float = 0.1
    sample_period: float = 0.005

    def __post_init__(self) -> None:
        for name in ("state_weights", "goal_state_weights"):
            value = getattr(self, name)
            if len(value) != 4 or not all(math.isfinite(v) and v > 0 for v in value):
                raise ValueError(f"FeedbackConfig.{name}: expected 4 finite values > 0, received {value!r}")
        for name in ("input_weight", "goal_input_weight", "sample_period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FeedbackConfig.{name}: expected a finite value > 0, received {value!r}")


@dataclass(frozen=True)
class FeedbackSchedule:
    """Sampled plan and gains for :class:`~fl_drake.systems.trajectory_stabilizer.TrajectoryStabilizer`.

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


def swing_up_feedback(
    dynamics: PendubotDynamics, plan: SwingUpPlan, config: FeedbackConfig | None = None
) -> FeedbackSchedule:
    """Time-varying LQR gains along ``plan`` and the goal LQR, on the PFL closed loop of ``dynamics``.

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
    Q = np.diag(config.state_weights)
    R_inv = 1.0 / config.input_weight

    def reference(t: float) -> tuple[np.ndarray, float, float]:
        x = np.asarray(plan.state_trajectory.value(t)).ravel()
        w = float(plan.input_trajectory.value(t)[0, 0])
        if plan.input_kind == "acceleration":
            return x, w, float(dynamics.pfl_torque(x, w))
        return x, float(dynamics.actuated_acceleration(x, w)), w

    def riccati(t: float, s: np.ndarray) -> np.ndarray:
        S = s.reshape(4, 4)
        x, u, _ = reference(t)
        A, B = dynamics.pfl_linearization(x, u)
        SB = S @ B
        dS = -(Q + S @ A + A.T @ S - R_inv * SB @ SB.T)
        return dS.ravel()

    solution = solve_ivp(riccati, (T, 0.0), S_goal.ravel(), dense_output=True, rtol=1e-6, atol=1e-8)
    if not solution.success:
        raise ValueError(f"plan: the Riccati equation along it could not be integrated ({solution.message})")
    num = max(int(math.ceil(T / config.sample_period)), 1) + 1
    times = np.linspace(0.0, T, num)
    states, commands, torques, gains = [], [], [], []
    for t in times:
        x, u, tau = reference(t)
        _, B = dynamics.pfl_linearization(x, u)
        S = solution.sol(t).reshape(4, 4)
        S = 0.5 * (S + S.T)
        states.append(x)
        commands.append([u])
        torques.append([tau])
        gains.append(R_inv * B.T @ S)
    return FeedbackSchedule(
        times=times,
        states=np.array(states),
        commands=np.array(commands),
        torques=np.array(torques),
        gains=np.array(gains),
        goal_state=goal,
        goal_gain=np.asarray(K_goal),
    )
