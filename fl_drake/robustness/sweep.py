"""Robustness sweeps: many independent runs on any :class:`concurrent.futures.Executor`, streamed and resumable.

A sweep is a sequence of *picklable run configs* -- frozen dataclasses of floats, ints, strings, tuples, enums and
paths, never pydrake objects (Diagrams, MultibodyPlants, Contexts and, in pydrake 1.51, ``PiecewisePolynomial``
do not pickle). Each worker builds its own diagram from the config; results come back as plain JSON-ready data.
The function that runs a config comes from :data:`fl_drake.robustness.RUNNERS` (config type → runner import path)
or from ``runner=``.

Locally, on a process pool sized to the machine::

    from fl_drake.experiments import IiwaTrackingConfig
    from fl_drake.robustness import run_sweep

    if __name__ == "__main__":  # the pool's spawned workers re-import the main module
        configs = [IiwaTrackingConfig(mismatch=m, seed=s) for m in (0.1, 0.2, 0.3) for s in range(10)]
        records = run_sweep(configs, results="sweep.jsonl")
        failed = [r for r in records if not r.ok]

On a Dask cluster (``pip install fl_drake[cluster]``; the workers need fl_drake and pydrake installed, and the
modules of any ``runner=`` importable)::

    from distributed import Client

    with Client("tcp://scheduler:8786") as client:  # or Client(LocalCluster(...))
        records = run_sweep(configs, executor=client.get_executor(), results="sweep.jsonl")

Any other executor works the same way (``ThreadPoolExecutor`` for debugging, a ``ProcessPoolExecutor`` you
configure yourself); run_sweep never shuts down an executor it was given.

Resume: with ``results=path`` every finished point is appended to ``path`` as one JSON line (flushed) the moment
it finishes. Running the same sweep again with the same file skips every point whose *key* is already there --
successes and runner failures (pass ``retry_failed=True`` to recompute those) -- and returns the full list in the
order of ``configs``. The key is the SHA-256 of the canonical JSON of the config (dataclasses as dicts, enums as
values, tuples as lists, paths as strings, numpy values as lists / numbers, integral floats as ints), its class
name and the runner's import path: changing any field or the runner makes a new point. Points whose worker died
(``BrokenProcessPool``, a killed Dask worker) are recorded with ``origin="executor"`` and always recomputed. An
unreadable line (a write cut by a kill) is skipped with a warning. One file must not be written by two sweeps at
the same time.

Failures: an exception in a runner is caught in the worker and recorded with its type, message and traceback; the
sweep goes on. If a worker process dies, the default pool is broken for good: the point that killed it, the
others it was running and every point not yet started are recorded as executor failures (rerun the same command
to compute them), every point already finished is kept. The default pool is not restarted, so a point that
crashes its worker every time cannot crash it again and again in one call.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing
import os
import pickle
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from fl_drake.robustness._progress import StderrProgress, SweepProgress
from fl_drake.robustness._records import (
    FailureOrigin,
    SweepError,
    SweepRecord,
    config_key,
    read_lines,
    to_json,
)
from fl_drake.robustness._runners import import_path, runner_for
from fl_drake.robustness._worker import THREAD_VARIABLES, initialize_worker, run_point

__all__ = ["run_sweep"]


@dataclass(frozen=True)
class _Point:
    index: int
    config: object
    config_json: object
    config_type: str
    runner: str
    key: str


def _points(configs: object, runner: object) -> list[_Point]:
    if isinstance(configs, str | bytes) or not isinstance(configs, Sequence):
        raise ValueError(f"configs: expected a sequence (list, tuple) of run configs, received {configs!r:.200}")
    fixed = None if runner is None else import_path(runner)
    points = []
    for index, config in enumerate(configs):
        where = f"configs[{index}]"
        try:
            pickle.dumps(config)
        except Exception as exc:
            raise ValueError(f"{where}: expected a picklable run config (no pydrake objects, lambdas or open "
                             f"resources), received {config!r:.200} ({type(exc).__name__}: {exc})") from None
        config_json = to_json(config, where)
        path = fixed if fixed is not None else runner_for(config, where)
        config_type = type(config).__qualname__
        points.append(_Point(index, config, config_json, config_type, path, config_key(config_json, config_type, path)))
    return points


def _results_path(results: object) -> Path | None:
    if results is None:
        return None
    if not isinstance(results, str | os.PathLike) or not os.fspath(results):
        raise ValueError(f"results: expected None or a path to a JSON-lines file, received {results!r}")
    path = Path(results)
    if path.is_dir():
        raise ValueError(f"results: expected a path to a JSON-lines file, received a directory {os.fspath(path)!r}")
    return path


def _progress_callback(progress: object) -> Callable[[SweepProgress], None] | None:
    if progress is True:
        return StderrProgress()
    if progress is False or progress is None:
        return None
    if not callable(progress):
        raise ValueError(f"progress: expected True, False or a callable(SweepProgress), received {progress!r}")
    return progress  # type: ignore[return-value]


@contextlib.contextmanager
def _one_thread_environment() -> Iterator[None]:
    """``OPENBLAS_NUM_THREADS=1`` in the parent while the default pool spawns its workers.

    A spawned worker re-imports the parent's main module (which usually imports numpy) *before* the pool's
    initializer runs, so the variable must already be in the environment the worker starts with.
    """
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _default_pool(pending: int, max_workers: int | None) -> cf.ProcessPoolExecutor:
    workers = max(1, min(max_workers or os.cpu_count() or 1, pending))
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=initialize_worker)


class _ResultsFile:
    """Appends one JSON line per record, flushed; opens lazily, first ending a cut last line."""

    def __init__(self, path: Path | None, missing_newline: bool) -> None:
        self._path = path
        self._missing_newline = missing_newline
        self._file: TextIO | None = None

    def write(self, line: str) -> None:
        if self._path is None:
            return
        if self._file is None:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self._path, "a", encoding="utf-8")  # noqa: SIM115 -- closed in close()
            if self._missing_newline:
                self._file.write("\n")
        self._file.write(line + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def _line(point: _Point, payload: dict[str, object]) -> str:
    return json.dumps({
        "key": point.key, "index": point.index, "config_type": point.config_type, "runner": point.runner,
        "config": point.config_json, "result": payload["result"], "error": payload["error"],
        "wall_time_s": payload["wall_time_s"], "host": payload["host"], "pid": payload["pid"],
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    })


def _record(point: _Point, line: dict[str, object]) -> SweepRecord:
    error = line.get("error")
    wall = line.get("wall_time_s")
    return SweepRecord(index=point.index, key=point.key, config=point.config, runner=point.runner,
                       result=line.get("result"), error=None if error is None else SweepError.from_json(error),
                       wall_time_s=None if wall is None else float(wall))


def _is_finished(line: dict[str, object], retry_failed: bool) -> bool:
    error = line.get("error")
    if error is None:
        return True
    return not retry_failed and isinstance(error, dict) and error.get("origin") != FailureOrigin.EXECUTOR


def _executor_failure(exc: BaseException) -> dict[str, object]:
    error = SweepError.from_exception(exc, FailureOrigin.EXECUTOR).to_json()
    return {"result": None, "error": error, "wall_time_s": None, "host": None, "pid": None}


def run_sweep(
    configs: Sequence[object],
    executor: cf.Executor | None = None,
    progress: bool | Callable[[SweepProgress], None] = True,
    results: str | os.PathLike[str] | None = None,
    *,
    runner: Callable[[object], object] | str | None = None,
    retry_failed: bool = False,
    max_workers: int | None = None,
) -> list[SweepRecord]:
    """Run every config (in parallel on ``executor``) and return one record per config, in the order of ``configs``.

    See the module docstring for local and Dask use and for resume.

    Parameters
    ----------
    configs : sequence
        Picklable run configs, each convertible to JSON (dataclasses of numbers, strings, tuples, enums, paths,
        numpy arrays, mappings, nested dataclasses). Equal configs (equal keys) are computed once and every one of
        them gets a record.
    executor : concurrent.futures.Executor, optional
        Where to run; default a local ``ProcessPoolExecutor`` with the ``spawn`` start method, ``os.cpu_count()``
        workers (at most the number of points to compute) and ``OPENBLAS_NUM_THREADS=1`` in every worker, shut
        down at the end. A Dask cluster: ``distributed.Client(address).get_executor()``. An executor you pass is
        not shut down.
    progress : bool or callable
        True: one updating line on stderr (points done / total, failures, elapsed, ETA) and a final line;
        False: nothing; a callable: called with a :class:`~fl_drake.robustness.SweepProgress` at the start and
        after every point (in the calling process).
    results : str or os.PathLike, optional
        JSON-lines file: every finished record is appended as it finishes, and points already in it are not
        recomputed. Missing parent directories are created.
    runner : callable or str, optional
        The function ``runner(config) -> result`` for every config, overriding :data:`fl_drake.robustness.RUNNERS`:
        a module-level function (pickled by name; the worker imports its module) or its path ``"module:function"``.
        Its result is converted to JSON in the worker: ``result.summary()`` if it exists, else
        ``result.metrics()``, else the dataclass fields, else the value itself.
    retry_failed : bool
        Also recompute points recorded in ``results`` with a runner failure (executor failures are always
        recomputed).
    max_workers : int, optional
        Size of the default local pool (>= 1; default ``os.cpu_count()``); ignored with an ``executor``.

    Returns
    -------
    list of SweepRecord
        ``records[i]`` is the record of ``configs[i]`` (``records[i].index == i``).

    Raises
    ------
    ValueError
        ``configs`` not a sequence, a config not picklable or not convertible to JSON, a config type without a
        runner, a bad ``runner``, ``executor``, ``progress`` or ``retry_failed``, ``results`` a directory.
    """
    points = _points(configs, runner)
    if executor is not None and not isinstance(executor, cf.Executor):
        raise ValueError(f"executor: expected None or a concurrent.futures.Executor, received {executor!r}")
    callback = _progress_callback(progress)
    if not isinstance(retry_failed, bool):
        raise ValueError(f"retry_failed: expected a bool, received {retry_failed!r}")
    if max_workers is not None and (isinstance(max_workers, bool) or not isinstance(max_workers, int)
                                    or max_workers < 1):
        raise ValueError(f"max_workers: expected None or an int >= 1, received {max_workers!r}")
    path = _results_path(results)
    previous, missing_newline = read_lines(path) if path is not None else ({}, False)

    records: list[SweepRecord | None] = [None] * len(points)
    by_key: dict[str, list[_Point]] = {}
    for point in points:
        by_key.setdefault(point.key, []).append(point)
    pending = []
    for key, group in by_key.items():
        line = previous.get(key)
        if line is not None and _is_finished(line, retry_failed):
            for point in group:
                records[point.index] = _record(point, line)
        else:
            pending.append(group[0])
    resumed = len(points) - sum(len(by_key[p.key]) for p in pending)
    start = time.perf_counter()
    computed = 0
    done = resumed
    failed = sum(not r.ok for r in records if r is not None)

    def report(record: SweepRecord | None) -> None:
        if callback is None:
            return
        elapsed = time.perf_counter() - start
        eta = elapsed / computed * (len(pending) - computed) if computed else None
        callback(SweepProgress(done=done, total=len(points), failed=failed, resumed=resumed, elapsed_s=elapsed,
                               eta_s=0.0 if not pending else eta, record=record))

    report(None)
    if not pending:
        return records  # type: ignore[return-value]

    own = executor is None
    pool = _default_pool(len(pending), max_workers) if own else executor
    out = _ResultsFile(path, missing_newline)
    futures: dict[cf.Future, _Point] = {}
    clean = False
    try:
        failed_at_submit: list[tuple[_Point, dict[str, object]]] = []
        with _one_thread_environment() if own else contextlib.nullcontext():
            for point in pending:
                try:
                    futures[pool.submit(run_point, point.runner, point.config)] = point
                except Exception as exc:  # e.g. BrokenProcessPool, an executor already shut down
                    failed_at_submit.append((point, _executor_failure(exc)))

        def finished() -> Iterator[tuple[_Point, dict[str, object]]]:
            yield from failed_at_submit
            for future in cf.as_completed(futures):
                try:
                    payload = future.result()
                except (Exception, cf.CancelledError) as exc:
                    payload = _executor_failure(exc)
                yield futures[future], payload

        for point, payload in finished():
            text = _line(point, payload)
            out.write(text)
            line = json.loads(text)
            computed += 1
            for rank, same in enumerate(by_key[point.key]):
                records[same.index] = record = _record(same, line)
                done += 1
                failed += not record.ok
                report(record if rank == 0 else None)
        clean = True
    finally:
        out.close()
        if not clean:
            for future in futures:
                future.cancel()
        if own:
            pool.shutdown(wait=clean, cancel_futures=True)
    return records  # type: ignore[return-value]
