"""Costs of the swing-up plan (:class:`~fl_drake.choices.PlannerCost`) on the knots, with analytic gradients.

Integrals use the trapezoidal rule on the knots (as Drake's ``DirectCollocation.AddRunningCost``):
∫g dt ≈ h Σ_k w_k g_k, w = (½, 1, …, 1, ½). τ_k is the knot torque the plan needs (the decision input for
``input_kind="torque"``; M̄u + n̄ + ε_a for ``"acceleration"``), p_k = q̇_a,k τ_k the shoulder power and
|p| ≈ √(p² + δ²) − δ its smooth absolute value.

* ``effort``: ∫τ² dt + w_T T;
* ``energy``: ∫|p| dt + w_T T + ρ ∫τ² dt;
* ``min_time``: T + ρ ∫τ² dt;
* ``leaderboard``: (1/5) Σ_i tanh(π w_i c_i / n_i), the penalty 1 − S of the RealAIGym pendubot score v2
  (``benchmarks.md``: all w_i = 1; normalisers n = 20 s, 60 J, 20 N²·m²·s, 0.1 N·m, 400 rad²/s) with the criteria
  of the plan: swing-up time c = T; energy c = ∫|p| dt (Σ|Δq·τ| of the record); τ-cost c = ∫τ² dt;
  τ-smoothness c = Δt √(Σ_k (τ_k+1 − τ_k)² / (h t_f)) — the RMS of the per-step torque change Δτ of a
  first-order-hold torque sampled every Δt = 2 ms over the t_f = 10 s record (std(ΔU) of the benchmark), from the
  Σ Δτ² between knots; velocity cost c = ∫q̇ᵀq̇ dt.

Any of them may add the ε_u trust region w_σ·p·∫ r dt (:func:`variance_penalty`, ``SwingUpConfig.
residual_variance_weight``), r = σ²_u/σ²_prior at the knots, priced by the cost's own weight p of ∫τ² dt
(:func:`effort_price`).
"""

from __future__ import annotations

import math

import numpy as np

from fl_drake.choices import PlannerCost

__all__ = ["LEADERBOARD_V2", "effort_price", "plan_cost", "variance_penalty"]

LEADERBOARD_V2: dict[str, float] = {
    "swingup_time": 20.0,
    "energy": 60.0,
    "tau_cost": 20.0,
    "tau_smoothness": 0.1,
    "velocity_cost": 400.0,
}
"""Normalisers n_i / w_i of the RealAIGym pendubot score v2 (weights 1), by criterion."""
_RECORD_STEP = 0.002
_RECORD_DURATION = 10.0


class _Term:
    """A scalar with its gradient: d/dh (float) and d/d(x_k, u_k) (N, 5)."""

    def __init__(self, value: float, dh: float, dW: np.ndarray) -> None:
        self.value, self.dh, self.dW = float(value), float(dh), dW

    def scaled(self, factor: float) -> _Term:
        return _Term(factor * self.value, factor * self.dh, factor * self.dW)

    def __add__(self, other: _Term) -> _Term:
        return _Term(self.value + other.value, self.dh + other.dh, self.dW + other.dW)


def _integral(h: float, g: np.ndarray, dg: np.ndarray) -> _Term:
    """Trapezoid h Σ w_k g_k of knot values g (N,) with per-knot gradients dg (N, 5)."""
    w = np.ones(g.size)
    w[0] = w[-1] = 0.5
    return _Term(h * np.dot(w, g), np.dot(w, g), (h * w)[:, None] * dg)


def _terms(h: float, X: np.ndarray, tau: np.ndarray, dtau: np.ndarray, delta: float) -> dict[str, _Term]:
    n = X.shape[0]
    duration = _Term((n - 1) * h, n - 1, np.zeros((n, 5)))
    effort = _integral(h, tau * tau, 2.0 * tau[:, None] * dtau)
    power = X[:, 2] * tau
    root = np.sqrt(power * power + delta * delta)
    dpower = X[:, 2][:, None] * dtau
    dpower[:, 2] += tau
    energy = _integral(h, root - delta, (power / root)[:, None] * dpower)
    dvel = np.zeros((n, 5))
    dvel[:, 2:4] = 2.0 * X[:, 2:4]
    velocity = _integral(h, np.sum(X[:, 2:4] ** 2, axis=1), dvel)
    diff = np.diff(tau)
    ddiff = np.zeros((n, 5))
    ddiff[:-1] -= 2.0 * diff[:, None] * dtau[:-1]
    ddiff[1:] += 2.0 * diff[:, None] * dtau[1:]
    total = float(np.dot(diff, diff))
    mean_square = total / (h * _RECORD_DURATION) + 1e-12
    rms = math.sqrt(mean_square)
    smooth = _Term(_RECORD_STEP * rms, -_RECORD_STEP * total / (2.0 * rms * h * h * _RECORD_DURATION),
                   (_RECORD_STEP / (2.0 * rms * h * _RECORD_DURATION)) * ddiff)
    return {"swingup_time": duration, "energy": energy, "tau_cost": effort, "tau_smoothness": smooth,
            "velocity_cost": velocity}


def effort_price(kind: PlannerCost, regularization: float) -> float:
    """How much a cost weighs ∫τ² dt near zero: 1 (``effort``), ρ (``energy``, ``min_time``), π/(5·20)
    (``leaderboard``, the τ-cost slope of its tanh at 0).

    Parameters
    ----------
    kind : PlannerCost
        The cost.
    regularization : float
        ρ of ``energy`` and ``min_time``.
    """
    if kind == PlannerCost.EFFORT:
        return 1.0
    if kind == PlannerCost.LEADERBOARD:
        return math.pi / (len(LEADERBOARD_V2) * LEADERBOARD_V2["tau_cost"])
    return float(regularization)


def variance_penalty(h: float, ratio: np.ndarray, dratio: np.ndarray, weight: float) -> tuple[float, float, np.ndarray]:
    """Value, ∂/∂h and ∂/∂(x_k, u_k) (N, 5) of the trust-region term weight·∫ r dt (trapezoid on the knots).

    Parameters
    ----------
    h : float
        Time step [s].
    ratio : numpy.ndarray
        (N,) r_k = σ²_u/σ²_prior at the knots.
    dratio : numpy.ndarray
        (N, 5) ∂r_k/∂(x_k, u_k).
    weight : float
        The weight (already in the cost's units per second).
    """
    term = _integral(h, ratio, dratio).scaled(weight)
    return term.value, term.dh, term.dW


def plan_cost(
    kind: PlannerCost, h: float, X: np.ndarray, tau: np.ndarray, dtau: np.ndarray, time_weight: float,
    regularization: float, power_smoothing: float
) -> tuple[float, float, np.ndarray]:
    """Value and gradient of a plan cost from knot quantities.

    Parameters
    ----------
    kind : PlannerCost
        Which cost (see the module docstring).
    h : float
        Time step [s]; T = (N − 1) h.
    X : numpy.ndarray
        (N, 4) knot states.
    tau : numpy.ndarray
        (N,) knot torques [N·m].
    dtau : numpy.ndarray
        (N, 5) ∂τ_k/∂(x_k, u_k).
    time_weight : float
        w_T of ``effort`` and ``energy``.
    regularization : float
        ρ of ``energy`` and ``min_time``.
    power_smoothing : float
        δ of the smooth |p| [W].

    Returns
    -------
    tuple[float, float, numpy.ndarray]
        Cost, ∂cost/∂h, ∂cost/∂(x_k, u_k) (N, 5).
    """
    terms = _terms(h, X, tau, dtau, power_smoothing)
    T, effort = terms["swingup_time"], terms["tau_cost"]
    if kind == PlannerCost.EFFORT:
        total = effort + T.scaled(time_weight)
    elif kind == PlannerCost.ENERGY:
        total = terms["energy"] + T.scaled(time_weight) + effort.scaled(regularization)
    elif kind == PlannerCost.MIN_TIME:
        total = T + effort.scaled(regularization)
    else:
        total = _Term(0.0, 0.0, np.zeros_like(dtau))
        for name, normaliser in LEADERBOARD_V2.items():
            term = terms[name]
            arg = math.pi * term.value / normaliser
            slope = (1.0 - math.tanh(arg) ** 2) * math.pi / normaliser / len(LEADERBOARD_V2)
            total = total + _Term(math.tanh(arg) / len(LEADERBOARD_V2), slope * term.dh, slope * term.dW)
    return total.value, total.dh, total.dW
