"""Check of the planner's analytic Jacobians against AutoDiff and central finite differences.

Two levels, at seeded random points:

1. the vectorised dynamics and torque (:mod:`fl_drake.planning.pendubot_derivatives`) against AutoDiffXd
   evaluations of the scalar reference :class:`~fl_drake.planning.residual_dynamics.PendubotDynamics` (an
   independent implementation; the GP residuals enter it through ``mean_gradient``);
2. the program's vectorised constraint Jacobian and cost gradient (:class:`HermiteSimpsonTranscription`) against
   central finite differences of their own values, for both input kinds and every cost.

Either robot layout is checked, the model's ``actuated_joint`` (the Pendubot's shoulder or the acrobot's elbow).
Errors are mixed absolute/relative: |a − b| / max(1, |b|) elementwise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff

from fl_drake.choices import InputKind, PlannerCost
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.pendubot_derivatives import (
    pfl_dynamics_and_jacobians,
    pfl_torque_and_jacobians,
    torque_dynamics_and_jacobians,
)
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.transcription import HermiteSimpsonTranscription

__all__ = ["GradientCheck", "check_planner_gradients"]


@dataclass(frozen=True)
class GradientCheck:
    """Largest mixed error |a − b| / max(1, |b|) of each checked quantity.

    Attributes
    ----------
    errors : dict[str, float]
        By name: ``"pfl_dynamics"``, ``"torque_dynamics"``, ``"pfl_torque"`` (values and Jacobians vs AutoDiff),
        ``"constraint[<input kind>]"`` and ``"cost[<input kind>, <cost>]"`` (vs central differences).
    """

    errors: dict[str, float]

    @property
    def max_error(self) -> float:
        """The largest of :attr:`errors`."""
        return max(self.errors.values())

    def passed(self, tolerance: float = 1e-6) -> bool:
        """Whether every error is at most ``tolerance``.

        Parameters
        ----------
        tolerance : float
            Mixed absolute/relative tolerance.
        """
        return self.max_error <= tolerance


def _mixed(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)), initial=0.0))


def _autodiff_reference(function, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    z = InitializeAutoDiff(np.r_[x, u]).ravel()
    out = np.atleast_1d(np.asarray(function(z[:4], z[4]), dtype=object))
    out = np.array([o if isinstance(o, AutoDiffXd) else AutoDiffXd(float(o)) for o in out], dtype=object)
    jac = ExtractGradient(out) if all(o.derivatives().size for o in out) else np.array(
        [o.derivatives() if o.derivatives().size else np.zeros(5) for o in out])
    return np.array([o.value() for o in out]), jac


def _random_points(rng: np.random.Generator, num: int, input_scale: float) -> tuple[np.ndarray, np.ndarray]:
    X = rng.uniform(-1.0, 1.0, size=(num, 4)) * np.array([np.pi, np.pi, 6.0, 6.0])
    return X, rng.uniform(-input_scale, input_scale, size=num)


def _central_jacobian(function, z: np.ndarray, step: float) -> np.ndarray:
    columns = []
    for i in range(z.size):
        e = np.zeros(z.size)
        e[i] = step * max(1.0, abs(z[i]))
        columns.append((function(z + e) - function(z - e)) / (2.0 * e[i]))
    return np.column_stack(columns)


def check_planner_gradients(
    dynamics: PendubotDynamics, config: SwingUpConfig | None = None, num_points: int = 5, seed: int = 0,
    step: float = 1e-6
) -> GradientCheck:
    """Compare every analytic Jacobian of the planner with AutoDiff or central finite differences.

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model (with or without the residual GPs ε_u, ε_a; Pendubot or acrobot).
    config : SwingUpConfig, optional
        Knots, torque sub-points and cost parameters of the transcription to check (its ``input_kind`` and
        ``cost`` are overridden: every combination is checked); defaults to ``SwingUpConfig(num_knots=7)``.
    num_points : int
        Random points per check (>= 1).
    seed : int
        Seed of the random points.
    step : float
        Relative central-difference step (> 0).

    Returns
    -------
    GradientCheck
        The largest error of each quantity (compare with e.g. 1e-6).
    """
    if not isinstance(dynamics, PendubotDynamics):
        raise ValueError(f"dynamics: expected PendubotDynamics, received {type(dynamics).__name__}")
    config = SwingUpConfig(num_knots=7) if config is None else config
    if not isinstance(config, SwingUpConfig):
        raise ValueError(f"config: expected SwingUpConfig or None, received {type(config).__name__}")
    if isinstance(num_points, bool) or not isinstance(num_points, int) or num_points < 1:
        raise ValueError(f"num_points: expected an int >= 1, received {num_points!r}")
    if not (isinstance(step, float) and 0.0 < step < 1e-2):
        raise ValueError(f"step: expected a float in (0, 0.01), received {step!r}")
    rng = np.random.default_rng(seed)
    errors: dict[str, float] = {}
    checks = (("pfl_dynamics", pfl_dynamics_and_jacobians, dynamics.pfl_state_derivative, 20.0),
              ("torque_dynamics", torque_dynamics_and_jacobians, dynamics.state_derivative, 5.0),
              ("pfl_torque", pfl_torque_and_jacobians, dynamics.pfl_torque, 20.0))
    for name, vectorised, reference, scale in checks:
        X, U = _random_points(rng, num_points, scale)
        values, dx, du = vectorised(dynamics, X, U)
        worst = 0.0
        for i in range(num_points):
            ref_value, ref_jac = _autodiff_reference(reference, X[i], U[i])
            jac = np.column_stack([np.atleast_2d(dx[i]), np.atleast_1d(du[i])[:, None]])
            worst = max(worst, _mixed(np.atleast_1d(values[i]), ref_value), _mixed(jac, ref_jac))
        errors[name] = worst
    limit = 0.9 * dynamics.params.torque_limit
    for kind in InputKind:
        weight = config.residual_variance_weight if kind == InputKind.ACCELERATION else 0.0  # ε_u's own input only
        cfg = replace(config, input_kind=kind, residual_variance_weight=weight)
        tr = HermiteSimpsonTranscription(dynamics, cfg, limit)
        worst = {cost: 0.0 for cost in PlannerCost}
        worst_constraint = 0.0
        for _ in range(num_points):
            h = rng.uniform(cfg.min_duration, cfg.max_duration) / (cfg.num_knots - 1)
            X, U = _random_points(rng, cfg.num_knots, 20.0 if kind == InputKind.ACCELERATION else limit)
            z = tr.join(h, X, U)
            _, jac = tr.constraint_values_and_jacobian(z)
            fd = _central_jacobian(lambda w, tr=tr: tr.constraint_values_and_jacobian(w)[0], z, step)
            worst_constraint = max(worst_constraint, _mixed(jac, fd))
            for cost in PlannerCost:
                tc = HermiteSimpsonTranscription(dynamics, replace(cfg, cost=cost), limit)
                _, grad = tc.cost_value_and_gradient(z)
                fd = _central_jacobian(lambda w, tc=tc: np.array([tc.cost_value_and_gradient(w)[0]]), z, step)
                worst[cost] = max(worst[cost], _mixed(grad, fd[0]))
        errors[f"constraint[{kind}]"] = worst_constraint
        for cost, value in worst.items():
            errors[f"cost[{kind}, {cost}]"] = value
    return GradientCheck(errors)
