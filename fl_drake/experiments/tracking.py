"""The fully actuated experiment for any robot: :class:`TrackingConfig`, :func:`run_tracking`.

A robot of your own is a model file (URDF/SDFormat, one actuator per joint: a URDF states one ``<transmission>``
per joint) and the frame welded to the world::

    from fl_drake import TrackingConfig, run_tracking

    result = run_tracking(TrackingConfig(model_path="my_arm.urdf", weld_frame="base", duration_s=10.0))
    print(result.rms_error)

The desired motion defaults to :func:`model_trajectory` (a slow sinusoid per joint inside its limits); the nominal
model is the file perturbed by ``(mismatch, seed)``, or your own model of the robot (``nominal_model_path``).
:func:`run_tracking_comparison` runs several controllers on the same task. The iiwa 7 preset of the paper is
:class:`~fl_drake.experiments.IiwaTrackingConfig` (:mod:`fl_drake.experiments.iiwa_tracking`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake import _validation as v
from fl_drake._blas import single_threaded_blas
from fl_drake.choices import AccelerationInput, AccelerationScale, Controller
from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.controller.feedback_linearization import effort_limits
from fl_drake.diagrams.tracking import TrackingDiagram, build_tracking_diagram
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.experiments.iiwa_results import IiwaComparison, TrackingResult, payload_metrics
from fl_drake.learning import GPConfig

__all__ = ["TrackingConfig", "model_trajectory", "run_tracking", "run_tracking_comparison"]

_PERIOD_S = 4.0
_MAX_AMPLITUDE = 0.4  # rad
_RANGE_FRACTION = 0.25
_SPEED_FRACTION = 0.5


def model_trajectory(plant: MultibodyPlant) -> SinusoidalTrajectoryConfig:
    """A default motion for a finalized plant's joints: one slow sinusoid per joint, inside its limits.

    Centre: the middle of each joint's position limits (0 for an unlimited joint); amplitude
    ``min(0.4 rad, 25 % of the range, 50 % of the velocity limit / ω0)``; harmonic 1 of a 4 s period
    (ω0 = π/2 rad/s).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized; its generalized positions are the joints.

    Returns
    -------
    SinusoidalTrajectoryConfig
        ``plant.num_positions()`` joints.
    """
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    finite = np.isfinite(lower) & np.isfinite(upper)
    center = np.where(finite, 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0)), 0.0)
    amplitude = np.where(finite, _RANGE_FRACTION * np.where(finite, upper - lower, 0.0), _MAX_AMPLITUDE)
    omega = 2.0 * math.pi / _PERIOD_S
    speed = np.resize(plant.GetVelocityUpperLimits(), center.size)
    amplitude = np.minimum(np.minimum(amplitude, _MAX_AMPLITUDE),
                           np.where(np.isfinite(speed), _SPEED_FRACTION * speed / omega, _MAX_AMPLITUDE))
    return SinusoidalTrajectoryConfig(center=tuple(center), amplitude=tuple(np.maximum(amplitude, 0.0)),
                                      harmonic=(1,) * center.size, base_period_s=_PERIOD_S)


@dataclass(frozen=True)
class TrackingConfig(TrackingDiagramConfig):
    """One tracking run of a fully actuated robot of your own: a diagram config plus its duration and reporting.

    Every field of :class:`~fl_drake.diagrams.TrackingDiagramConfig` applies (``model_path``, ``weld_frame``,
    ``nominal_model_path``, ``sensing``, ``estimator``, ``learning``, ``disturbances``, ``payload``, ``friction``,
    ``gains``, ``controller``, ``mismatch``, ``seed``, ...). The robot is stated: ``model_path`` (with
    ``weld_frame`` unless the file fixes its base) or ``model_builder``; the iiwa 7 is the preset
    :class:`~fl_drake.experiments.IiwaTrackingConfig`.

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig or None
        Desired motion; None = :func:`model_trajectory` of the model (resolved here, so the config carries it).
    duration_s : float
        Simulated time [s], > 0.
    ee_stride : int
        Report the end-effector path every ``ee_stride`` control periods, >= 1.

    Other Parameters
    ----------------
    controller, mismatch, seed, distribution, period_s, plant_time_step_s, gains, encoder_bits
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    sensing, estimator, learning
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    friction, disturbances, payload, adaptive_gains, initial_gp, model_path, model_builder, weld_frame
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    end_effector_frame, log_period_s, log_training, nominal_model_path
        As :class:`~fl_drake.diagrams.TrackingDiagramConfig`.
    """

    trajectory: SinusoidalTrajectoryConfig | None = None
    duration_s: float = 20.0
    ee_stride: int = 10

    PRESET_MODEL: ClassVar[str | None] = None
    """The model of a preset subclass when no model is stated (None: a model must be stated)."""

    def __post_init__(self) -> None:
        o = type(self).__name__
        if self.is_default_model and self.PRESET_MODEL is None:
            raise v.fail(o, "model_path", "a model file (or model_builder) of your robot; the iiwa 7 preset is "
                         "IiwaTrackingConfig", None)
        if self.trajectory is None:
            object.__setattr__(self, "trajectory", self._model_trajectory())
        super().__post_init__()
        object.__setattr__(self, "duration_s", v.positive(o, "duration_s", self.duration_s, unit="s"))
        object.__setattr__(self, "ee_stride", v.integer(o, "ee_stride", self.ee_stride, 1))
        if self.payload is not None and self.payload.attach_at_s > self.duration_s:
            raise v.fail(o, "payload", f"a payload attached within the run (attach_at_s <= {self.duration_s:g} s)",
                         self.payload)

    def _model_trajectory(self) -> SinusoidalTrajectoryConfig:
        o = type(self).__name__
        if self.model_path is not None and (not isinstance(self.model_path, str | Path)
                                            or not Path(self.model_path).is_file()):
            raise v.fail(o, "model_path", "an existing model file", str(self.model_path))
        if self.weld_frame is not None and not isinstance(self.weld_frame, str):
            raise v.fail(o, "weld_frame", "None or a frame name", self.weld_frame)
        if self.model_builder is not None and not callable(self.model_builder):
            raise v.fail(o, "model_builder", "a callable or None", self.model_builder)
        plant = MultibodyPlant(0.0)
        self.add_model(plant)
        plant.Finalize()
        return model_trajectory(plant)

    @classmethod
    def paper(cls, **overrides: object) -> TrackingConfig:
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


def run_tracking(config: TrackingConfig, progress: Callable[[float], None] | None = None) -> TrackingResult:
    """Simulate one tracking run.

    With a payload the simulation stops at ``payload.attach_at_s``, the payload joins the true plant's last link
    (:meth:`~fl_drake.diagrams.TrackingDiagram.attach_payload`) and the run continues.

    Parameters
    ----------
    config : TrackingConfig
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
    v.instance("run_tracking", "config", config, TrackingConfig)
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


def _result(tracking: TrackingDiagram, context: object, config: TrackingConfig, wall: float) -> TrackingResult:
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


def run_tracking_comparison(
    config: TrackingConfig,
    controllers: Sequence[str] = ("nominal", "learned", "oracle"),
    progress: Callable[[str, float], None] | None = None,
) -> IiwaComparison:
    """Run ``config`` once per controller (same task, mismatch, seed, sensing, disturbances and payload).

    Parameters
    ----------
    config : TrackingConfig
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
    v.instance("run_tracking_comparison", "config", config, TrackingConfig)
    results = {}
    for name in names:
        callback = None if progress is None else (lambda f, name=name: progress(name, f))
        results[name] = run_tracking(replace(config, controller=name), callback)
    return IiwaComparison(results=results)
