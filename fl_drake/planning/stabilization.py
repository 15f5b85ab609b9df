"""Feedback for executing a swing-up plan under collocated PFL: time-varying LQR along the plan, LQR at the goal.

Under an exact PFL the closed loop is ẋ = f(x, u) with q̈_a = u and q̈_u = q̈_u^pred(q, q̇, u) + ε_u
(:meth:`~fl_drake.planning.residual_dynamics.PendubotDynamics.pfl_state_derivative`). Linearising along the plan
(x_d(t), u_d(t) = planned q̈_a: the plan's input, or M̄⁻¹(τ_d − n̄) for a torque plan) gives A(t), B(t); the
Riccati equation −Ṡ = Q + SA + AᵀS − S B R⁻¹ Bᵀ S is integrated backward from S(T) = S_goal (the goal LQR's
cost-to-go), and K(t) = R⁻¹ Bᵀ S(t).

A(t), B(t) are computed in one vectorised call (:func:`~fl_drake.planning.pendubot_derivatives.
pfl_dynamics_and_jacobians`, analytic, GP gradients included) on a grid of half the schedule's sample period and
interpolated linearly inside the adaptive Riccati integration, so the integrator never calls the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator
from scipy.integrate import solve_ivp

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
    """

    state_weights: tuple[float, float, float, float] = (50.0, 50.0, 1.0, 1.0)
    input_weight: float = 0.1
    goal_state_weights: tuple[float, float, float, float] = (10.0, 10.0, 1.0, 1.0)
    goal_input_weight: float = 0.1
    sample_period: float = 0.005

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("state_weights", "goal_state_weights"):
            object.__setattr__(self, name, v.real_tuple(owner, name, getattr(self, name), 4, 0.0, low_open=True))
        for name in ("input_weight", "goal_input_weight"):
            object.__setattr__(self, name, v.positive(owner, name, getattr(self, name)))
        object.__setattr__(self, "sample_period", v.positive(owner, "sample_period", self.sample_period, unit="s"))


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
    num = max(int(math.ceil(T / config.sample_period)), 1) + 1
    times = np.linspace(0.0, T, num)
    grid = np.linspace(0.0, T, 2 * num - 1)
    x_grid, u_grid, _ = _reference(dynamics, plan, grid)
    _, A_grid, B_grid = pfl_dynamics_and_jacobians(dynamics, x_grid, u_grid)
    spacing = grid[1] - grid[0]

    def riccati(t: float, s: np.ndarray) -> np.ndarray:
        position = min(max(t / spacing, 0.0), grid.size - 1.0)
        i = min(int(position), grid.size - 2)
        w = position - i
        A = (1.0 - w) * A_grid[i] + w * A_grid[i + 1]
        B = ((1.0 - w) * B_grid[i] + w * B_grid[i + 1])[:, None]
        S = s.reshape(4, 4)
        SB = S @ B
        return (-(Q + S @ A + A.T @ S - R_inv * SB @ SB.T)).ravel()

    solution = solve_ivp(riccati, (T, 0.0), np.asarray(S_goal).ravel(), dense_output=True, rtol=1e-6, atol=1e-8)
    if not solution.success:
        raise ValueError(f"plan: the Riccati equation along it could not be integrated ({solution.message})")
    states, commands, torques = x_grid[::2], u_grid[::2], _reference(dynamics, plan, times)[2]
    S = solution.sol(times).T.reshape(-1, 4, 4)
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    gains = R_inv * np.einsum("ni,nij->nj", B_grid[::2], S)[:, None, :]
    return FeedbackSchedule(
        times=times,
        states=states,
        commands=commands[:, None],
        torques=torques[:, None],
        gains=gains,
        goal_state=goal,
        goal_gain=np.asarray(K_goal),
    )
