"""The paper's first experiment, the iiwa 7 preset: a KUKA iiwa 7 tracking sinusoids with a mismatched model.

:class:`IiwaTrackingConfig` is :class:`~fl_drake.experiments.TrackingConfig` (the experiment for any fully actuated
robot, :mod:`fl_drake.experiments.tracking`) with the iiwa defaults: no model stated = the iiwa 7, the paper's
7-joint task, ``friction=True`` = the iiwa's friction. :func:`run_iiwa_tracking` and :func:`run_iiwa_comparison`
run it (:func:`~fl_drake.experiments.run_tracking` / :func:`~fl_drake.experiments.run_tracking_comparison`).

Defaults: the GP input is ``(q, q̇, u)`` with the commanded acceleration ``u`` (queries are at ``(q_k, q̇_k, u_k)``,
so data lie where the queries are and no finite-difference noise enters the input); the mismatch is drawn with
``distribution="signs"`` (every mass, COM coordinate and principal second moment off by exactly ±mismatch, the
paper's "deviation of about 20 %"); the estimator and the GP noise follow the stated sensor (the rule and its
measured table: :class:`fl_drake.config.SensingConfig`). So
``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20), friction=True)`` is all a user with a 20-bit encoder
states. :meth:`IiwaTrackingConfig.paper` is the paper's own learning
configuration, ``X = (q, q̇, q̈)`` from central differences (it degrades with a quantised encoder: the
finite-difference noise enters the input, errors in variables).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

from fl_drake import _validation as v
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.experiments.iiwa_results import IiwaComparison, TrackingResult
from fl_drake.experiments.tracking import TrackingConfig, run_tracking, run_tracking_comparison

__all__ = ["IiwaComparison", "IiwaTrackingConfig", "TrackingResult", "run_iiwa_comparison", "run_iiwa_tracking"]

_IIWA_JOINTS = 7


@dataclass(frozen=True)
class IiwaTrackingConfig(TrackingConfig):
    """The iiwa 7 preset of :class:`~fl_drake.experiments.TrackingConfig`: the same fields, the iiwa defaults.

    No ``model_path`` / ``model_builder`` = the iiwa 7 (7 joints, base ``iiwa_link_0`` welded), the trajectory
    :meth:`~fl_drake.config.trajectory.SinusoidalTrajectoryConfig.iiwa_default`; a ``model_path`` or
    ``model_builder`` still serves any fully actuated robot (as :class:`TrackingConfig`).

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig or None
        Desired motion; default the iiwa task (7 joints); None = the model's :func:`model_trajectory`.

    Other Parameters
    ----------------
    duration_s, ee_stride
        As :class:`~fl_drake.experiments.TrackingConfig`.
    controller, mismatch, seed, distribution, period_s, plant_time_step_s, gains, encoder_bits
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    sensing, estimator, learning
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    friction, disturbances, payload, adaptive_gains, initial_gp, model_path, model_builder, weld_frame
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    end_effector_frame, log_period_s, log_training, nominal_model_path
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    """

    trajectory: SinusoidalTrajectoryConfig | None = field(default_factory=SinusoidalTrajectoryConfig.iiwa_default)

    PRESET_MODEL: ClassVar[str | None] = "iiwa7"

    def __post_init__(self) -> None:
        if self.trajectory is None and self.is_default_model:
            object.__setattr__(self, "trajectory", SinusoidalTrajectoryConfig.iiwa_default())
        super().__post_init__()
        o = "IiwaTrackingConfig"
        if self.is_default_model:
            if self.trajectory.num_joints != _IIWA_JOINTS:
                raise v.fail(o, "trajectory", f"{_IIWA_JOINTS} joints", f"{self.trajectory.num_joints} joints")
            self.gains.as_arrays(_IIWA_JOINTS)  # raises ValueError naming FLGains.kp / .kd on a wrong length


def run_iiwa_tracking(config: IiwaTrackingConfig | None = None,
                      progress: Callable[[float], None] | None = None) -> TrackingResult:
    """Simulate one run of the iiwa preset: :func:`~fl_drake.experiments.run_tracking` of an IiwaTrackingConfig.

    Parameters
    ----------
    config : IiwaTrackingConfig, optional
        The run; None = ``IiwaTrackingConfig()``.
    progress : callable, optional
        Called with the simulated fraction in (0, 1] about once per simulated second.

    Returns
    -------
    TrackingResult
        Time series and metrics.
    """
    config = IiwaTrackingConfig() if config is None else config
    v.instance("run_iiwa_tracking", "config", config, IiwaTrackingConfig)
    return run_tracking(config, progress)


def run_iiwa_comparison(
    config: IiwaTrackingConfig | None = None,
    controllers: Sequence[str] = ("nominal", "learned", "oracle"),
    progress: Callable[[str, float], None] | None = None,
) -> IiwaComparison:
    """Run the iiwa preset once per controller: :func:`~fl_drake.experiments.run_tracking_comparison`.

    Parameters
    ----------
    config : IiwaTrackingConfig, optional
        The shared settings (None = ``IiwaTrackingConfig()``); its ``controller`` field is replaced per run.
    controllers : sequence of str
        :class:`~fl_drake.choices.Controller` values, run in this order.
    progress : callable, optional
        Called as ``progress(controller, fraction)`` during each run.

    Returns
    -------
    IiwaComparison
        The results by controller.
    """
    config = IiwaTrackingConfig() if config is None else config
    v.instance("run_iiwa_comparison", "config", config, IiwaTrackingConfig)
    return run_tracking_comparison(config, controllers, progress)
