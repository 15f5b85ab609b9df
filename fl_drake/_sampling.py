"""Step indices and the step-indexed sample history shared by every sampled system (numpy only).

Private and below both sides of the controller/world boundary: the world's encoder and noise stages and the
controller's estimator and residual targets all tick at ``t_k = k Tc`` and count steps the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["STEP_TOLERANCE", "shift_history", "step_index"]

STEP_TOLERANCE = 1e-6
"""Fraction of a period: a time within this of a sample instant ``t_k`` counts as that instant."""


def step_index(time: float, period_s: float) -> int:
    """Index ``k = floor(t / Tc)`` of the sampling step that contains ``time``, robust to rounding at ``t_k``.

    Parameters
    ----------
    time : float
        Simulation time [s].
    period_s : float
        Sampling period Tc [s], > 0.
    """
    return math.floor(time / period_s + STEP_TOLERANCE)


def shift_history(held: np.ndarray, k: int, measured: Callable[[], np.ndarray], out: np.ndarray, depth: int) -> int:
    """The sample history of a sampled system at step ``k`` (the layout of a one-field ``StepRecords``).

    ``held = [k_held, count, s_0 (newest), …, s_{depth−1}]``. If ``held`` already stores step k (after this system's
    update at ``t_k``) ``out`` is a copy of it; otherwise ``measured()`` becomes the newest sample and the others
    move back by one (the oldest drops out). Shared by the estimator's window and the encoder's delay line.

    Parameters
    ----------
    held : numpy.ndarray
        The history in discrete state, ``2 + depth · size`` values.
    k : int
        Current step index.
    measured : callable
        Returns the new ``(size,)`` sample; called (once) only if ``held`` does not store step k.
    out : numpy.ndarray
        Buffer of ``held.size`` values (or more: only the first ``held.size`` are written).
    depth : int
        Samples kept.

    Returns
    -------
    int
        The number of valid samples in ``out``.
    """
    total = held.size
    count = int(held[1] + 0.5)  # the step index and count are stored as float integers
    if count > 0 and held[0] == k:
        out[:total] = held
        return count
    row = (total - 2) // depth
    out[2:2 + row] = measured()
    out[2 + row:total] = held[2:total - row]
    count = min(count + 1, depth)
    out[0], out[1] = float(k), float(count)
    return count
