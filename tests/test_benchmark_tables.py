"""Tests of fl_drake.reporting.benchmarks: the swing-up seeds table names the robot and the loop it measured."""

from __future__ import annotations

import json
from pathlib import Path

from fl_drake.reporting.benchmarks import swingup_seeds_table

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


def _report(**fields):
    """A committed benchmark report (the default loop on DFKI C.0) with some of its flags replaced."""
    report = json.loads((RESULTS / "bench_swingup_dfki_c0.json").read_text())
    report.update(fields)
    return report


def _total_row(table: str) -> str:
    return table.strip().splitlines()[-1]


def test_the_loop_column_says_paper_no_refit_or_default():
    assert "| dfki_c0 | default |" in _total_row(swingup_seeds_table(_report()))
    assert "| paper (GPs only) |" in _total_row(swingup_seeds_table(_report(paper=True, refit=False)))
    assert "| default, no refit (GPs only) |" in _total_row(swingup_seeds_table(_report(refit=False)))
    assert "| dfki_c0 acrobot | default |" in _total_row(swingup_seeds_table(_report(acrobot=True)))
