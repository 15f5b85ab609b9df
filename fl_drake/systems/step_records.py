"""The record scheme of the sampled systems: step indices and step-indexed records held in discrete state.

Every sampled system of the learning loop (encoder, estimator, residual targets) ticks at ``t_k = k Tc`` and keeps
its memory in a discrete-state vector that a periodic **unrestricted** update rewrites at each tick. Drake 1.51
applies all unrestricted updates of a tick together, from the same context, *before* the discrete updates -- and a
discrete MultibodyPlant (sampled output ports, Drake's default) steps in that phase too -- so a system updating
there samples the plant's state ``x_k`` of the tick, not the ``x_{k+1}`` the plant has just computed (measured in
``tests/test_finite_difference.py``).

A residual target must pair the a-posteriori sample of step ``k − lag`` with what acted over *that* step (u, ε, the
applied torque): it stores one record per step and looks the record up by its **step index**, never by position in
a buffer, so a record that is missing (the first ticks, a time jump) is simply not found. :class:`StepRecords`
describes the layout -- named vector fields, a fixed depth, newest first -- and does the bookkeeping:

    state = [newest_step, count, record_0 (newest), record_1, ..., record_{depth−1}]

``count`` is the number of valid records (0 when empty, so no sentinel step value is needed), each record is its
named fields in declaration order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

__all__ = ["STEP_TOLERANCE", "StepRecords", "step_index"]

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


class StepRecords:
    """Layout of ``depth`` step-indexed records of named vector fields in one discrete-state vector (newest first).

    Parameters
    ----------
    fields : Mapping[str, int]
        Field name → size, in record order (e.g. ``{"state": 2 * n, "u": n, "eps": n, "saturated": 1}``).
    depth : int
        Number of records kept, >= 1.
    """

    def __init__(self, fields: Mapping[str, int], depth: int) -> None:
        if not fields or any(not isinstance(size, int) or size < 1 for size in fields.values()):
            raise ValueError(f"StepRecords.fields: expected a non-empty mapping of name -> size >= 1, "
                             f"received {dict(fields)!r}")
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
            raise ValueError(f"StepRecords.depth: expected an int >= 1, received {depth!r}")
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in fields.items():
            self._slices[name] = slice(start, start + size)
            start += size
        self._record_size = start
        self._depth = depth

    @property
    def depth(self) -> int:
        """Number of records kept."""
        return self._depth

    @property
    def record_size(self) -> int:
        """Entries per record."""
        return self._record_size

    @property
    def size(self) -> int:
        """Length of the state vector: ``2 + depth * record_size``."""
        return 2 + self._depth * self._record_size

    def initial(self) -> np.ndarray:
        """The empty state (count 0)."""
        return np.zeros(self.size)

    def count(self, state: np.ndarray) -> int:
        """Number of valid records in ``state``."""
        return int(state[1] + 0.5)

    def newest_step(self, state: np.ndarray) -> int | None:
        """Step index of the newest record, or None when empty."""
        return int(round(state[0])) if self.count(state) > 0 else None

    def slot(self, state: np.ndarray, step: int) -> int | None:
        """Slot (0 = newest) of the record of step ``step``, or None if it is not held.

        Records are stored once per step, consecutively, so the slot of step ``s`` is ``newest − s``.
        """
        newest = self.newest_step(state)
        if newest is None:
            return None
        slot = newest - step
        return slot if 0 <= slot < self.count(state) else None

    def field(self, state: np.ndarray, slot: int, name: str) -> np.ndarray:
        """A view of field ``name`` of the record in ``slot`` of ``state``."""
        offset = 2 + slot * self._record_size
        piece = self._slices[name]
        return state[offset + piece.start: offset + piece.stop]

    def push(self, old: np.ndarray, new: np.ndarray, step: int, values: Mapping[str, np.ndarray]) -> None:
        """Write into ``new`` the state ``old`` with the record of ``step`` prepended (the oldest one drops out).

        A step that follows the newest one by more than one period empties the history first (the records would
        no longer be consecutive). ``new`` may be a copy of ``old`` but not the same array.

        Parameters
        ----------
        old : numpy.ndarray
            The current state.
        new : numpy.ndarray
            Output buffer of the same size.
        step : int
            Step index of the new record.
        values : Mapping[str, numpy.ndarray]
            Every field's value.
        """
        size = self._record_size
        newest = self.newest_step(old)
        consecutive = newest is not None and step == newest + 1
        count = min(self.count(old) + 1, self._depth) if consecutive else 1
        if consecutive and self._depth > 1:
            new[2 + size:] = old[2: 2 + (self._depth - 1) * size]
        new[0], new[1] = float(step), float(count)
        for name, piece in self._slices.items():
            new[2 + piece.start: 2 + piece.stop] = values[name]
