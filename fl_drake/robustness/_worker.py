"""What runs in a worker: :func:`run_point` (internal module of :mod:`fl_drake.robustness`).

Imports neither numpy nor pydrake: a spawned worker unpickles :func:`run_point` (importing this module) and runs
:func:`initialize_worker` before the first runner imports numpy.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time

from fl_drake.choices import FailureOrigin
from fl_drake.robustness._records import SweepError, to_json
from fl_drake.robustness._runners import resolve

__all__ = ["THREAD_VARIABLES", "initialize_worker", "run_point", "result_to_json"]

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS",)
"""Environment variables set to ``"1"`` in every worker of the default pool (one BLAS thread per process)."""


def initialize_worker() -> None:
    """Initializer of the default process pool: one BLAS thread per worker (set before numpy loads)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"


def result_to_json(result: object) -> object:
    """A runner's return value as JSON-ready data.

    ``result.summary()`` if it has such a method, else ``result.metrics()``, else the dataclass fields; then
    :func:`fl_drake.robustness._records.to_json` (numpy arrays as lists, enums as values, ...).

    Parameters
    ----------
    result : object
        What the runner returned (None stays None).
    """
    for name in ("summary", "metrics"):
        method = None if isinstance(result, type) else getattr(result, name, None)
        if callable(method):
            return to_json(method(), f"result.{name}()")
    if dataclasses.is_dataclass(result) and not isinstance(result, type):
        return to_json({f.name: getattr(result, f.name) for f in dataclasses.fields(result)}, "result")
    return to_json(result, "result")


def run_point(runner: str, config: object) -> dict[str, object]:
    """Run one point and report plain data; never raises for a failure of the runner.

    Parameters
    ----------
    runner : str
        Import path ``"module:function"`` of the runner.
    config : object
        The run config.

    Returns
    -------
    dict
        ``{"result", "error", "wall_time_s", "host", "pid"}``: ``result`` JSON-ready (None on failure), ``error``
        None or :meth:`SweepError.to_json` (origin ``"executor"`` if the runner could not be imported, ``"runner"``
        if it raised or returned something not convertible to JSON), ``wall_time_s`` of the runner call [s]
        (None if it was never called).
    """
    result = error = wall = None
    try:
        function = resolve(runner)
    except Exception as exc:  # an environment problem of this worker: recomputed on resume
        error = SweepError.from_exception(exc, FailureOrigin.EXECUTOR).to_json()
    else:
        start = time.perf_counter()
        try:
            result = result_to_json(function(config))
        except Exception as exc:
            error = SweepError.from_exception(exc, FailureOrigin.RUNNER).to_json()
        wall = time.perf_counter() - start
    return {"result": result, "error": error, "wall_time_s": wall, "host": socket.gethostname(), "pid": os.getpid()}
