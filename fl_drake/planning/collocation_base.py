"""What every swing-up transcription shares: the plan vector z, its bounds, the torque-bound points and the cost.

A plan is the vector z = (h, x_0, u_0, x_1, u_1, …, x_N−1, u_N−1) (1 + 5N values, physical units): one time step h
shared by the N − 1 intervals (T = (N − 1) h), knot states x_k = (q1, q2, q̇1, q̇2) and knot inputs u_k (torque
[N·m] or q̈_a [rad/s²], ``SwingUpConfig.input_kind``). :class:`CollocationProgram` holds what only depends on the
problem -- the variable bounds and scales, the interior torque-bound points, the cached evaluation of the knot
dynamics and torques, the cost of :func:`~fl_drake.planning.costs.plan_cost` and the torque along the cubic-Hermite /
first-order-hold interpolation; the power of the ``energy`` and ``leaderboard`` costs is that of the model's
actuated joint, q̇_a τ -- so that the fast transcription
(:class:`~fl_drake.planning.transcription.HermiteSimpsonTranscription`) and Drake's
(:class:`~fl_drake.planning.drake_transcription.DrakeCollocationTranscription`) pose the same problem and differ
only in how the dynamics are transcribed and differentiated.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from types import SimpleNamespace

import numpy as np

from fl_drake.choices import InputKind
from fl_drake.planning import hermite_simpson as hs
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.costs import effort_price, plan_cost, variance_penalty
from fl_drake.planning.pendubot_derivatives import (
    pfl_dynamics_and_jacobians,
    pfl_torque_values,
    torque_dynamics_and_jacobians,
)
from fl_drake.planning.residual_dynamics import PendubotDynamics

__all__ = ["ACCELERATION_SCALE", "CollocationProgram"]

ACCELERATION_SCALE = 20.0
"""Scale of q̈_a decision values [rad/s²] (SNOPT sees every variable divided by its scale)."""
_ACTUATED_FIRST = np.array([0, 1, 3, 2, 4])
"""Column order of (x_k, u_k) with the elbow velocity where the costs read the actuated one (an involution)."""


class CollocationProgram(ABC):
    """Base of the swing-up transcriptions: plan vector, bounds, torque-bound points, cost, torque profile.

    Subclasses build the ``MathematicalProgram`` ``prog`` and implement ``_transcribe`` (what :meth:`evaluate` adds
    to the knot quantities, and the PFL torques at the knots and interior points), ``program_vector(z)`` and
    ``solution(result)``.

    Parameters
    ----------
    dynamics : PendubotDynamics
        Planning model (nominal + optional ε_u, ε_a).
    config : SwingUpConfig
        Knots, bounds, input kind, torque sub-points and cost.
    torque_bound : float
        Bound on |τ| [N·m] (already reduced by the margin), > 0.
    torque_points : tuple[numpy.ndarray, numpy.ndarray], optional
        Interior points (interval indices k_p (P,), normalised times s_p ∈ [0, 1] (P,)) where |τ| is bounded in
        addition to the knots (acceleration input only; ignored for a torque input); default:
        ``config.interior_torque_samples`` points s = j/(S + 1) in every interval.

    Attributes
    ----------
    torque_points : tuple[numpy.ndarray, numpy.ndarray]
        The interior torque-bound points (k_p (P,), s_p (P,)) of this program.
    num_evaluations : int
        Evaluations computed (cache misses of :meth:`evaluate`), for benchmarks.
    """

    def __init__(self, dynamics: PendubotDynamics, config: SwingUpConfig, torque_bound: float,
                 torque_points: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self._dynamics, self._config, self._bound = dynamics, config, float(torque_bound)
        n = config.num_knots
        self._n = n
        self._acceleration = config.input_kind == InputKind.ACCELERATION
        if torque_points is None:
            S = config.interior_torque_samples
            torque_points = (np.repeat(np.arange(n - 1), S), np.tile(np.arange(1, S + 1) / (S + 1), n - 1))
        k, s = (np.asarray(a).ravel() for a in torque_points)
        if not self._acceleration:
            k, s = k[:0], s[:0]
        if k.shape != s.shape or np.any((k < 0) | (k > n - 2)) or np.any((s < 0.0) | (s > 1.0)):
            raise ValueError(f"torque_points: expected interval indices in [0, {n - 2}] and times in [0, 1] of "
                             f"equal length, received {k.size} and {s.size} values")
        self.torque_points = (k.astype(int), s.astype(float))
        self._lower, self._upper = self._variable_bounds()
        self._u_scale = ACCELERATION_SCALE if self._acceleration else self._bound
        self._v_scale = config.velocity_bound / 4.0
        self._zscale = self._variable_scales()
        self._key: bytes | None = None
        self._cache: SimpleNamespace | None = None
        self.num_evaluations = 0

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (1 + 5N,) of z: duration, positions, velocities, boundary states, torque input."""
        cfg, n = self._config, self._n
        knot_lower = np.array([-cfg.position_bound] * 2 + [-cfg.velocity_bound] * 2 + [-np.inf])
        if not self._acceleration:
            knot_lower[4] = -self._bound
        lower = np.tile(knot_lower, (n, 1))
        upper = -lower
        lower[0, :4] = upper[0, :4] = cfg.x_start
        lower[-1, :4] = upper[-1, :4] = cfg.x_goal
        lo = np.r_[cfg.min_duration / (n - 1), lower.ravel()]
        hi = np.r_[cfg.max_duration / (n - 1), upper.ravel()]
        return lo, hi

    def _variable_scales(self) -> np.ndarray:
        """Typical magnitudes D (1 + 5N,) of z: h_max, 1 rad, velocity_bound/4, 20 rad/s² or the torque bound."""
        v, u = self._v_scale, self._u_scale
        return np.r_[self._config.max_duration / (self._n - 1), np.tile([1.0, 1.0, v, v, u], self._n)]

    def split(self, z: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(h, X (N, 4), U (N,)) of a decision vector ``z`` (1 + 5N,).

        Parameters
        ----------
        z : numpy.ndarray
            Decision values.
        """
        W = np.asarray(z, dtype=float)[1:].reshape(self._n, 5)
        return float(z[0]), W[:, :4], W[:, 4]

    def join(self, h: float, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Decision vector (1 + 5N,) of a time step, knot states (N, 4) and knot inputs (N,).

        Parameters
        ----------
        h : float
            Time step [s].
        X : numpy.ndarray
            (N, 4) states.
        U : numpy.ndarray
            (N,) inputs.
        """
        return np.r_[float(h), np.column_stack([X, np.asarray(U, dtype=float).ravel()]).ravel()]

    def clip_to_bounds(self, z: np.ndarray) -> np.ndarray:
        """``z`` clipped into the variable bounds (boundary states set exactly).

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.
        """
        return np.clip(z, self._lower, self._upper)

    def evaluate(self, z: np.ndarray) -> SimpleNamespace:
        """Every quantity of the program at ``z`` (cached for the last ``z``).

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.

        Returns
        -------
        types.SimpleNamespace
            ``h, X, U``; knot derivatives ``F`` (N, 4) of the planning model; knot torques ``tau`` (N,) and
            ``tau_jacobian`` (N, 5) = ∂τ_k/∂(x_k, u_k); interior torques ``tau_sub`` (P,) at :attr:`torque_points`
            and their Jacobian ``tau_sub_jacobian`` (P, 11) local to the interval (h, x_k, u_k, x_k+1, u_k+1); and
            what the transcription adds (the fast one: ``defects`` (N−1, 4), ``defect_jacobian`` (N−1, 4, 11,
            local)).
        """
        z = np.ascontiguousarray(z, dtype=float)
        key = z.tobytes()
        if key == self._key:
            return self._cache
        self.num_evaluations += 1
        h, X, U = self.split(z)
        F, Fx, Fu = self._knot_dynamics(X, U)
        out = SimpleNamespace(h=h, X=X, U=U, F=F)
        torques = self._transcribe(out, Fx, Fu)
        n = self._n
        if torques is None:
            out.tau = U.copy()
            out.tau_jacobian = np.zeros((n, 5))
            out.tau_jacobian[:, 4] = 1.0
            out.tau_sub, out.tau_sub_jacobian = np.zeros(0), np.zeros((0, hs.LOCAL_SIZE))
        else:
            (tau, tx, tu), dXP, dUP = torques
            out.tau, out.tau_jacobian = tau[:n], np.column_stack([tx[:n], tu[:n]])
            out.tau_sub = tau[n:]
            out.tau_sub_jacobian = np.einsum("pi,pik->pk", tx[n:], dXP) + tu[n:, None] * dUP
        self._key, self._cache = key, out
        return out

    def _knot_dynamics(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State derivatives (m, 4) of the planning model at states X (m, 4) and inputs U (m,) (torque or q̈_a),
        with their Jacobians ∂F/∂x (m, 4, 4) and ∂F/∂u (m, 4)."""
        dynamics = pfl_dynamics_and_jacobians if self._acceleration else torque_dynamics_and_jacobians
        return dynamics(self._dynamics, X, U)

    @abstractmethod
    def _transcribe(self, e: SimpleNamespace, Fx: np.ndarray, Fu: np.ndarray) -> tuple | None:
        """Add the transcription's own quantities to ``e`` (``h, X, U, F`` of :meth:`evaluate`, knot Jacobians
        ``Fx``, ``Fu``) and return, for an acceleration input, the PFL torque evaluation ``(tau, ∂τ/∂x, ∂τ/∂u)`` of
        the N knots followed by the P interior points at :attr:`torque_points`, with the local Jacobians ``dXP``
        (P, 4, 11), ``dUP`` (P, 11) of those points; None for a torque input (τ = u)."""

    @abstractmethod
    def program_vector(self, z: np.ndarray) -> np.ndarray:
        """The program's decision vector (order of ``prog.decision_variables()``) for a plan ``z``, e.g. as an
        initial guess.

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values (physical units).
        """

    @abstractmethod
    def solution(self, result) -> np.ndarray:
        """The plan z (1 + 5N,) (physical units) of a ``MathematicalProgramResult`` of ``prog``.

        Parameters
        ----------
        result : MathematicalProgramResult
            A result of solving ``prog``.
        """

    def torque_profile(self, z: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
        """Torque the plan ``z`` needs every ``step`` along its cubic-Hermite / first-order-hold interpolation.

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.
        step : float
            Sample spacing [s].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            Times (m,) [s] from 0 to T and torques (m,) [N·m].
        """
        e = self.evaluate(z)
        times = np.arange(0.0, (self._n - 1) * e.h + 0.5 * step, step)
        XS, US = hs.hermite_values(e.h, e.X, e.U, e.F, times)
        if not self._acceleration:
            return times, US
        return times, pfl_torque_values(self._dynamics, XS, US)

    def cost_value_and_gradient(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost at ``z`` and its gradient (1 + 5N,).

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.
        """
        e = self.evaluate(z)
        cfg = self._config
        if self._dynamics.actuated_joint == 0:
            value, dh, dW = plan_cost(cfg.cost, e.h, e.X, e.tau, e.tau_jacobian, cfg.time_weight,
                                      cfg.effort_regularization, cfg.power_smoothing)
        else:  # the costs read the actuated velocity (power q̇_a τ) in column 2: swap q̇1, q̇2 in and out
            swap = _ACTUATED_FIRST
            value, dh, dW = plan_cost(cfg.cost, e.h, e.X[:, swap[:4]], e.tau, e.tau_jacobian[:, swap],
                                      cfg.time_weight, cfg.effort_regularization, cfg.power_smoothing)
            dW = dW[:, swap]
        gp = self._dynamics.residual
        if cfg.residual_variance_weight > 0.0 and self._acceleration and gp is not None and gp.n_samples:
            ratio, dratio = gp.variance_ratio_with_gradient(np.column_stack([e.X, e.U]))
            weight = cfg.residual_variance_weight * effort_price(cfg.cost, cfg.effort_regularization)
            pv, ph, pW = variance_penalty(e.h, ratio, dratio, weight)
            value, dh, dW = value + pv, dh + ph, dW + pW
        return value, np.r_[dh, dW.ravel()]
