"""Record layout and effort limits of the torque-residual targets (numpy and plant queries only, no LeafSystem).

Private helpers of :class:`~fl_drake.residual.residual_targets.TorqueResidualTargetBase`: :func:`window_records`
lays out the :class:`~fl_drake.residual.step_records.StepRecords` ring and the per-phase weight table that forms the
window averages (and the FIR sample) with one product per tick; :func:`generalized_effort_limits` gives the limits
against which a requested torque counts as saturated.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex

from fl_drake.residual.step_records import StepRecords

__all__ = ["generalized_effort_limits", "window_records"]


def window_records(n: int, sample_age: int, acceleration_weights: tuple[float, ...] | None,
                   sample_weights: np.ndarray | None) -> tuple[StepRecords, np.ndarray]:
    """The records of a torque-residual target and its per-phase weight table over them.

    The records hold the fields ``position`` (n, only with ``sample_weights``), ``state`` (2n), ``u`` (n), ``eps``
    (n), ``saturated`` (1), deep enough for the window ``j − m … j + m`` of the sample's step ``j = k − sample_age``
    (and the FIR stencil). The table's rows, for the newest record of step k (``table[k % depth] @ rows``), are: the
    FIR sample ``(q, q̇, q̈)`` (3 rows, with ``sample_weights``), the window average of every field (one row) and the
    window's sum (one row: the saturation count in the ``saturated`` column).

    Parameters
    ----------
    n : int
        Generalized velocities (``nq = nv = n``).
    sample_age : int
        Steps between the newest record and the sample's step, >= m.
    acceleration_weights : tuple[float, ...] or None
        Odd number 2m + 1 of window weights, oldest first; None = ``(1.0,)`` (the sample's step alone).
    sample_weights : numpy.ndarray or None
        ``(3, H)`` FIR weights (newest first) of the sample on the recorded positions; None = no ``position`` field.

    Returns
    -------
    records : StepRecords
        The layout of the ring.
    table : numpy.ndarray
        ``(depth, r, depth)`` C-contiguous weights, ``r = 2`` (``5`` with ``sample_weights``).
    """
    weights = (1.0,) if acceleration_weights is None else acceleration_weights
    half = len(weights) // 2
    fields = {"state": 2 * n, "u": n, "eps": n, "saturated": 1}
    rows, history = [], 0
    if sample_weights is not None:
        fields = {"position": n, **fields}
        history = sample_weights.shape[1]
    records = StepRecords(fields, max(sample_age + half + 1, history))
    if sample_weights is not None:
        rows.append(records.phase_table(sample_weights))
    average = np.vstack([np.asarray(weights)[::-1], np.ones(len(weights))])  # newest first
    rows.append(records.phase_table(average, sample_age - half))
    return records, np.ascontiguousarray(np.concatenate(rows, axis=1))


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
