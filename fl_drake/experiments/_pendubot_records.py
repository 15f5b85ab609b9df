"""A robot loop's trial record, checked (:func:`loop_record`), and DFKI's ``trajectory.csv`` (:func:`save_trial_csv`).

Internal module of :mod:`fl_drake.experiments`; the names are public as
``fl_drake.experiments.pendubot_session.loop_record`` and ``save_trial_csv`` (and ``fl_drake.experiments``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fl_drake import _validation as v
from fl_drake.planning.stabilization import FeedbackSchedule

__all__ = ["loop_record", "reference_states", "save_trial_csv"]

_GRID_TOLERANCE = 1e-6
"""Seconds: how far a record's time step may be from the control period."""


def loop_record(owner: str, times: object, positions: object, torques: object, period_s: float | None = None, *,
                keep_final: bool = False, actuated_joint: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A robot loop's trial record as ``(times (N,), states (N, 4), torques (N,))``, checked (named errors).

    Parameters
    ----------
    owner : str
        Who asks (the prefix of the errors).
    times : array_like
        (N,) or (N + 1,) [s], strictly increasing; with ``period_s``, on its grid (within 1e-6 s per step).
    positions : array_like
        (N, 2) positions (q1, q2) [rad] or (N, 4) states (q1, q2, q̇1, q̇2) [rad, rad/s] (or N + 1 rows with
        N + 1 times); velocities of a positions-only record are central differences.
    torques : array_like
        (N,) torques of the actuated joint or (N, 2) joint torques [N·m], ``torques[k]`` held on
        ``[times[k], times[k+1])``.
    period_s : float, optional
        The control period the record must be sampled at [s].
    keep_final : bool
        With N + 1 times and states and N torques, keep the final state (its torque row repeats the last torque,
        which no criterion integrates: the 10-s leaderboard grid stops one step before) instead of dropping it.
    actuated_joint : int
        The column of (N, 2) ``torques`` returned: 0 = the shoulder (the Pendubot), 1 = the elbow (the acrobot).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray]
        times (N,) [s], states (N, 4) [rad, rad/s], torques (N,) of the actuated joint [N·m].
    """
    try:
        t = np.asarray(times, dtype=float)
        x = np.asarray(positions, dtype=float)
        u = np.asarray(torques, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{owner}: expected numeric arrays times, positions, torques ({error})") from None
    if t.ndim != 1 or t.size < 2:
        raise v.fail(owner, "times", "a 1-D array of at least 2 times [s]", f"shape {t.shape}")
    if x.ndim != 2 or x.shape[1] not in (2, 4) or x.shape[0] != t.size:
        raise v.fail(owner, "positions", f"an array of shape ({t.size}, 2) or ({t.size}, 4) (one row per time)",
                     f"shape {x.shape}")
    if u.ndim == 2 and u.shape[1] == 2:
        u = u[:, actuated_joint]
    if u.ndim != 1 or u.size not in (t.size, t.size - 1):
        raise v.fail(owner, "torques", f"an array of shape ({t.size},) or ({t.size}, 2), or {t.size - 1} rows "
                     "(DFKI's Simulator.simulate: one torque fewer than times)", f"shape {np.shape(torques)}")
    if u.size == t.size - 1 and keep_final:  # DFKI's layout: the final state (e.g. at 10 s) has no torque of its own
        u = np.r_[u, u[-1:]]
    elif u.size == t.size - 1:  # drop it, as DFKI's save_trajectory does
        t, x = t[:-1], x[:-1]
    for name, array in (("times", t), ("positions", x), ("torques", u)):
        if not np.isfinite(array).all():
            raise v.fail(owner, name, "finite values", f"{int(np.size(array) - np.isfinite(array).sum())} "
                         "non-finite entries")
    steps = np.diff(t)
    if t.size < 2 or not np.all(steps > 0.0):
        raise v.fail(owner, "times", "strictly increasing times with at least 2 rows", t[:5].tolist())
    if period_s is not None and np.abs(steps - period_s).max() > _GRID_TOLERANCE:
        k = int(np.argmax(np.abs(steps - period_s)))
        raise v.fail(owner, "times", f"one sample every control period {period_s:g} s (a record without gaps)",
                     f"a step of {steps[k]:.9g} s at times[{k}] = {t[k]:.9g} s")
    if x.shape[1] == 2:
        dt = float(np.mean(steps))
        x = np.column_stack([x, np.gradient(x, dt, axis=0)])
    return t, x, u


def save_trial_csv(path: str | Path, times: object, positions: object, torques: object, *,
                   actuated_joint: int = 0) -> Path:
    """Write a trial in DFKI's ``trajectory.csv`` layout (header ``time,pos1,pos2,vel1,vel2,tau1,tau2``).

    Their scoring scripts read it; rows are the N samples of the record (DFKI's ``save_trajectory`` truncates every
    column to the torques'), the passive joint's torque is 0 (``tau2`` for the pendubot, ``tau1`` for the acrobot).

    Parameters
    ----------
    path : str or Path
        The file to write (its directory must exist).
    times, positions, torques
        The record, in any layout :func:`loop_record` takes (no grid is imposed).
    actuated_joint : int
        0 = the shoulder carries the torque (the pendubot), 1 = the elbow (the acrobot).

    Returns
    -------
    Path
        The file written.
    """
    if isinstance(actuated_joint, bool) or actuated_joint not in (0, 1):
        raise v.fail("save_trial_csv", "actuated_joint", "0 (the pendubot) or 1 (the acrobot)", actuated_joint)
    t, x, u = loop_record("save_trial_csv", times, positions, torques, actuated_joint=actuated_joint)
    tau = [u, np.zeros_like(u)]
    data = np.column_stack([t, x, *(tau if actuated_joint == 0 else tau[::-1])])
    path = Path(path)
    np.savetxt(path, data, delimiter=",", header="time,pos1,pos2,vel1,vel2,tau1,tau2", comments="")
    return path


def reference_states(schedule: FeedbackSchedule, times: np.ndarray) -> np.ndarray:
    """(N, 4) the stabilizer's reference at ``times`` [rad, rad/s]: the plan interpolated linearly, then the goal.

    Parameters
    ----------
    schedule : FeedbackSchedule
        The plan's schedule (``times`` (K,), ``states`` (K, 4), ``goal_state`` (4,)).
    times : numpy.ndarray
        (N,) [s] from the plan's start.
    """
    ref = np.empty((times.size, 4))
    for i in range(4):
        ref[:, i] = np.interp(times, schedule.times, schedule.states[:, i])
    ref[times >= schedule.times[-1]] = schedule.goal_state
    return ref
