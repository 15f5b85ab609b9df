"""The swing-up as a ``MathematicalProgram``: Hermite–Simpson direct collocation with vectorised, analytic Jacobians.

Same transcription as Drake's ``DirectCollocation`` (cubic-Hermite state, first-order-hold input, defects at the
interval midpoints, :mod:`fl_drake.planning.hermite_simpson`), with one time step h shared by the N − 1 intervals
(T = (N − 1) h; ``DirectCollocation`` has N − 1 steps tied by equality constraints). Decision variables, in order:
z = (h, x_0, u_0, x_1, u_1, …, x_N−1, u_N−1), 1 + 5N values. The program holds

* one bounding box: h ∈ [T_min, T_max]/(N − 1), |q_i| ≤ position_bound and |q̇_i| ≤ velocity_bound at every knot,
  x_0 = x_start, x_N−1 = x_goal (and |u_k| ≤ limit for a torque input);
* one vectorised Python constraint: the 4(N − 1) defects = 0; for an acceleration input |τ| ≤ limit at the N knots
  and at P interior points (interval k_p, s_p) of the cubic-Hermite / first-order-hold interpolation
  (``SwingUpConfig.interior_torque_samples`` per interval, plus the points a refinement adds); and the epigraph row
  J(z) − c ≤ 0 of the cost J (:func:`fl_drake.planning.costs.plan_cost`), with a linear cost c. Folding the cost in
  makes one Python call per solver evaluation instead of two (measured ~15 % faster planning).

The evaluator computes every value and its Jacobian in closed form for all knots and points at once
(:mod:`fl_drake.planning.pendubot_derivatives`, GP means with their analytic gradients) and declares its sparsity.
pydrake 1.51 has no constraint type with a user-supplied gradient function, so Drake calls it with AutoDiffXd
arguments (identity derivatives, as SNOPT's ``InitializeAutoDiff(x)`` makes them — spot-checked; otherwise the
Jacobian is chained with the argument's derivatives) and gets back ``InitializeAutoDiff(values, jacobian)``. SNOPT
sees the variables divided by typical magnitudes (h_max, 1 rad, velocity_bound/4, 20 rad/s² or the torque bound)
and the rows divided by theirs (velocity_bound/4, 20 rad/s², the torque bound), which made more cold starts
converge. The last evaluation is cached by value.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import MathematicalProgram, PyFunctionConstraint

from fl_drake.planning import hermite_simpson as hs
from fl_drake.planning.collocation_base import CollocationProgram
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.pendubot_derivatives import pfl_torque_and_jacobians
from fl_drake.planning.residual_dynamics import PendubotDynamics

__all__ = ["HermiteSimpsonTranscription"]


def _identity_derivatives(z: np.ndarray) -> bool:
    """Whether the AutoDiffXd vector ``z`` carries the identity derivatives d z_i / d z_j = δ_ij (spot check of the
    first, a middle and the last entry, as a solver's ``InitializeAutoDiff(z)`` makes them)."""
    n = z.size
    for i in {0, n // 2, n - 1}:
        d = z[i].derivatives()
        if d.size != n or d[i] != 1.0 or np.count_nonzero(d) != 1:
            return False
    return True


class HermiteSimpsonTranscription(CollocationProgram):
    """Builds and evaluates the collocation program of one swing-up problem.

    Parameters
    ----------
    dynamics, config, torque_bound, torque_points
        As for :class:`~fl_drake.planning.collocation_base.CollocationProgram`.

    Attributes
    ----------
    prog : MathematicalProgram
        The program; give solvers :meth:`program_vector` of a plan as the initial guess and read plans back with
        :meth:`solution`.
    variables : numpy.ndarray
        (1 + 5N,) program variables ẑ = z / D: the plan z (order of the module docstring) divided by its scales.
    cost_variable : numpy.ndarray
        (1,) epigraph variable c of the cost.
    torque_points, num_evaluations
        As for :class:`~fl_drake.planning.collocation_base.CollocationProgram`.
    """

    def __init__(self, dynamics: PendubotDynamics, config: SwingUpConfig, torque_bound: float,
                 torque_points: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        super().__init__(dynamics, config, torque_bound, torque_points)
        n = self._n
        self.prog = MathematicalProgram()
        h = self.prog.NewContinuousVariables(1, "h")
        w = self.prog.NewContinuousVariables(n, 5, "w")
        self.variables = np.concatenate([h, w.reshape(-1)])
        self._size = self.variables.size
        lower, upper = self._lower, self._upper
        self._layout()
        self._scales()
        self.prog.AddBoundingBoxConstraint(lower / self._zscale, upper / self._zscale, self.variables)
        m = self._num_rows
        num_defects = 4 * (n - 1)
        lb = np.r_[np.zeros(num_defects), np.full(m - num_defects, -self._bound)] / self._rscale
        ub = np.r_[np.zeros(num_defects), np.full(m - num_defects, self._bound)] / self._rscale
        pattern = list(zip(self._rows.tolist(), self._cols.tolist(), strict=True))
        # the cost as the epigraph row J(z) − c ≤ 0 of the same evaluator and a linear cost c: one Python call per
        # evaluation (measured ~15 % faster than a separate Python cost)
        self.cost_variable = self.prog.NewContinuousVariables(1, "cost")
        lb, ub = np.r_[lb, -np.inf], np.r_[ub, 0.0]
        pattern += [(m, j) for j in range(self._size + 1)]
        constraint = PyFunctionConstraint(self._size + 1, self._evaluator, lb, ub, "hermite_simpson")
        constraint.SetGradientSparsityPattern(pattern)
        self.prog.AddConstraint(constraint, np.r_[self.variables, self.cost_variable])
        self.prog.AddLinearCost(np.ones(1), 0.0, self.cost_variable)
        self._all = self.prog.decision_variables()
        self._order = np.asarray(self.prog.FindDecisionVariableIndices(self.variables))

    def _scales(self) -> None:
        """Row scales r (SNOPT sees rows / r; the variable scales D, z = D ẑ, come from the base class)."""
        v_scale, u_scale = self._v_scale, self._u_scale
        defect = np.tile([v_scale, v_scale, u_scale, u_scale], self._n - 1)
        self._rscale = np.r_[defect, np.full(self._num_rows - defect.size, self._bound)]
        blocks = [self._idx_defect] + ([self._idx_knot, self._idx_sub] if self._acceleration else [])
        self._entry_scale = [self._zscale[c] / self._rscale[r] for r, c in blocks]

    # ------------------------------------------------------------------ structure
    def _layout(self) -> None:
        """Row and column index of every structurally non-zero Jacobian entry, per block."""
        n = self._n
        self._local = np.zeros((n - 1, hs.LOCAL_SIZE), dtype=int)
        self._local[:, 1:] = 1 + 5 * np.arange(n - 1)[:, None] + np.arange(10)[None, :]
        rows_d = np.arange(4 * (n - 1)).reshape(n - 1, 4)
        self._idx_defect = (np.broadcast_to(rows_d[:, :, None], (n - 1, 4, 11)),
                            np.broadcast_to(self._local[:, None, :], (n - 1, 4, 11)))
        parts = [self._idx_defect]
        num = 4 * (n - 1)
        if self._acceleration:
            rows_k = num + np.arange(n)
            cols_k = 1 + 5 * np.arange(n)[:, None] + np.arange(5)[None, :]
            self._idx_knot = (np.broadcast_to(rows_k[:, None], (n, 5)), cols_k)
            k = self.torque_points[0]
            rows_s = num + n + np.arange(k.size)
            self._idx_sub = (np.broadcast_to(rows_s[:, None], (k.size, 11)), self._local[k])
            parts += [self._idx_knot, self._idx_sub]
            num += n + k.size
        self._rows = np.concatenate([p[0].ravel() for p in parts])
        self._cols = np.concatenate([p[1].ravel() for p in parts])
        self._num_rows = num

    # ------------------------------------------------------------------ evaluation
    def _transcribe(self, e: SimpleNamespace, Fx: np.ndarray, Fu: np.ndarray) -> tuple | None:
        """The midpoint ``defects`` (N−1, 4) and ``defect_jacobian`` (N−1, 4, 11, local) into ``e``; the PFL
        torques of the knots and interior points (acceleration input), from one interpolation of the midpoints and
        the interior points and one torque evaluation."""
        dF0, dF1 = hs.knot_blocks(Fx, Fu)
        n_mid = self._n - 1
        k, s = self.torque_points
        XP, UP, dXP, dUP = hs.hermite_points(e.h, e.X, e.U, e.F, dF0, dF1, np.r_[np.arange(n_mid), k],
                                             np.r_[np.full(n_mid, 0.5), s])
        Fc, Fcx, Fcu = self._knot_dynamics(XP[:n_mid], UP[:n_mid])
        e.defects, e.defect_jacobian = hs.midpoint_defects(e.h, e.X, e.F, dF0, dF1, Fc, Fcx, Fcu, dXP[:n_mid],
                                                           dUP[:n_mid])
        if not self._acceleration:
            return None
        torques = pfl_torque_and_jacobians(self._dynamics, np.vstack([e.X, XP[n_mid:]]), np.r_[e.U, UP[n_mid:]])
        return torques, dXP[n_mid:], dUP[n_mid:]

    def constraint_values_and_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values (m,) of the vectorised constraint at ``z`` and its dense Jacobian (m, 1 + 5N).

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values.
        """
        return self._rows_and_jacobian(z, None)

    def _rows_and_jacobian(self, z: np.ndarray, out: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Rows and Jacobian; with ``out`` ((m + 1, 1 + 5N + 1) zeros) written scaled (J D / r) into its top-left
        block, else unscaled into a new matrix."""
        e = self.evaluate(z)
        J = np.zeros((self._num_rows, self._size)) if out is None else out
        blocks = [(self._idx_defect, e.defect_jacobian, 0)]
        values = [e.defects.ravel()]
        if self._acceleration:
            blocks += [(self._idx_knot, e.tau_jacobian, 1), (self._idx_sub, e.tau_sub_jacobian, 2)]
            values += [e.tau, e.tau_sub]
        for index, local, which in blocks:
            J[index] = local if out is None else local * self._entry_scale[which]
        return np.concatenate(values), J

    def _evaluator(self, zc: np.ndarray) -> np.ndarray:
        """The program's constraint: (rows(z) / r, J(z) − c) at the scaled variables (ẑ, c), float or AutoDiffXd."""
        autodiff = zc.dtype == object
        values = ExtractValue(zc.reshape(-1, 1)).ravel() if autodiff else np.asarray(zc, dtype=float)
        z, c = values[:-1] * self._zscale, values[-1]
        full = np.zeros((self._num_rows + 1, self._size + 1)) if autodiff else None
        rows = self._rows_and_jacobian(z, full)[0] if autodiff else self.constraint_values_and_jacobian(z)[0]
        cost, gradient = self.cost_value_and_gradient(z)
        rows = np.r_[rows / self._rscale, cost - c]
        if not autodiff:
            return rows
        full[-1, :-1] = gradient * self._zscale
        full[-1, -1] = -1.0
        if not _identity_derivatives(zc):
            dz = ExtractGradient(zc.reshape(-1, 1))
            full = full @ dz if dz.shape[1] else np.zeros((full.shape[0], 0))
        return InitializeAutoDiff(rows.reshape(-1, 1), full).reshape(-1)

    # ------------------------------------------------------------------ guesses and solutions
    def program_vector(self, z: np.ndarray) -> np.ndarray:
        """The program's decision vector (order of ``prog.decision_variables()``, scaled) for a plan ``z``, e.g. as
        an initial guess.

        Parameters
        ----------
        z : numpy.ndarray
            (1 + 5N,) decision values (physical units, order of the module docstring).
        """
        out = np.zeros(self._all.size)
        out[self._order] = np.asarray(z, dtype=float) / self._zscale
        out[self.prog.FindDecisionVariableIndex(self.cost_variable[0])] = self.cost_value_and_gradient(z)[0]
        return out

    def solution(self, result) -> np.ndarray:
        """The plan z (1 + 5N,) (physical units) of a ``MathematicalProgramResult`` of :attr:`prog`.

        Parameters
        ----------
        result : MathematicalProgramResult
            A result of solving :attr:`prog`.
        """
        return np.asarray(result.GetSolution(self.variables)) * self._zscale
