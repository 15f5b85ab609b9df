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
describes the layout -- named vector fields, a fixed depth -- and does the bookkeeping. It is a **ring buffer**::

    state = [newest_step, count, row_0, row_1, ..., row_{depth−1}],   the record of step s in row s mod depth,

``count`` is the number of valid records (0 when empty, so no sentinel step value is needed): the records of the
steps ``newest_step − count + 1 … newest_step``, each row its named fields in declaration order. Storing a record
(:meth:`StepRecords.push`, :meth:`StepRecords.advance`) writes the header and one row -- O(1) in the depth; nothing
moves. Consumers look records up by step (:meth:`StepRecords.slot`, :meth:`StepRecords.row`) or combine a window of
consecutive records with per-phase weight tables (:meth:`StepRecords.phase_table`: one matrix product over the ring,
whatever the window's position in it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fl_drake._sampling import STEP_TOLERANCE, step_index

__all__ = ["STEP_TOLERANCE", "StepRecords", "step_index"]



class StepRecords:
    """Layout of ``depth`` step-indexed records of named vector fields in one discrete-state vector (a ring).

    Parameters
    ----------
    fields : Mapping[str, int]
        Field name → size, in record order (e.g. ``{"state": 2 * n, "u": n, "eps": n, "saturated": 1}``).
    depth : int
        Number of records kept, >= 1.
    """

    def __init__(self, fields: Mapping[str, int], depth: int) -> None:
        if not fields or any(isinstance(size, bool) or not isinstance(size, int) or size < 1
                             for size in fields.values()):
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
        self._pieces = tuple(self._slices.items())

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

    def columns(self, name: str) -> slice:
        """The columns of field ``name`` within a record row (see :meth:`rows`).

        Parameters
        ----------
        name : str
            A field name.
        """
        return self._slices[name]

    def initial(self) -> np.ndarray:
        """The empty state (count 0)."""
        return np.zeros(self.size)

    def count(self, state: np.ndarray) -> int:
        """Number of valid records in ``state``.

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        """
        return int(state[1] + 0.5)

    def newest_step(self, state: np.ndarray) -> int | None:
        """Step index of the newest record, or None when empty.

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        """
        return int(round(state[0])) if state[1] > 0.5 else None

    def slot(self, state: np.ndarray, step: int) -> int | None:
        """Slot (0 = newest, 1 = the step before, ...) of the record of step ``step``, or None if it is not held.

        Records are stored once per step, consecutively, so the slot of step ``s`` is ``newest − s``.

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        step : int
            A step index.
        """
        newest = self.newest_step(state)
        if newest is None:
            return None
        slot = newest - step
        return slot if 0 <= slot < self.count(state) else None

    def rows(self, state: np.ndarray) -> np.ndarray:
        """A ``(depth, record_size)`` view of the ring (row ``s mod depth`` holds step s, if valid).

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        """
        return state[2:].reshape(self._depth, self._record_size)

    def row(self, state: np.ndarray, step: int) -> np.ndarray:
        """A view of the whole record row of step ``step`` (not checked: see :meth:`slot`).

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        step : int
            A step index.
        """
        offset = 2 + (step % self._depth) * self._record_size
        return state[offset: offset + self._record_size]

    def field(self, state: np.ndarray, slot: int, name: str) -> np.ndarray:
        """A view of field ``name`` of the record in ``slot`` (0 = newest) of ``state``.

        Parameters
        ----------
        state : numpy.ndarray
            The records' state vector.
        slot : int
            0 = the newest record (see :meth:`slot`).
        name : str
            A field name.
        """
        return self.row(state, int(round(state[0])) - slot)[self._slices[name]]

    def advance(self, state: np.ndarray, step: int) -> int:
        """Make ``step`` the newest record of ``state`` in place and return the number of valid records.

        The row of ``step`` (:meth:`row`) then holds stale values: the caller writes every field. A step that does
        not follow the newest one by exactly one period empties the history first (the records would no longer be
        consecutive); the oldest record drops out once ``depth`` are held. O(1).

        Parameters
        ----------
        state : numpy.ndarray
            The records (modified in place).
        step : int
            Step index of the new record.
        """
        count = int(state[1] + 0.5)
        count = min(count + 1, self._depth) if count > 0 and step == int(round(state[0])) + 1 else 1
        state[0], state[1] = float(step), float(count)
        return count

    def push(self, old: np.ndarray, new: np.ndarray, step: int, values: Mapping[str, np.ndarray]) -> None:
        """Write into ``new`` the state ``old`` with the record of ``step`` added (the oldest one drops out).

        A step that follows the newest one by more than one period empties the history first (the records would
        no longer be consecutive). ``new`` may be ``old`` itself (in place) or a copy of it -- what a Drake
        unrestricted update hands its handler; then only the header and one row are written (O(1)). Any other
        ``new`` is first overwritten with ``old``.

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
        if new is not old and (new[0] != old[0] or new[1] != old[1]):
            new[:] = old
        self.advance(new, step)
        row = self.row(new, step)
        for name, piece in self._pieces:
            row[piece] = values[name]

    def phase_table(self, weights: Sequence[np.ndarray] | np.ndarray, newest_offset: int = 0) -> np.ndarray:
        """Per-phase weight rows that combine consecutive records with one product over the ring.

        For weights ``W`` ``(r, L)`` on the records of the steps ``s − newest_offset − i`` (``i = 0 … L − 1``,
        newest first) the table ``T`` ``(depth, r, depth)`` satisfies, for a state whose newest record is ``s``
        (and that holds those L records), ``T[s % depth] @ rows(state) = W @ [record of s − newest_offset − i]_i``.

        Parameters
        ----------
        weights : array_like
            ``(r, L)`` weights, newest first, with ``newest_offset + L <= depth``.
        newest_offset : int
            Steps between the newest record and the first weighted one, >= 0.
        """
        w = np.atleast_2d(np.asarray(weights, dtype=float))
        span = w.shape[1]
        if newest_offset < 0 or newest_offset + span > self._depth:
            raise ValueError(f"StepRecords.phase_table: expected newest_offset >= 0 and newest_offset + "
                             f"{span} weights <= depth {self._depth}, received newest_offset={newest_offset!r}")
        table = np.zeros((self._depth, w.shape[0], self._depth))
        for phase in range(self._depth):
            for i in range(span):
                table[phase, :, (phase - newest_offset - i) % self._depth] = w[:, i]
        return table
