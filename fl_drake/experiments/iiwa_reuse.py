"""Reuse of a learned GP: learn on one task, save the GP, start another task from it ("warm") or from scratch.

:func:`run_iiwa_reuse` runs the learned controller on ``source`` (default: the default task), saves its final GP
(:meth:`~fl_drake.experiments.iiwa_results.TrackingResult.save_gp`: the GP file carries the robot, joint names,
input layout, period and dimensions), then runs ``target`` twice -- with ``initial_gp`` set to that file (warm) and
without (from scratch) -- and reports the first-second and final-period errors of both. A file learned for another
robot, input layout or period is refused by :func:`fl_drake.residual.load_residual_gp` before anything runs
(:class:`~fl_drake.learning.GPFileError`).

:func:`other_task` is the default second task: the same centre, amplitudes × 0.75, a 5-s base period
(frequencies × 0.8).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fl_drake import _validation as v
from fl_drake.choices import Controller
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.experiments.iiwa_results import TrackingResult
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking

__all__ = ["ReuseResult", "other_task", "run_iiwa_reuse"]


def other_task(task: SinusoidalTrajectoryConfig | None = None, amplitude_factor: float = 0.75,
               period_factor: float = 1.25) -> SinusoidalTrajectoryConfig:
    """A second task of the same robot: amplitudes × ``amplitude_factor``, base period × ``period_factor``.

    Parameters
    ----------
    task : SinusoidalTrajectoryConfig, optional
        The first task; default :meth:`SinusoidalTrajectoryConfig.iiwa_default`.
    amplitude_factor, period_factor : float
        Scale factors, > 0.
    """
    task = SinusoidalTrajectoryConfig.iiwa_default() if task is None else task
    a = v.positive("other_task", "amplitude_factor", amplitude_factor)
    p = v.positive("other_task", "period_factor", period_factor)
    return replace(task, amplitude=tuple(a * x for x in task.amplitude), base_period_s=p * task.base_period_s)


@dataclass(frozen=True)
class ReuseResult:
    """The three runs of :func:`run_iiwa_reuse`.

    Attributes
    ----------
    source : TrackingResult
        The learned run whose final GP was saved.
    warm, scratch : TrackingResult
        The target task started from the saved GP, and from an empty one.
    gp_path : Path
        The GP file.
    """

    source: TrackingResult
    warm: TrackingResult
    scratch: TrackingResult
    gp_path: Path

    def first_second_rms(self, which: str) -> np.ndarray:
        """``(n,)`` RMS error over the first second of ``"warm"`` or ``"scratch"`` [rad].

        Parameters
        ----------
        which : str
            ``"warm"`` (started from the saved GP) or ``"scratch"``.
        """
        return self._run(which).rms_error_over(0.0, 1.0)

    def final_period_rms(self, which: str) -> np.ndarray:
        """``(n,)`` final-period RMS error of ``"warm"`` or ``"scratch"`` [rad].

        Parameters
        ----------
        which : str
            ``"warm"`` (started from the saved GP) or ``"scratch"``.
        """
        return self._run(which).final_period_rms_error

    def _run(self, which: str) -> TrackingResult:
        if which not in ("warm", "scratch"):
            raise v.fail("ReuseResult", "which", "'warm' or 'scratch'", which)
        return self.warm if which == "warm" else self.scratch

    def metrics(self) -> dict[str, object]:
        """JSON-ready: the source's and both target runs' metrics, and the GP file."""
        return {"gp_path": str(self.gp_path), "source": self.source.metrics(), "warm": self.warm.metrics(),
                "scratch": self.scratch.metrics()}


def run_iiwa_reuse(source: IiwaTrackingConfig | None = None, target: IiwaTrackingConfig | None = None,
                   gp_path: str | Path | None = None,
                   progress: Callable[[str, float], None] | None = None) -> ReuseResult:
    """Learn on ``source``, save the GP, run ``target`` warm and from scratch (see the module docstring).

    Parameters
    ----------
    source : IiwaTrackingConfig, optional
        The first task (controller forced to ``"learned"``); default ``IiwaTrackingConfig()``.
    target : IiwaTrackingConfig, optional
        The second task; default ``source`` on :func:`other_task`. Its ``initial_gp`` is set for the warm run and
        cleared for the scratch run.
    gp_path : str or Path, optional
        Where to save the GP; default a file in a new temporary directory.
    progress : callable, optional
        ``progress(run, fraction)`` with run ``"source"``, ``"warm"``, ``"scratch"``.

    Returns
    -------
    ReuseResult
    """
    source = IiwaTrackingConfig() if source is None else v.instance("run_iiwa_reuse", "source", source,
                                                                    IiwaTrackingConfig)
    source = replace(source, controller=Controller.LEARNED, initial_gp=None)
    if target is None:
        target = replace(source, trajectory=other_task(source.trajectory))
    target = replace(v.instance("run_iiwa_reuse", "target", target, IiwaTrackingConfig), controller=Controller.LEARNED)
    path = Path(tempfile.mkdtemp(prefix="fl_drake_gp_")) / "iiwa_gp.npz" if gp_path is None else Path(gp_path)

    def callback(name: str) -> Callable[[float], None] | None:
        return None if progress is None else (lambda fraction: progress(name, fraction))

    learned = run_iiwa_tracking(source, callback("source"))
    learned.save_gp(path)
    warm = run_iiwa_tracking(replace(target, initial_gp=path), callback("warm"))
    scratch = run_iiwa_tracking(replace(target, initial_gp=None), callback("scratch"))
    return ReuseResult(source=learned, warm=warm, scratch=scratch, gp_path=path)
