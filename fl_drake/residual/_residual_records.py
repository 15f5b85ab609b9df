"""Record layout and effort limits of the torque-residual target (numpy and plant queries only, no LeafSystem).

Private helpers of :class:`~fl_drake.residual.residual_targets.TorqueResidualTarget`: :func:`window_records` lays
out the :class:`~fl_drake.residual.step_records.StepRecords` ring and the per-phase weight table that forms the
window averages with one product per tick; :func:`generalized_effort_limits` gives the limits against which a
requested torque counts as saturated.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex

from fl_drake.residual.step_records import StepRecords

__all__ = ["generalized_effort_limits", "window_records"]


def window_records(n: int, lag: int, acceleration_weights: tuple[float, ...] | None,
                   max_extra_lag: int = 0) -> tuple[StepRecords, np.ndarray]:
    """The records of the torque-residual target and its per-phase weight tables over them, one per pairing lag.

    The records hold the fields ``state`` (2n), ``u`` (n), ``eps`` (n), ``saturated`` (1), ``tau`` (n, the
    requested torque) -- in this order, so ``state``, ``u``, ``eps`` are the first ``4n`` columns of a row, as in
    the target's packed ``applied`` input -- deep enough for the window ``j − m … j + m`` of the sample's step
    ``j = k − lag − d`` for every searched extra lag ``d <= max_extra_lag`` (and, when searching, the torque of
    the step before the oldest). The table's rows, for the newest record of step k (``table[d, k % depth] @
    rows``), are the window average of every field (row 0) and the window's sum (row 1: the saturation count in
    the ``saturated`` column).

    Parameters
    ----------
    n : int
        Generalized velocities (``nq = nv = n``).
    lag : int
        Steps between the newest record and the sample's step, > m.
    acceleration_weights : tuple[float, ...] or None
        Odd number 2m + 1 of window weights, oldest first; None = ``(1.0,)`` (the sample's step alone).
    max_extra_lag : int
        Largest extra lag searched, >= 0.

    Returns
    -------
    records : StepRecords
        The layout of the ring, ``depth = lag + max_extra_lag + m + 1`` (+ 1 when searching).
    table : numpy.ndarray
        ``(L, depth, 2, depth)`` C-contiguous weights, one per pairing lag ``lag + d``: ``L = 1`` without a
        search, ``max_extra_lag + 2`` with one (the last one for the torque changes of the search).
    """
    weights = (1.0,) if acceleration_weights is None else acceleration_weights
    half = len(weights) // 2
    depth = lag + max_extra_lag + half + 1 + (1 if max_extra_lag else 0)
    records = StepRecords({"state": 2 * n, "u": n, "eps": n, "saturated": 1, "tau": n}, depth)
    average = np.vstack([np.asarray(weights)[::-1], np.ones(len(weights))])  # newest first
    searched = max_extra_lag + 2 if max_extra_lag else 1  # the search also needs the table one step further back
    tables = [records.phase_table(average, lag + d - half) for d in range(searched)]
    return records, np.ascontiguousarray(np.stack(tables))


def generalized_effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """``(n,)`` effort limits per generalized velocity [N·m] (inf where unlimited or unactuated).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized plant.
    """
    limits = np.full(plant.num_velocities(), math.inf)
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        limit = actuator.effort_limit()
        if limit > 0.0 and math.isfinite(limit):
            limits[actuator.joint().velocity_start()] = limit
    return limits
