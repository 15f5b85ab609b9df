"""The swing-up program transcribed by Drake's ``DirectCollocation``: the cross-check of the fast transcription.

Same problem as :class:`~fl_drake.planning.transcription.HermiteSimpsonTranscription` (same model with the learned
ε_u and ε_a, same cost, bounds and torque-bound points, all from :class:`~fl_drake.planning.collocation_base.
CollocationProgram`), but the dynamics defects are Drake's: ``DirectCollocation`` on the continuous system
:class:`~fl_drake.planning.residual_dynamics.PendubotResidualDynamics_` (torque input, or q̈_a under an exact PFL for
``input_kind="acceleration"``), whose AutoDiffXd evaluation goes through the scalar model
:class:`~fl_drake.planning.residual_dynamics.PendubotDynamics` (GP residual with its analytic gradient) -- an
implementation independent of the vectorised Jacobians of the fast transcription. ``DirectCollocation`` has one
time step per interval; ``AddEqualTimeIntervalsConstraints`` ties them, so the plan is the same z = (h, x_0, u_0,
…, x_N−1, u_N−1) (h = the first step). Added to Drake's program:

* one bounding box on z (the same bounds as the fast program: duration, |q|, |q̇|, boundary states, |τ| for a
  torque input);
* for an acceleration input, one vectorised Python constraint |τ| ≤ bound at the N knots and at the interior points
  of the cubic-Hermite / first-order-hold interpolation (rows divided by the bound), with its closed-form Jacobian;
* the cost of :func:`~fl_drake.planning.costs.plan_cost` as a Python cost with its analytic gradient;
* SNOPT variable scaling (``SetVariableScaling``) by the fast program's typical magnitudes.

Drake evaluates the system three times per interval (both knots and the midpoint), each a Python call with
AutoDiffXd: this program is slower per solver iteration than the fast one (see ``SwingUpConfig.transcription``).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.planning import DirectCollocation
from pydrake.solvers import PyFunctionConstraint

from fl_drake.planning import hermite_simpson as hs
from fl_drake.planning.collocation_base import CollocationProgram
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.pendubot_derivatives import pfl_torque_and_jacobians
from fl_drake.planning.residual_dynamics import PendubotDynamics, PendubotResidualDynamics

__all__ = ["DrakeCollocationTranscription"]


def _values_and_derivatives(w: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Values of a float or AutoDiffXd vector and, for AutoDiffXd, its derivative matrix (size, k)."""
    if w.dtype != object:
        return np.asarray(w, dtype=float), None
    return ExtractValue(w.reshape(-1, 1)).ravel(), ExtractGradient(w.reshape(-1, 1))


class DrakeCollocationTranscription(CollocationProgram):
    """The swing-up program with Drake's ``DirectCollocation`` defects (interface of the fast transcription).

    Parameters
    ----------
    dynamics, config, torque_bound, torque_points
        As for :class:`~fl_drake.planning.collocation_base.CollocationProgram`.

    Attributes
    ----------
    collocation : DirectCollocation
        Drake's transcription (it aliases :attr:`system`).
    system : PendubotResidualDynamics
        The continuous model ``collocation`` differentiates.
    prog : MathematicalProgram
        ``collocation.prog()`` with the bounds, torque constraint and cost added.
    variables : numpy.ndarray
        (1 + 5N,) program variables in the order of z (first time step, then x_k, u_k per knot), physical units.
    torque_points, num_evaluations
        As for :class:`~fl_drake.planning.collocation_base.CollocationProgram` (the evaluations of the torque rows
        and cost).
    """

    def __init__(self, dynamics: PendubotDynamics, config: SwingUpConfig, torque_bound: float,
                 torque_points: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        super().__init__(dynamics, config, torque_bound, torque_points)
        n = self._n
        self.system = PendubotResidualDynamics(dynamics, str(config.input_kind))
        self._context = self.system.CreateDefaultContext()
        self.collocation = DirectCollocation(self.system, self._context, n, config.min_duration / (n - 1),
                                             config.max_duration / (n - 1),
                                             self.system.get_input_port_of_model().get_index())
        self.collocation.AddEqualTimeIntervalsConstraints()
        self.prog = self.collocation.prog()
        dc = self.collocation
        knots = [np.r_[dc.state(k), dc.input(k)] for k in range(n)]
        self.variables = np.r_[dc.time_step(0), np.concatenate(knots)]
        self._steps = np.array([dc.time_step(k)[0] for k in range(n - 1)])
        self.prog.AddBoundingBoxConstraint(self._lower, self._upper, self.variables)
        for var, scale in zip(self.variables, self._zscale, strict=True):
            self.prog.SetVariableScaling(var, float(scale))
        for var in self._steps[1:]:
            self.prog.SetVariableScaling(var, float(self._zscale[0]))
        if self._acceleration:
            rows = n + self.torque_points[0].size
            constraint = PyFunctionConstraint(self.variables.size, self._torque_rows, -np.ones(rows), np.ones(rows),
                                              "torque_bound")
            constraint.SetGradientSparsityPattern(self._torque_pattern())
            self.prog.AddConstraint(constraint, self.variables)
        self.prog.AddCost(self._cost, self.variables, "swing_up_cost")
        all_variables = self.prog.decision_variables()
        self._size = all_variables.size
        self._order = np.asarray(self.prog.FindDecisionVariableIndices(self.variables))
        self._step_order = np.asarray(self.prog.FindDecisionVariableIndices(self._steps))

    def _torque_pattern(self) -> list[tuple[int, int]]:
        """(row, column) of the structurally non-zero Jacobian entries of :meth:`_torque_rows`."""
        n = self._n
        pattern = [(k, 1 + 5 * k + j) for k in range(n) for j in range(5)]
        for p, k in enumerate(self.torque_points[0]):
            pattern += [(n + p, 0)] + [(n + p, 1 + 5 * int(k) + j) for j in range(10)]
        return pattern

    # ------------------------------------------------------------------ evaluation
    def _transcribe(self, e: SimpleNamespace, Fx: np.ndarray, Fu: np.ndarray) -> tuple | None:
        """Nothing into ``e`` (Drake's program holds the defects); the PFL torques of the knots and of the interior
        points of the cubic-Hermite / first-order-hold interpolation (acceleration input)."""
        if not self._acceleration:
            return None
        dF0, dF1 = hs.knot_blocks(Fx, Fu)
        XP, UP, dXP, dUP = hs.hermite_points(e.h, e.X, e.U, e.F, dF0, dF1, *self.torque_points)
        return pfl_torque_and_jacobians(self._dynamics, np.vstack([e.X, XP]), np.r_[e.U, UP]), dXP, dUP

    def torque_rows_and_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """τ at the knots and interior points divided by the bound, (N + P,), and the dense Jacobian (N + P, 1 + 5N).

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.
        """
        e = self.evaluate(z)
        n = self._n
        J = np.zeros((n + e.tau_sub.size, 1 + 5 * n))
        for k in range(n):
            J[k, 1 + 5 * k:6 + 5 * k] = e.tau_jacobian[k]
        for p, k in enumerate(self.torque_points[0]):
            J[n + p, 0] = e.tau_sub_jacobian[p, 0]
            J[n + p, 1 + 5 * k:11 + 5 * k] = e.tau_sub_jacobian[p, 1:]
        return np.r_[e.tau, e.tau_sub] / self._bound, J / self._bound

    def _torque_rows(self, w: np.ndarray) -> np.ndarray:
        """The torque constraint of the program, float or AutoDiffXd."""
        z, dz = _values_and_derivatives(w)
        rows, J = self.torque_rows_and_jacobian(z)
        return rows if dz is None else InitializeAutoDiff(rows.reshape(-1, 1), J @ dz).ravel()

    def _cost(self, w: np.ndarray):
        """The program's cost, float or AutoDiffXd."""
        z, dz = _values_and_derivatives(w)
        value, gradient = self.cost_value_and_gradient(z)
        return value if dz is None else AutoDiffXd(value, gradient @ dz)

    # ------------------------------------------------------------------ guesses and solutions
    def program_vector(self, z: np.ndarray) -> np.ndarray:
        """The program's decision vector (order of ``prog.decision_variables()``) for a plan ``z``: every time step
        = h, knot states and inputs as given.

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values (physical units, order of the module docstring).
        """
        out = np.zeros(self._size)
        z = np.asarray(z, dtype=float)
        out[self._step_order] = z[0]
        out[self._order] = z
        return out

    def solution(self, result) -> np.ndarray:
        """The plan z (1 + 5N,) of a ``MathematicalProgramResult`` of :attr:`prog` (h = the first time step).

        Parameters
        ----------
        result : MathematicalProgramResult
            A result of solving :attr:`prog`.
        """
        return np.asarray(result.GetSolution(self.variables), dtype=float)
