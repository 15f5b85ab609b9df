"""The paper's first experiment: a KUKA iiwa 7 tracking sinusoids with a mismatched model, with and without learning.

:func:`run_iiwa_tracking` builds the tracking Diagram (:func:`fl_drake.diagrams.build_tracking_diagram`) of one
:class:`IiwaTrackingConfig`, simulates it and returns a :class:`~fl_drake.experiments.iiwa_results.TrackingResult`;
:func:`run_iiwa_comparison` runs several controllers on the same task, mismatch, seed and sensing.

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

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from pydrake.systems.analysis import Simulator

from fl_drake import _validation as v
from fl_drake._blas import single_threaded_blas
from fl_drake.choices import AccelerationInput, AccelerationScale, Controller
from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.controller.feedback_linearization import effort_limits
from fl_drake.diagrams.tracking import TrackingDiagram, build_tracking_diagram
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.experiments.iiwa_results import IiwaComparison, TrackingResult, payload_metrics
from fl_drake.learning import GPConfig

__all__ = ["IiwaComparison", "IiwaTrackingConfig", "TrackingResult", "run_iiwa_comparison", "run_iiwa_tracking"]

_IIWA_JOINTS = 7


@dataclass(frozen=True)
class IiwaTrackingConfig(TrackingDiagramConfig):
    """One tracking run: a :class:`~fl_drake.diagrams.TrackingDiagramConfig` plus its duration and reporting.

    Every field of the diagram config applies (``sensing``, ``estimator``, ``learning``, ``disturbances``,
    ``payload``, ``friction``, ``gains``, ``trajectory``, ``controller``, ``mismatch``, ``seed``,
    ``distribution``, ``period_s``, ...). The default model is the iiwa 7 (7 joints); a ``model_path`` or
    ``model_builder`` serves any fully actuated robot.

    Parameters
    ----------
    duration_s : float
        Simulated time [s], > 0.
    ee_stride : int
        Report the end-effector path every ``ee_stride`` control periods, >= 1.

    Other Parameters
    ----------------
    trajectory, controller, mismatch, seed, distribution, period_s, plant_time_step_s, gains, encoder_bits
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    sensing, estimator, learning
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    friction, disturbances, payload, adaptive_gains, initial_gp, model_path, model_builder, weld_frame
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    end_effector_frame, log_period_s, log_training
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    """

    duration_s: float = 20.0
    ee_stride: int = 10

    def __post_init__(self) -> None:
        super().__post_init__()
        o = "IiwaTrackingConfig"
        object.__setattr__(self, "duration_s", v.positive(o, "duration_s", self.duration_s, unit="s"))
        object.__setattr__(self, "ee_stride", v.integer(o, "ee_stride", self.ee_stride, 1))
        if self.is_default_model:
            if self.trajectory.num_joints != _IIWA_JOINTS:
                raise v.fail(o, "trajectory", f"{_IIWA_JOINTS} joints", f"{self.trajectory.num_joints} joints")
            self.gains.as_arrays(_IIWA_JOINTS)  # raises ValueError naming FLGains.kp / .kd on a wrong length
        if self.payload is not None and self.payload.attach_at_s > self.duration_s:
            raise v.fail(o, "payload", f"a payload attached within the run (attach_at_s <= {self.duration_s:g} s)",
                         self.payload)

    @classmethod
    def paper(cls, **overrides: object) -> IiwaTrackingConfig:
        """The paper's learning configuration: ``X = (q, q̇, q̈)`` with q̈ from central differences.

        Training pairs ``X = (q, q̇, q̈)``, ``Y = M̂(u − q̈) + ε``; queries at ``(q_k, q̇_k, u_k)``; central
        differences; GP noise variance 1e-4 (scaled units); the acceleration block of the input scaled by one
        common scale (without which this pairing never starts learning, see :mod:`fl_drake.residual.residual_gp`).

        Parameters
        ----------
        **overrides
            Any field (``learning`` and ``estimator`` included).
        """
        options = {"learning": ResidualLearningConfig(acceleration_input=AccelerationInput.MEASURED,
                                                      acceleration_scale=AccelerationScale.COMMON,
                                                      gp=GPConfig(noise_variance=1e-4)),
                   "estimator": EstimatorConfig()}
        options.update(overrides)
        return cls(**options)


def run_iiwa_tracking(config: IiwaTrackingConfig, progress: Callable[[float], None] | None = None) -> TrackingResult:
    """Simulate one tracking run.

    With a payload the simulation stops at ``payload.attach_at_s``, the payload joins the true plant's last link
    (:meth:`~fl_drake.diagrams.TrackingDiagram.attach_payload`) and the run continues.

    Parameters
    ----------
    config : IiwaTrackingConfig
        The run (sensor-aware defaults are applied; the result carries the resolved config).
    progress : callable, optional
        Called with the simulated fraction in (0, 1] about once per simulated second.

    Returns
    -------
    TrackingResult
        Time series and metrics.

    Raises
    ------
    ValueError
        A config that does not fit its model, or a GP file that does not fit the run
        (:class:`~fl_drake.learning.GPFileError`), before anything is simulated.
    """
    v.instance("run_iiwa_tracking", "config", config, IiwaTrackingConfig)
    tracking = build_tracking_diagram(config)
    simulator = Simulator(tracking.diagram)
    context = simulator.get_mutable_context()
    tracking.set_initial_state(context)
    simulator.Initialize()
    duration = float(config.duration_s)
    stops = sorted({*np.arange(1.0, duration, 1.0).tolist(), duration})
    attach = None if config.payload is None else config.payload.attach_at_s
    start = time.perf_counter()
    if attach is not None and attach <= 0.0:
        tracking.attach_payload(context)
        attach = None
    with single_threaded_blas():  # one BLAS thread for the loop's small GP matrices (fl_drake._blas)
        for stop in stops:
            if attach is not None and attach <= stop:
                simulator.AdvanceTo(attach)
                tracking.attach_payload(context)
                attach = None
            simulator.AdvanceTo(stop)
            if progress is not None:
                progress(stop / duration)
    wall = time.perf_counter() - start
    return _result(tracking, context, config, wall)


def _result(tracking: TrackingDiagram, context: object, config: IiwaTrackingConfig, wall: float) -> TrackingResult:
    n = tracking.plant.num_positions()
    logs = tracking.logs(context)
    t, q, q_d = logs["t"], logs["state"][:, :n], logs["desired"][:, :n]
    tau, eps = logs["torque"], logs["correction"]
    error = q - q_d
    duration = float(config.duration_s)
    period = min(config.trajectory.base_period_s, duration)
    final = t >= duration - period - 1e-9
    limits = effort_limits(tracking.plant)
    saturated = np.any(np.abs(tau) >= limits * (1.0 - 1e-12), axis=1)
    plant = tracking.plant
    plant_context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(tracking.end_effector_frame)
    rows = np.arange(0, t.size, config.ee_stride)
    ee_desired, ee_actual = np.empty((rows.size, 3)), np.empty((rows.size, 3))
    for j, i in enumerate(rows):
        plant.SetPositions(plant_context, q_d[i])
        ee_desired[j] = frame.CalcPoseInWorld(plant_context).translation()
        plant.SetPositions(plant_context, q[i])
        ee_actual[j] = frame.CalcPoseInWorld(plant_context).translation()
    gp = tracking.gp(context)
    payload = None
    if config.payload is not None:
        payload = payload_metrics(t, error, config.payload.attach_at_s, config.trajectory.base_period_s)
    return TrackingResult(
        t=t, q=q, q_d=q_d, tau=tau, eps=eps,
        rms_error=np.sqrt(np.mean(error**2, axis=0)), max_error=np.max(np.abs(error), axis=0),
        final_period_rms_error=np.sqrt(np.mean(error[final] ** 2, axis=0)), final_period_s=period,
        ee_time=t[rows], ee_desired=ee_desired, ee_actual=ee_actual,
        saturation_fraction=float(np.mean(saturated)), gp_samples=0 if gp is None else int(gp.n_samples),
        wall_time_s=wall, real_time_factor=duration / wall if wall > 0 else math.inf,
        config=tracking.config, perturbation=tracking.perturbation, payload=payload,
        gp=None if gp is None else gp.copy(), gp_metadata=tracking.gp_metadata,
    )


def run_iiwa_comparison(
    config: IiwaTrackingConfig,
    controllers: Sequence[str] = ("nominal", "learned", "oracle"),
    progress: Callable[[str, float], None] | None = None,
) -> IiwaComparison:
    """Run ``config`` once per controller (same task, mismatch, seed, sensing, disturbances and payload).

    Parameters
    ----------
    config : IiwaTrackingConfig
        The shared settings; its ``controller`` field is replaced per run.
    controllers : sequence of str
        :class:`~fl_drake.choices.Controller` values, run in this order.
    progress : callable, optional
        Called as ``progress(controller, fraction)`` during each run.

    Returns
    -------
    IiwaComparison
        The results by controller.
    """
    names = tuple(controllers)
    valid = tuple(m.value for m in Controller)
    if not names or any(name not in valid for name in names):
        raise ValueError(f"controllers: expected a non-empty sequence of {valid}, received {controllers!r}")
    results = {}
    for name in names:
        callback = None if progress is None else (lambda f, name=name: progress(name, f))
        results[name] = run_iiwa_tracking(replace(config, controller=name), callback)
    return IiwaComparison(results=results)
