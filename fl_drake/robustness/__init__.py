"""Robustness sweeps: :func:`run_sweep` runs picklable run configs on any ``concurrent.futures.Executor``.

Local process pool by default, a Dask cluster through ``distributed.Client(address).get_executor()``; records
stream to a JSON-lines file so an interrupted sweep resumes (see :mod:`fl_drake.robustness.sweep`).

:data:`RUNNERS` maps config types to the functions that run them, both as import paths; adding a sweepable
config type is one line there (``fl_drake/robustness/_runners.py``), or pass ``runner=`` to :func:`run_sweep`.
Importing this package imports neither numpy nor pydrake.
"""

from fl_drake.choices import FailureOrigin
from fl_drake.robustness._progress import SweepProgress
from fl_drake.robustness._records import SweepError, SweepRecord
from fl_drake.robustness._runners import RUNNERS
from fl_drake.robustness.sweep import run_sweep

__all__ = [
    "RUNNERS",
    "FailureOrigin",
    "SweepError",
    "SweepProgress",
    "SweepRecord",
    "run_sweep",
]
