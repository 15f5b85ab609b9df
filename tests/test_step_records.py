"""StepRecords: records are found by their step index, never by their position in the buffer."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.residual.step_records import StepRecords, step_index


def _filled(records: StepRecords, steps) -> np.ndarray:
    state = records.initial()
    for k in steps:
        new = state.copy()
        records.push(state, new, k, {"u": [k, -k], "flag": [k % 2]})
        state = new
    return state


def test_records_are_found_by_step_and_drop_out_after_depth():
    records = StepRecords({"u": 2, "flag": 1}, depth=3)
    assert records.size == 2 + 3 * 3 and records.newest_step(records.initial()) is None
    state = _filled(records, range(10, 15))
    assert records.newest_step(state) == 14 and records.count(state) == 3
    for k in (12, 13, 14):
        slot = records.slot(state, k)
        np.testing.assert_array_equal(records.field(state, slot, "u"), [k, -k])
        assert records.field(state, slot, "flag")[0] == k % 2
    assert records.slot(state, 11) is None and records.slot(state, 15) is None


def test_a_gap_in_the_steps_empties_the_history():
    records = StepRecords({"u": 2, "flag": 1}, depth=4)
    state = _filled(records, [3, 4, 5, 9])
    assert records.count(state) == 1 and records.slot(state, 5) is None and records.slot(state, 9) == 0


def test_step_index_is_robust_to_rounding_at_the_sample_instants():
    assert [step_index(k * 1e-3, 1e-3) for k in (0, 1, 3, 999, 1000)] == [0, 1, 3, 999, 1000]
    assert step_index(0.0035, 1e-3) == 3 and step_index(0.003 - 1e-12, 1e-3) == 3


@pytest.mark.parametrize(("fields", "depth", "match"), [
    ({}, 2, r"StepRecords\.fields"), ({"u": 0}, 2, r"StepRecords\.fields"), ({"u": 1}, 0, r"StepRecords\.depth"),
])
def test_bad_layouts_are_refused(fields, depth, match):
    with pytest.raises(ValueError, match=match):
        StepRecords(fields, depth)


def test_the_ring_writes_one_row_per_record_and_finds_records_after_wrapping():
    """Depth 3, steps 10 … 16: the record of step s lives in row s mod 3; a push writes the header and that row only."""
    records = StepRecords({"u": 2, "flag": 1}, depth=3)
    state = _filled(records, range(10, 16))
    before = state.copy()
    new = state.copy()
    records.push(state, new, 16, {"u": [16, -16], "flag": [0]})
    changed = np.flatnonzero(new != before)
    row = 2 + (16 % 3) * records.record_size
    assert set(changed) <= {0, 1, *range(row, row + records.record_size)}
    rows = records.rows(new)
    np.testing.assert_array_equal(rows[16 % 3], [16, -16, 0])
    for k in (14, 15, 16):
        np.testing.assert_array_equal(records.row(new, k)[:2], [k, -k])
        np.testing.assert_array_equal(records.field(new, records.slot(new, k), "u"), [k, -k])
    same = state.copy()
    records.push(same, same, 16, {"u": [16, -16], "flag": [0]})  # in place
    np.testing.assert_array_equal(same, new)
    fresh = np.zeros_like(state)  # not a copy of the current state: it is overwritten with it first
    records.push(state, fresh, 16, {"u": [16, -16], "flag": [0]})
    np.testing.assert_array_equal(fresh, new)


def test_phase_tables_combine_consecutive_records_wherever_they_sit_in_the_ring():
    """T[s % depth] @ rows = W @ (records of s − offset, s − offset − 1, …): checked against the records themselves."""
    records = StepRecords({"u": 2, "flag": 1}, depth=5)
    weights = np.array([[0.5, 0.3, 0.2], [1.0, 1.0, 1.0]])
    table = records.phase_table(weights, newest_offset=1)
    state = records.initial()
    for k in range(20, 33):
        new = state.copy()
        records.push(state, new, k, {"u": [k, k * k], "flag": [k % 2]})
        state = new
        if k >= 24:
            expected = weights @ np.array([records.row(state, k - 1 - i) for i in range(3)])
            np.testing.assert_allclose(table[k % 5] @ records.rows(state), expected, rtol=1e-14)
    with pytest.raises(ValueError, match=r"StepRecords\.phase_table"):
        records.phase_table(weights, newest_offset=3)


def test_advance_counts_consecutive_steps_and_restarts_after_a_gap():
    records = StepRecords({"u": 1}, depth=3)
    state = records.initial()
    assert [records.advance(state, k) for k in (4, 5, 6, 7, 9, 10)] == [1, 2, 3, 3, 1, 2]
    assert records.newest_step(state) == 10
