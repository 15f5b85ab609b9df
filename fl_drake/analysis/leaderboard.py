"""Criteria and scores of the RealAIGym / DFKI pendubot simulation leaderboard (v1, v2) and the robustness check.

Implemented from the definitions in ``/work/shared/reference/benchmarks.md`` §1; every detail the notes leave open
was read in ``dfki-ric-underactuated-lab/double_pendulum`` (never copied):

- Record layout — ``src/python/double_pendulum/simulation/simulation.py`` records ``(0, x0)`` and then, per RK4
  step, ``(t + dt, x_new)`` with the torque of that step; ``utils/csv_trajectory.py::save_trajectory`` truncates
  every column to the shortest (the torques), so the scored ``sim_swingup.csv`` holds **5000** rows
  ``T = 0, 0.002, …, 9.998`` s, ``X[k]`` the state at ``T[k]`` and ``U[k]`` the torque over ``[T[k], T[k+1])``; the
  final state at 10 s is dropped. (Checked on the published
  ``real_ai_gym_leaderboard/data/pendubot/simulation_v2/ilqr_tvlqr_lqr/sim_swingup.csv``: first row t = 0, last
  t = 9.998.) :func:`resample_record` builds exactly this grid, ``T[k] = k dt`` for ``k < t_final / dt``.
- Criteria — ``src/python/double_pendulum/analysis/leaderboard.py``: sums run over the ``N − 1`` intervals,
  ``U[:-1]`` times ``diff(T)`` (so a constant torque over a full record integrates over 9.998 s, not 10 s); energy is
  ``Σ_joints Σ_k |ΔQ_j[k] U_j[k]|`` (absolute value per joint and step, ``ΔQ = diff(q)``, torque at the step's start);
  ``tau_smoothness`` is ``Σ_joints std(diff(U_j))`` (population std); ``velocity_cost`` uses both joint velocities at
  each interval's start; ``max_tau`` is over every sample. Both joints enter every sum; the pendubot's elbow torque
  is 0, so only the shoulder torque contributes (the acrobot's shoulder torque is 0: only the elbow's, with ΔQ_2).
- Swing-up time (same file, ``get_swingup_time``, method ``"height"``, ``has_to_stay=True``, height 0.9, newer
  revision with ``t_final``): infinite when ``T[-1] < 0.99 t_final``; otherwise the loop walks back from index
  ``N − 2`` to 1 while the tip is strictly above ``0.9 (l1 + l2)`` and returns ``T`` of the first index of that run, or
  ``T[-1]`` when sample ``N − 2`` is already down (the last sample and sample 0 are never tested). Success is
  ``swingup_time < T[-1]`` (not ``< t_final``: a failed run reports ``T[-1] = 9.998 < 10``). Tip height
  ``y = −l1 cos q1 − l2 cos(q1 + q2)`` (``model/plant.py`` forward kinematics, ``q2`` relative).
- Weights and normalisers — ``leaderboard/pendubot/simulation_v1|v2/calculate_leaderboard_score.py`` (and
  ``simulation_v2/create_leaderboard.py``); v2's ``N`` counts the non-zero weights (5).
- Robustness success — ``analysis/benchmark.py::check_goal_success`` with ``utils/wrap_angles.py::wrap_angles_top``
  (``q1 mod 2π`` in ``[0, 2π)``, ``q2`` wrapped to ``[−π, π)``) and a strict ``|x_i − goal_i| < tol_i`` on all four
  entries. v2 (``leaderboard/acrobot/robustness_v2/benchmark_controller.py``; the pendubot copy of that file is not in
  the searchable index, same commit and settings per benchmarks.md): tolerance (0.35, 0.35, 1, 1), final state only.
  v1 (``leaderboard/acrobot/robustness_v1/``, ``leaderboard/robustness/pendubot/benchmark_controller.py``):
  tolerance (0.1, 0.1, 0.5, 0.5) with ``check_only_final_state=False``, i.e. a run succeeded if *any* recorded state
  was within it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from fl_drake._validation import boolean, choice, is_real, positive, real
from fl_drake.analysis._arrays import fail_array, float_array
from fl_drake.choices import ScoreVersion

__all__ = [
    "BENCHMARK_DT",
    "BENCHMARK_T_FINAL",
    "CRITERIA",
    "LEADERBOARD_WEIGHTS",
    "ROBUSTNESS_GOAL",
    "ROBUSTNESS_TOLERANCE_V1",
    "ROBUSTNESS_TOLERANCE_V2",
    "LeaderboardScores",
    "benchmark_final_state_success",
    "leaderboard_score",
    "leaderboard_scores",
    "resample_record",
]

BENCHMARK_DT = 0.002
"""Integration and record step of the benchmark [s]."""
BENCHMARK_T_FINAL = 10.0
"""Duration of a benchmark run [s]."""
SWINGUP_HEIGHT_FRACTION = 0.9
"""The tip must stay above this fraction of ``l1 + l2``."""
ROBUSTNESS_GOAL = (math.pi, 0.0, 0.0, 0.0)
"""Upright goal ``(q1, q2, q̇1, q̇2)`` [rad, rad, rad/s, rad/s]."""
ROBUSTNESS_TOLERANCE_V2 = (0.35, 0.35, 1.0, 1.0)
"""Robustness v2: final state within this of the goal (strict), [rad, rad, rad/s, rad/s]."""
ROBUSTNESS_TOLERANCE_V1 = (0.1, 0.1, 0.5, 0.5)
"""Robustness v1 tolerance; v1 counted a run as successful if *any* recorded state was within it."""
CRITERIA = ("swingup_time", "max_tau", "energy", "integ_tau", "tau_cost", "tau_smoothness", "velocity_cost")
"""Names of the seven criteria, in the order of the DFKI score formula."""

LEADERBOARD_WEIGHTS: Mapping[ScoreVersion, Mapping[str, tuple[float, float]]] = MappingProxyType({
    ScoreVersion.V1: MappingProxyType({
        "swingup_time": (0.2, 10.0), "max_tau": (0.1, 6.0), "energy": (0.1, 100.0), "integ_tau": (0.1, 60.0),
        "tau_cost": (0.1, 360.0), "tau_smoothness": (0.2, 12.0), "velocity_cost": (0.2, 1000.0),
    }),
    ScoreVersion.V2: MappingProxyType({
        "swingup_time": (1.0, 20.0), "max_tau": (0.0, 1.0), "energy": (1.0, 60.0), "integ_tau": (0.0, 1.0),
        "tau_cost": (1.0, 20.0), "tau_smoothness": (1.0, 0.1), "velocity_cost": (1.0, 400.0),
    }),
})
"""``(weight, normaliser)`` per criterion and score version (read-only)."""


@dataclasses.dataclass(frozen=True)
class LeaderboardScores:
    """Leaderboard criteria and score of one pendubot run, computed on the benchmark's 2-ms record.

    Attributes
    ----------
    swingup_time : float
        First time from which the tip stays above ``0.9 (l1 + l2)`` to the end of the record [s]; ``T[-1]`` if it is
        not up at the end (as the benchmark reports it), ``inf`` if the record ends before ``0.99 t_final``.
    max_tau : float
        Largest absolute torque [N·m].
    energy : float
        Mechanical work ``Σ |Δq · τ|`` [J].
    integ_tau : float
        ``Σ |τ| Δt`` [N·m·s].
    tau_cost : float
        ``Σ τ² Δt`` (R = I) [N²·m²·s].
    tau_smoothness : float
        Standard deviation of the torque changes between samples [N·m].
    velocity_cost : float
        ``Σ (q̇1² + q̇2²) Δt`` [rad²/s].
    success : bool
        ``swingup_time < T[-1]``.
    score : float
        RealAI score of ``version`` (0 without success; v1 can be negative).
    version : ScoreVersion
        Score version.
    n_samples : int
        Samples of the 2-ms record used (5000 for a full run).
    t_end : float
        Last time of that record [s] (9.998 for a full run).
    """

    swingup_time: float
    max_tau: float
    energy: float
    integ_tau: float
    tau_cost: float
    tau_smoothness: float
    velocity_cost: float
    success: bool
    score: float
    version: ScoreVersion
    n_samples: int
    t_end: float

    def as_dict(self) -> dict[str, float | bool | str | int]:
        """Plain ``dict`` of every field (``version`` as its string), e.g. for ``metrics.json``."""
        out = dataclasses.asdict(self)
        out["version"] = str(self.version)
        return out


def _check_record(owner: str, times: object, states: object, torques: object) -> tuple[np.ndarray, ...]:
    t = float_array(owner, "times", times, "a finite (N,) array [s], N >= 2", ndim=1)
    n = t.shape[0]
    if n < 2 or np.any(np.diff(t) <= 0.0):
        raise fail_array(owner, "times", "a strictly increasing (N,) array [s], N >= 2",
                         f"an array of {n} samples" if n < 2 else "an array that does not increase strictly")
    if abs(t[0]) > 1e-9:
        raise fail_array(owner, "times", "a record starting at t = 0 s", f"times[0] = {t[0]!r}")
    x = float_array(owner, "states", states, f"a finite ({n}, 4) array (q1, q2, q̇1, q̇2)", ndim=2)
    if x.shape != (n, 4):
        raise fail_array(owner, "states", f"a finite ({n}, 4) array (q1, q2, q̇1, q̇2)", f"shape {x.shape}")
    u = float_array(owner, "torques", torques, f"a finite ({n},) array of shoulder torques [N·m]", ndim=1)
    if u.shape != (n,):
        raise fail_array(owner, "torques", f"a finite ({n},) array of shoulder torques [N·m]", f"shape {u.shape}")
    return t, x, u


def _grid_size(owner: str, dt: object, t_final: object) -> tuple[float, float, int]:
    step = positive(owner, "dt", dt, unit="s")
    duration = positive(owner, "t_final", t_final, unit="s")
    n = round(duration / step)
    if n < 1 or abs(n * step - duration) > 1e-9 * duration:
        raise ValueError(f"{owner}.t_final: expected a positive multiple of dt = {step:g} s, received {t_final!r}")
    return step, duration, n


def resample_record(times: object, states: object, torques: object, dt: float = BENCHMARK_DT,
                    t_final: float = BENCHMARK_T_FINAL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Resample a pendubot record onto the benchmark's grid ``T[k] = k dt``, ``k < t_final / dt``.

    States are interpolated linearly; the torque is sample-and-hold (``U[k]`` is the record's torque applied at
    ``T[k]``, i.e. ``torques[j]`` of the last ``times[j] <= T[k]``). The grid is truncated where the record ends (a
    1e-6·dt tolerance absorbs rounding in accumulated times). A full run gives the DFKI record layout: 5000 samples
    ``0 … 9.998`` s (see the module docstring for why not 5001).

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times starting at 0 [s].
    states : array_like
        ``(N, 4)`` states ``(q1, q2, q̇1, q̇2)``, ``q2`` relative to link 1 [rad, rad, rad/s, rad/s].
    torques : array_like
        ``(N,)`` shoulder torque applied over ``[times[j], times[j+1])`` [N·m].
    dt : float
        Grid step [s] (benchmark: 0.002).
    t_final : float
        Run duration [s], a multiple of ``dt`` (benchmark: 10).

    Returns
    -------
    T : numpy.ndarray
        ``(M,)`` grid times [s], ``M <= t_final / dt``.
    X : numpy.ndarray
        ``(M, 4)`` interpolated states.
    U : numpy.ndarray
        ``(M,)`` held shoulder torques [N·m].
    """
    owner = "resample_record"
    t, x, u = _check_record(owner, times, states, torques)
    step, _, n = _grid_size(owner, dt, t_final)
    tol = 1e-6 * step
    grid = np.arange(n) * step
    grid = grid[grid <= t[-1] + tol]
    held = np.searchsorted(t, grid + tol, side="right") - 1
    X = np.column_stack([np.interp(grid, t, x[:, i]) for i in range(4)])
    return grid, X, u[held].copy()


def _swingup_time(T: np.ndarray, X: np.ndarray, l1: float, l2: float, t_final: float) -> float:
    if T[-1] < 0.99 * t_final:
        return math.inf
    y = -l1 * np.cos(X[:, 0]) - l2 * np.cos(X[:, 0] + X[:, 1])
    up = y > SWINGUP_HEIGHT_FRACTION * (l1 + l2)
    n = up.shape[0]
    tested = up[1:n - 1]                         # DFKI tests indices N-2 down to 1 only
    if tested.size == 0:
        return float(T[-1])
    down = np.flatnonzero(~tested)
    if down.size == 0:
        return float(T[1])
    return float(T[down[-1] + 2])                # first index of the final up-run, or N-1 (= T[-1]) if none


def leaderboard_score(*, swingup_time: float, max_tau: float, energy: float, integ_tau: float, tau_cost: float,
                      tau_smoothness: float, velocity_cost: float, success: bool,
                      version: ScoreVersion | str = ScoreVersion.V2) -> float:
    """RealAI score of a set of criteria: v1 ``1 − Σ wᵢcᵢ/nᵢ``, v2 ``1 − (1/N) Σ tanh(π wᵢcᵢ/nᵢ)``, 0 without success.

    Weights and normalisers are :data:`LEADERBOARD_WEIGHTS`; ``N`` is the number of non-zero weights (5 in v2). The
    v1 score is not clipped (it is negative for very costly runs, as in the benchmark).

    Parameters
    ----------
    swingup_time : float
        Swing-up time [s] (may be ``inf`` when ``success`` is False).
    max_tau : float
        Largest absolute torque [N·m], >= 0.
    energy : float
        Mechanical work [J], >= 0.
    integ_tau : float
        Integrated absolute torque [N·m·s], >= 0.
    tau_cost : float
        Integrated squared torque [N²·m²·s], >= 0.
    tau_smoothness : float
        Std of the torque changes [N·m], >= 0.
    velocity_cost : float
        Integrated squared joint velocities [rad²/s], >= 0.
    success : bool
        Whether the run swung up and stayed up.
    version : ScoreVersion or str
        ``"v1"`` or ``"v2"``.
    """
    owner = "leaderboard_score"
    which = choice(owner, "version", version, ScoreVersion)
    ok = boolean(owner, "success", success)
    values = {"swingup_time": swingup_time, "max_tau": max_tau, "energy": energy, "integ_tau": integ_tau,
              "tau_cost": tau_cost, "tau_smoothness": tau_smoothness, "velocity_cost": velocity_cost}
    for name, value in values.items():
        if name == "swingup_time" and not ok and is_real(value) and value == math.inf:
            continue
        values[name] = real(owner, name, value, 0.0)
    if not ok:
        return 0.0
    terms = [(w * values[name] / norm, w) for name, (w, norm) in LEADERBOARD_WEIGHTS[which].items()]
    if which is ScoreVersion.V1:
        return 1.0 - sum(term for term, _ in terms)
    nonzero = sum(1 for _, w in terms if w != 0.0)
    return 1.0 - sum(math.tanh(math.pi * term) for term, _ in terms) / nonzero


def leaderboard_scores(times: object, states: object, torques: object, l1: float, l2: float,
                       version: ScoreVersion | str = ScoreVersion.V2, *, actuated_joint: int = 0) -> LeaderboardScores:
    """Leaderboard criteria and score of a pendubot (or acrobot) run, on the record resampled to the 2-ms grid.

    The record is resampled by :func:`resample_record` (``dt`` 0.002 s, ``t_final`` 10 s); criteria, swing-up time and
    success follow the DFKI definitions listed in the module docstring. The acrobot board
    (``leaderboard/acrobot/simulation_v2``) scores the same criteria with the same weights; its torque is the
    elbow's, so its energy is Σ |ΔQ_2 U| (``actuated_joint=1``).

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times starting at 0 [s].
    states : array_like
        ``(N, 4)`` states ``(q1, q2, q̇1, q̇2)``, ``q2`` relative to link 1, ``q = 0`` hanging
        [rad, rad, rad/s, rad/s].
    torques : array_like
        ``(N,)`` torque of the actuated joint applied over ``[times[j], times[j+1])`` [N·m] (the shoulder's for the
        pendubot, the elbow's for the acrobot; the other joint's is 0).
    l1 : float
        Length of link 1 (shoulder to elbow) [m], > 0.
    l2 : float
        Length of link 2 (elbow to tip) [m], > 0.
    version : ScoreVersion or str
        Score version, ``"v1"`` or ``"v2"``.
    actuated_joint : int
        The joint ``torques`` act on: 0 = the shoulder (pendubot board, default), 1 = the elbow (acrobot board).

    Returns
    -------
    LeaderboardScores
        The seven criteria, success and score.
    """
    owner = "leaderboard_scores"
    which = choice(owner, "version", version, ScoreVersion)
    if isinstance(actuated_joint, bool) or actuated_joint not in (0, 1):
        raise ValueError(f"{owner}.actuated_joint: expected 0 (shoulder torque, the pendubot) or 1 (elbow torque, "
                         f"the acrobot), received {actuated_joint!r}")
    link1 = positive(owner, "l1", l1, unit="m")
    link2 = positive(owner, "l2", l2, unit="m")
    _check_record(owner, times, states, torques)
    T, X, U = resample_record(times, states, torques, BENCHMARK_DT, BENCHMARK_T_FINAL)
    step = np.diff(T)
    held = U[:-1]
    criteria = {
        "swingup_time": _swingup_time(T, X, link1, link2, BENCHMARK_T_FINAL),
        "max_tau": float(np.max(np.abs(U))),
        "energy": float(np.sum(np.abs(np.diff(X[:, int(actuated_joint)]) * held))),
        "integ_tau": float(np.sum(np.abs(held) * step)),
        "tau_cost": float(np.sum(held**2 * step)),
        "tau_smoothness": float(np.std(np.diff(U))) if U.shape[0] > 1 else 0.0,
        "velocity_cost": float(np.sum((X[:-1, 2] ** 2 + X[:-1, 3] ** 2) * step)),
    }
    success = bool(criteria["swingup_time"] < T[-1])
    score = leaderboard_score(**criteria, success=success, version=which)
    return LeaderboardScores(**criteria, success=success, score=score, version=which, n_samples=int(T.shape[0]),
                             t_end=float(T[-1]))


def benchmark_final_state_success(final_state: object, goal: tuple[float, ...] = ROBUSTNESS_GOAL,
                                  tolerance: tuple[float, ...] = ROBUSTNESS_TOLERANCE_V2) -> bool:
    """Robustness-benchmark success: the final state lies strictly within ``tolerance`` of ``goal``.

    Angles are wrapped as DFKI's ``wrap_angles_top`` does before the comparison: ``q1 mod 2π`` in ``[0, 2π)`` and
    ``q2`` to ``[−π, π)``; velocities are compared as they are. This is a circular distance for goals with
    ``q1`` in ``[0, 2π)`` away from the cut at 0 and ``q2`` near 0 — true of the benchmark's upright goal
    ``(π, 0, 0, 0)``, for which it was made. For the v1 protocol pass :data:`ROBUSTNESS_TOLERANCE_V1` and apply the
    check to every recorded state (v1 accepted a run if any state was within it).

    Parameters
    ----------
    final_state : array_like
        ``(4,)`` state ``(q1, q2, q̇1, q̇2)`` at the end of the run, ``q2`` relative [rad, rad, rad/s, rad/s].
    goal : tuple of float
        ``(4,)`` goal state (default upright, ``(π, 0, 0, 0)``).
    tolerance : tuple of float
        ``(4,)`` strict per-entry tolerances, > 0 (default v2, ``(0.35, 0.35, 1, 1)``).
    """
    owner = "benchmark_final_state_success"
    x = float_array(owner, "final_state", final_state, "a finite (4,) state (q1, q2, q̇1, q̇2)", ndim=1)
    if x.shape != (4,):
        raise fail_array(owner, "final_state", "a finite (4,) state (q1, q2, q̇1, q̇2)", f"shape {x.shape}")
    g = float_array(owner, "goal", goal, "a finite (4,) goal state", ndim=1)
    if g.shape != (4,):
        raise fail_array(owner, "goal", "a finite (4,) goal state", f"shape {g.shape}")
    tol = float_array(owner, "tolerance", tolerance, "4 finite tolerances > 0", ndim=1)
    if tol.shape != (4,) or np.any(tol <= 0.0):
        raise fail_array(owner, "tolerance", "4 finite tolerances > 0", repr(tolerance))
    wrapped = x.copy()
    wrapped[0] = np.mod(x[0], 2.0 * math.pi)
    wrapped[1] = np.mod(x[1] + math.pi, 2.0 * math.pi) - math.pi
    return bool(np.all(np.abs(wrapped - g) < tol))
