"""StepRecords: records are found by their step index, never by their position in the buffer."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.systems.step_records import StepRecords, step_index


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
