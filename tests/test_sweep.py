"""Tests of :func:`fl_drake.robustness.run_sweep`: executors, failures, streaming and resume, progress, bad input.

Runners of the logic tests are module-level functions of this module (spawned workers import it by name through
the parent's ``sys.path``); the executor tests run real, short iiwa tracking runs (nominal FL, 0.05 s). This module
imports no pydrake at the top, so a spawned worker that only needs :func:`square` starts fast.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import pytest

from fl_drake.robustness import FailureOrigin, SweepProgress, SweepRecord, run_sweep


@dataclass(frozen=True)
class Point:
    """A test config: ``square`` returns ``x**2`` after ``delay_s``.

    ``fail``: raise. ``fail_if``: raise if that file exists (a recomputation after resume fails visibly).
    ``crash_unless``: if that file does not exist, create it and kill the worker process (``os._exit``).
    """

    x: float
    delay_s: float = 0.0
    fail: bool = False
    fail_if: str = ""
    crash_unless: str = ""


@dataclass(frozen=True)
class Unlisted:
    """A config type without an entry in RUNNERS."""

    x: float = 1.0


@dataclass(frozen=True)
class Holder:
    """A config with an arbitrary field (to build unpicklable / non-JSON configs)."""

    value: object


def square(config: Point) -> dict[str, object]:
    """Runner of :class:`Point`."""
    if config.crash_unless and not os.path.exists(config.crash_unless):
        open(config.crash_unless, "w").close()
        os._exit(3)
    if config.fail_if and os.path.exists(config.fail_if):
        raise RuntimeError(f"flag file {config.fail_if} exists")
    time.sleep(config.delay_s)
    if config.fail:
        raise RuntimeError(f"point {config.x} fails")
    return {"square": config.x**2, "pid": os.getpid(), "openblas": os.environ.get("OPENBLAS_NUM_THREADS")}


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def threads():
    with ThreadPoolExecutor(max_workers=2) as pool:
        yield pool


@pytest.fixture(scope="module")
def iiwa():
    """Two short iiwa runs and their metrics computed in this process (the sweep must return the same)."""
    from fl_drake.experiments import IiwaTrackingConfig, run_iiwa_tracking

    configs = [IiwaTrackingConfig(controller="nominal", duration_s=0.05, seed=seed) for seed in (0, 1)]
    expected = [run_iiwa_tracking(c).metrics() for c in configs]
    return configs, expected


def _check_iiwa(records, configs, expected):
    assert [r.index for r in records] == [0, 1]
    assert all(isinstance(r, SweepRecord) and r.ok for r in records), [r.error for r in records]
    for record, config, metrics in zip(records, configs, expected, strict=True):
        assert record.config is config
        assert record.runner == "fl_drake.experiments.iiwa_tracking:run_iiwa_tracking"
        assert record.wall_time_s > 0
        for name in ("rms_error", "max_error", "final_period_rms_error"):
            assert record.result[name] == pytest.approx(metrics[name], rel=1e-9, abs=1e-15)
        assert record.result["config"]["seed"] == config.seed
        assert record.result["controller"] == "nominal"
    assert records[0].key != records[1].key
    assert records[0].result["rms_error"] != records[1].result["rms_error"]  # different seeds, different runs


def test_default_local_pool_runs_iiwa_points(iiwa, tmp_path):
    configs, expected = iiwa
    records = run_sweep(configs, progress=False, results=tmp_path / "sweep.jsonl")
    _check_iiwa(records, configs, expected)
    assert sorted(line["index"] for line in _lines(tmp_path / "sweep.jsonl")) == [0, 1]
    assert all(line["pid"] != os.getpid() for line in _lines(tmp_path / "sweep.jsonl"))


def test_dask_cluster_runs_the_same_points(iiwa):
    distributed = pytest.importorskip("distributed")
    configs, expected = iiwa
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            records = run_sweep(configs, executor=client.get_executor(), progress=False)
    _check_iiwa(records, configs, expected)


def test_default_pool_sets_one_blas_thread_and_restores_the_parent(monkeypatch):
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    records = run_sweep([Point(2.0), Point(3.0)], runner=square, progress=False)
    assert [r.result["square"] for r in records] == [4.0, 9.0]
    assert [r.result["openblas"] for r in records] == ["1", "1"]
    assert all(r.result["pid"] != os.getpid() for r in records)
    assert os.environ["OPENBLAS_NUM_THREADS"] == "4"


def test_raising_point_is_recorded_and_the_other_succeeds(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    records = run_sweep([Point(3.0, fail=True), Point(2.0)], threads, progress=False, results=path, runner=square)
    bad, good = records
    assert good.ok and good.result["square"] == 4.0 and good.error is None
    assert not bad.ok and bad.result is None
    assert bad.error.type == "RuntimeError"
    assert bad.error.message == "point 3.0 fails"
    assert bad.error.origin == FailureOrigin.RUNNER
    assert "Traceback" in bad.error.traceback and "in square" in bad.error.traceback
    stored = {line["index"]: line for line in _lines(path)}
    assert stored[0]["error"]["type"] == "RuntimeError" and stored[1]["error"] is None


def test_resume_recomputes_only_missing_points(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    flags = [tmp_path / f"flag{i}" for i in range(3)]
    configs = [Point(float(i), fail_if=str(flag)) for i, flag in enumerate(flags)]
    first = run_sweep(configs, threads, progress=False, results=path, runner=square)
    assert [r.result["square"] for r in first] == [0.0, 1.0, 4.0]
    keep = next(line for line in path.read_text().splitlines(keepends=True) if json.loads(line)["index"] == 0)
    path.write_text(keep)  # as if killed after the first record
    flags[0].touch()  # recomputing point 0 would now fail
    second = run_sweep(configs, threads, progress=False, results=path, runner=square)
    assert [r.index for r in second] == [0, 1, 2]
    assert all(r.ok for r in second)
    assert second[0] == first[0]  # read back from the file: same result, same wall time
    assert [r.result["square"] for r in second] == [0.0, 1.0, 4.0]
    assert len(_lines(path)) == 3
    for flag in flags:
        flag.touch()  # nothing may be recomputed now
    third = run_sweep(configs, threads, progress=False, results=path, runner=square)
    assert third == second  # fresh records of the second run equal the same records read back
    assert len(_lines(path)) == 3


def test_failed_points_are_retried_only_when_asked(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    flag = tmp_path / "flag"
    flag.touch()
    configs = [Point(5.0, fail_if=str(flag))]
    assert not run_sweep(configs, threads, progress=False, results=path, runner=square)[0].ok
    flag.unlink()
    assert not run_sweep(configs, threads, progress=False, results=path, runner=square)[0].ok
    retried = run_sweep(configs, threads, progress=False, results=path, runner=square, retry_failed=True)
    assert retried[0].ok and retried[0].result["square"] == 25.0
    assert len(_lines(path)) == 2
    assert run_sweep(configs, threads, progress=False, results=path, runner=square)[0] == retried[0]


def test_corrupt_trailing_line_is_ignored_with_a_warning(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    first = run_sweep([Point(1.0), Point(2.0)], threads, progress=False, results=path, runner=square)
    with open(path, "a") as f:
        f.write('{"key": "0123", "index": 2, "res')  # a write cut by a kill
    configs = [Point(1.0), Point(2.0), Point(3.0)]
    with pytest.warns(RuntimeWarning, match="unreadable line"):
        records = run_sweep(configs, threads, progress=False, results=path, runner=square)
    assert records[:2] == first
    assert records[2].result["square"] == 9.0
    text = path.read_text().splitlines()
    assert len(text) == 4 and json.loads(text[-1])["index"] == 2  # the new record starts on its own line
    with pytest.warns(RuntimeWarning, match="unreadable line"):
        assert run_sweep(configs, threads, progress=False, results=path, runner=square) == records


def test_order_is_kept_when_points_finish_out_of_order(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    seen: list[SweepProgress] = []
    configs = [Point(1.0, delay_s=0.5), Point(2.0), Point(2.0)]  # the duplicate is computed once
    records = run_sweep(configs, threads, progress=seen.append, results=path, runner=square)
    assert [line["index"] for line in _lines(path)] == [1, 0]  # point 1 finished first
    assert [r.index for r in records] == [0, 1, 2]
    assert [r.result["square"] for r in records] == [1.0, 4.0, 4.0]
    assert records[1].key == records[2].key and records[0].key != records[1].key
    assert [p.done for p in seen] == [0, 1, 2, 3]
    assert all(p.total == 3 and p.failed == 0 and p.resumed == 0 for p in seen)
    assert seen[0].record is None and seen[0].eta_s is None and seen[-1].finished
    assert seen[1].record == records[1] and seen[1].eta_s == pytest.approx(seen[1].elapsed_s, rel=1e-9)


def test_progress_line_on_stderr(threads, capsys, monkeypatch):
    run_sweep([Point(1.0)], threads, progress=False, runner=square)
    assert capsys.readouterr().err == ""
    run_sweep([Point(1.0), Point(2.0, fail=True)], threads, runner=square)
    assert "sweep: 2/2 done, 1 failed, elapsed 0:00:00, ETA 0:00:00\n" in capsys.readouterr().err

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    run_sweep([Point(1.0), Point(2.0)], threads, runner=square)
    text = terminal.getvalue()
    assert text.count("\r") == 3 and text.endswith("\n") and text.count("\n") == 1
    assert "sweep: 0/2 done" in text and "sweep: 2/2 done, 0 failed" in text


def test_dead_worker_fails_its_points_and_resume_recomputes_them(threads, tmp_path):
    path = tmp_path / "sweep.jsonl"
    configs = [Point(2.0, crash_unless=str(tmp_path / "crashed")), Point(3.0, delay_s=0.5)]
    broken = run_sweep(configs, progress=False, results=path, runner=square)
    assert not broken[0].ok and broken[0].error.origin == FailureOrigin.EXECUTOR
    assert broken[0].error.type == "concurrent.futures.process.BrokenProcessPool"
    assert broken[0].wall_time_s is None
    assert broken[1].ok or broken[1].error.type == "concurrent.futures.process.BrokenProcessPool"
    assert len(_lines(path)) == 2
    resumed = run_sweep(configs, threads, progress=False, results=path, runner=square)
    assert [r.result["square"] for r in resumed] == [4.0, 9.0]


def test_bad_arguments_raise_value_error(tmp_path):
    good = [Point(1.0)]
    with pytest.raises(ValueError, match=r"^configs: expected a sequence"):
        run_sweep(Point(x) for x in (1.0, 2.0))
    with pytest.raises(ValueError, match=r"^configs: expected a sequence"):
        run_sweep(Point(1.0), runner=square)
    with pytest.raises(ValueError, match=r"^configs\[1\]: expected a picklable run config"):
        run_sweep([Point(1.0), Holder(threading.Lock())], runner=square)
    with pytest.raises(ValueError, match=r"^configs\[0\]\.value\[1\]: expected data convertible to JSON"):
        run_sweep([Holder((1.0, 2j))], runner=square)
    with pytest.raises(ValueError, match=r"^configs\[0\]: expected a config type listed in .*RUNNERS"):
        run_sweep([Unlisted()])
    with pytest.raises(ValueError, match=r"^results: expected a path to a JSON-lines file, received a directory"):
        run_sweep(good, results=tmp_path, runner=square)
    with pytest.raises(ValueError, match=r"^results: expected None or a path"):
        run_sweep(good, results=3, runner=square)
    with pytest.raises(ValueError, match=r"^runner: expected a module-level callable"):
        run_sweep(good, runner=lambda c: c)
    with pytest.raises(ValueError, match=r"^runner: expected an importable"):
        run_sweep(good, runner="test_sweep:no_such_function")
    with pytest.raises(ValueError, match=r"^executor: expected None or a concurrent.futures.Executor"):
        run_sweep(good, executor="local", runner=square)
    with pytest.raises(ValueError, match=r"^progress: expected True, False or a callable"):
        run_sweep(good, progress="yes", runner=square)
    with pytest.raises(ValueError, match=r"^retry_failed: expected a bool"):
        run_sweep(good, runner=square, retry_failed=1)


def test_key_is_stable_and_depends_on_config_and_runner(threads):
    one = run_sweep([Point(1.0), Point(1), replace(Point(1.0), delay_s=0.01)], threads, progress=False, runner=square)
    assert one[0].key == one[1].key != one[2].key  # 1 and 1.0 are the same point; any other field is not
    again = run_sweep([Point(1.0)], threads, progress=False, runner="test_sweep:square")
    assert again[0].key == one[0].key
    text = ('{"config":{"crash_unless":"","delay_s":0,"fail":false,"fail_if":"","x":1},"config_type":"Point",'
            '"runner":"test_sweep:square"}')  # canonical JSON written out by hand (sorted keys, no spaces)
    assert one[0].key == hashlib.sha256(text.encode()).hexdigest()
    assert run_sweep([], threads, progress=False, runner=square) == []
