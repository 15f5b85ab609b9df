"""fl-drake robustness: the command's plumbing (tables, figures, JSON) on reduced sweeps; the grids have own tests."""

from __future__ import annotations

import json

import pytest

from fl_drake.cli import main
from fl_drake.experiments import robustness_runs


def test_iiwa_command_writes_table_figure_and_json(tmp_path, monkeypatch):
    rows = [{"condition": "mismatch", "value": v, "nominal_over_learned": (10.0 * (1 + v), 20.0, 30.0),
             "learned_over_oracle": (1.0, 1.1, 1.2), "learned_real_time_factor": 3.0, "errors": []}
            for v in (0.0, 0.2)]
    seen = {}

    def fake(out, quick, executor, max_workers, progress):
        seen.update(out=out, quick=quick, executor=executor, max_workers=max_workers)
        return {"quick": quick, "rows": rows, "runs": 6, "wall_time_s": 1.5}

    monkeypatch.setattr(robustness_runs, "run_iiwa_robustness", fake)
    assert main(["robustness", "--robot", "iiwa", "--quick", "--workers", "1", "--out", str(tmp_path)]) == 0
    assert seen["quick"] is True and seen["max_workers"] == 1 and seen["executor"] is None
    table = (tmp_path / "robustness.md").read_text()
    assert "| mismatch | 0.2 | 12 – 20 – 30 | 1 – 1.1 – 1.2 |" in table
    assert json.loads((tmp_path / "robustness.json").read_text())["runs"] == 6
    assert (tmp_path / "robustness_iiwa.png").stat().st_size > 1000


def test_pendubot_command_tables_every_variant(tmp_path, monkeypatch):
    summaries = {"online": {"fractions": {"m2": 1.0, "delay": 0.5}, "counts": {"m2": [3, 3], "delay": [1, 2]},
                            "score": 0.75, "errors": 0},
                 "relearn": {"fractions": {"m2": 1.0}, "counts": {"m2": [2, 2]}, "score": 1.0, "errors": 0,
                             "trials": {"m2": [2, 3]}}}
    curves = {"m2": {"online": ([0.75, 1.0, 1.25], [1.0, 1.0, 1.0])}, "delay": {"online": ([0.0, 0.04], [1.0, 0.0])}}

    def fake(out, variants, quick, executor, max_workers, policy, seed, progress):
        assert list(variants) == ["online", "relearn"] and seed == 3
        return {"summaries": summaries, "curves": curves, "runs": {"online": 5, "relearn": 2},
                "wall_time_s": {"online": 1.0, "relearn": 2.0}, "policy": None, "learning": None}

    monkeypatch.setattr(robustness_runs, "run_pendubot_robustness", fake)
    args = ["robustness", "--variants", "online", "relearn", "--seed", "3", "--out", str(tmp_path)]
    assert main(args) == 0
    table = (tmp_path / "robustness.md").read_text()
    assert "| delay | 0.500 (1/2) | – |" in table and "| **mean (score)** | 0.75 | 1 |" in table
    assert "| m2 | 2 | 3 | 2.5 |" in table  # trials needed by the re-learn successes
    assert (tmp_path / "robustness_bars.png").is_file() and (tmp_path / "robustness_curves.png").is_file()


def test_bad_worker_count_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        main(["robustness", "--robot", "nope"])
    assert main(["robustness", "--workers", "0", "--out", str(tmp_path)]) == 2
