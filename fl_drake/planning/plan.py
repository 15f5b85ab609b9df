"""Results of the swing-up planner as plain arrays: :class:`SwingUpPlan` and :class:`PlanningAttempt`.

A plan is stored as knot arrays only (times, states, state derivatives, inputs, torques), so it pickles and goes to
``.npz`` + JSON (:meth:`SwingUpPlan.to_arrays` / :meth:`SwingUpPlan.from_arrays`); the Drake trajectories
(``PiecewisePolynomial``, not picklable in pydrake 1.51.1) are built from them on first use and never pickled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from fl_drake import _validation as v
from fl_drake.choices import InputKind

__all__ = ["PlanningAttempt", "SwingUpPlan"]

_ATTEMPT_FIELDS = ("kind", "index", "status", "success", "cost", "solve_time")
_CACHED = ("state_trajectory", "input_trajectory")


@dataclass(frozen=True)
class PlanningAttempt:
    """One solve of the planner.

    Attributes
    ----------
    kind : str
        ``"warm"`` (from the previous plan) or ``"cold"`` (seeded random guess).
    index : int
        Start index (cold starts) or 0.
    status : str
        Solver status (SNOPT ``info`` code or IPOPT status) and Drake's solution result.
    success : bool
        Whether the solve produced a feasible, finite-cost point.
    cost : float
        Objective value in the unit of the configured cost (inf when unsuccessful).
    solve_time : float
        Wall time of this solve [s].
    """

    kind: str
    index: int
    status: str
    success: bool
    cost: float
    solve_time: float


@dataclass(frozen=True, eq=False)
class SwingUpPlan:
    """A feasible swing-up, as knot arrays.

    Attributes
    ----------
    times : numpy.ndarray
        Knot times (N,) [s], starting at 0, equally spaced.
    states : numpy.ndarray
        Knot states (4, N) = (q1, q2, q̇1, q̇2) [rad, rad/s].
    inputs : numpy.ndarray
        Knot values (1, N) of the decision input: torques [N·m] (``input_kind="torque"``) or q̈_a [rad/s²].
    cost : float
        Objective value.
    solve_time : float
        Wall time of the whole planner call [s].
    solver : str
        Solver name.
    attempts : tuple[PlanningAttempt, ...]
        Every solve that was tried, in order.
    torques : numpy.ndarray
        Knot torques (1, N) the planning model needs [N·m] (= ``inputs`` for ``input_kind="torque"``).
    input_kind : InputKind
        What ``inputs`` and :attr:`input_trajectory` hold.
    state_derivatives : numpy.ndarray or None
        Knot state derivatives ẋ_k = f(x_k, u_k) (4, N) of the planning model (the cubic-Hermite slopes); None =
        a cubic spline through the knot states is used instead (plans built from states only).
    cost_kind : str
        Name of the cost the plan minimised (``SwingUpConfig.cost``).
    max_torque : float
        Largest |τ| of the planning model along the interpolated plan, sampled every
        ``SwingUpConfig.torque_check_step`` [N·m] (nan when unknown).
    bound_points : numpy.ndarray or None
        (2, P) interior points (interval index, normalised time s ∈ [0, 1]) where the final solve bounded |τ|
        (acceleration input; None otherwise). A warm re-plan with the same knots starts with them.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    cost: float
    solve_time: float
    solver: str
    attempts: tuple[PlanningAttempt, ...]
    torques: np.ndarray
    input_kind: InputKind = InputKind.TORQUE
    state_derivatives: np.ndarray | None = None
    cost_kind: str = field(default="effort")
    max_torque: float = math.nan
    bound_points: np.ndarray | None = None

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float).ravel()
        if times.size < 2 or not np.all(np.diff(times) > 0):
            raise ValueError(f"SwingUpPlan.times: expected >= 2 increasing values, received {times.size} values")
        n = times.size
        shapes = {"states": (4, n), "inputs": (1, n), "torques": (1, n)}
        if self.state_derivatives is not None:
            shapes["state_derivatives"] = (4, n)
        object.__setattr__(self, "times", times)
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name), dtype=float).reshape(shape[0], -1)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"SwingUpPlan.{name}: expected finite values of shape {shape}, received "
                                 f"{np.shape(getattr(self, name))}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "input_kind", v.choice("SwingUpPlan", "input_kind", self.input_kind, InputKind))
        if self.bound_points is not None:
            points = np.asarray(self.bound_points, dtype=float).reshape(2, -1)
            if np.any((points[0] < 0) | (points[0] > n - 2) | (points[1] < 0) | (points[1] > 1)):
                raise ValueError(f"SwingUpPlan.bound_points: expected (2, P) interval indices in [0, {n - 2}] and "
                                 f"times in [0, 1], received {np.shape(self.bound_points)}")
            object.__setattr__(self, "bound_points", points)

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in _CACHED}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    @property
    def duration(self) -> float:
        """Plan duration T [s]."""
        return float(self.times[-1])

    @cached_property
    def state_trajectory(self) -> PiecewisePolynomial:
        """Cubic-Hermite state trajectory x(t), (4,) (built on first use from the knot arrays)."""
        if self.state_derivatives is None:
            return PiecewisePolynomial.CubicShapePreserving(self.times, self.states, zero_end_point_derivatives=False)
        return PiecewisePolynomial.CubicHermite(self.times, self.states, self.state_derivatives)

    @cached_property
    def input_trajectory(self) -> PiecewisePolynomial:
        """First-order-hold trajectory of the decision input, (1,): τ(t) [N·m] or q̈_a(t) [rad/s²]."""
        return PiecewisePolynomial.FirstOrderHold(self.times, self.inputs)

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (m, 4) and decision inputs (m,) of the interpolated plan at ``times`` (clamped to [0, T]).

        The cubic Hermite of :attr:`state_trajectory` and the first-order hold of :attr:`input_trajectory`,
        evaluated vectorised from the knot arrays (without the PiecewisePolynomial when ``state_derivatives`` is
        known).

        Parameters
        ----------
        times : numpy.ndarray
            (m,) times [s].
        """
        t = np.clip(np.asarray(times, dtype=float).ravel(), 0.0, self.duration)
        inputs = np.interp(t, self.times, self.inputs[0])
        if self.state_derivatives is None:
            traj = self.state_trajectory
            return np.array([np.asarray(traj.value(ti)).ravel() for ti in t]).reshape(-1, 4), inputs
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        h = self.times[k + 1] - self.times[k]
        s = ((t - self.times[k]) / h)[:, None]
        x0, x1 = self.states[:, k].T, self.states[:, k + 1].T
        f0, f1 = self.state_derivatives[:, k].T * h[:, None], self.state_derivatives[:, k + 1].T * h[:, None]
        states = ((2 * s**3 - 3 * s**2 + 1) * x0 + (s**3 - 2 * s**2 + s) * f0 + (-2 * s**3 + 3 * s**2) * x1
                  + (s**3 - s**2) * f1)
        return states, inputs

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every field as numpy arrays (strings as unicode arrays), for ``numpy.savez`` without pickle.

        Returns
        -------
        dict[str, numpy.ndarray]
            ``times, states, inputs, torques, state_derivatives, bound_points`` (absent when None), ``cost, solve_time,
            max_torque`` (0-d),
            ``solver, input_kind, cost_kind`` (0-d str) and ``attempt_<field>`` (one entry per attempt).
        """
        arrays = {"times": self.times.copy(), "states": self.states.copy(), "inputs": self.inputs.copy(),
                  "torques": self.torques.copy(), "cost": np.array(self.cost), "solve_time": np.array(self.solve_time),
                  "solver": np.array(str(self.solver)), "input_kind": np.array(str(self.input_kind)),
                  "cost_kind": np.array(str(self.cost_kind)), "max_torque": np.array(self.max_torque)}
        if self.state_derivatives is not None:
            arrays["state_derivatives"] = self.state_derivatives.copy()
        if self.bound_points is not None:
            arrays["bound_points"] = self.bound_points.copy()
        for name in _ATTEMPT_FIELDS:
            values = [getattr(a, name) for a in self.attempts]
            arrays[f"attempt_{name}"] = np.array(values, dtype=str if name in ("kind", "status") else None)
        return arrays

    @classmethod
    def from_arrays(cls, arrays) -> SwingUpPlan:
        """Rebuild a plan written by :meth:`to_arrays` (e.g. a loaded ``.npz``).

        Parameters
        ----------
        arrays : Mapping[str, numpy.ndarray]
            At least ``times, states, inputs, torques``; every other entry of :meth:`to_arrays` is optional.

        Returns
        -------
        SwingUpPlan
        """
        for name in ("times", "states", "inputs", "torques"):
            if name not in arrays:
                raise ValueError(f"arrays: expected an entry {name!r}, received keys {sorted(arrays)}")

        def scalar(name: str, default):
            return np.asarray(arrays[name]).item() if name in arrays else default

        attempts = ()
        if "attempt_kind" in arrays:
            columns = [np.asarray(arrays[f"attempt_{name}"]).tolist() for name in _ATTEMPT_FIELDS]
            attempts = tuple(PlanningAttempt(str(k), int(i), str(s), bool(ok), float(c), float(t))
                             for k, i, s, ok, c, t in zip(*columns, strict=True))
        derivatives = arrays["state_derivatives"] if "state_derivatives" in arrays else None
        return cls(times=np.asarray(arrays["times"]), states=np.asarray(arrays["states"]),
                   inputs=np.asarray(arrays["inputs"]), cost=float(scalar("cost", math.nan)),
                   solve_time=float(scalar("solve_time", 0.0)), solver=str(scalar("solver", "")), attempts=attempts,
                   torques=np.asarray(arrays["torques"]), input_kind=str(scalar("input_kind", "torque")),
                   state_derivatives=None if derivatives is None else np.asarray(derivatives),
                   cost_kind=str(scalar("cost_kind", "effort")), max_torque=float(scalar("max_torque", math.nan)),
                   bound_points=np.asarray(arrays["bound_points"]) if "bound_points" in arrays else None)
