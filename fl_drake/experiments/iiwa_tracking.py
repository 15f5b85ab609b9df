"""The paper's first experiment: a KUKA iiwa 7 tracking sinusoids with a mismatched model, with and without learning.

:func:`run_iiwa_tracking` builds the tracking Diagram (:func:`fl_drake.diagrams.tracking.build_tracking_diagram`) for
one :class:`IiwaTrackingConfig`, simulates it and returns a :class:`TrackingResult`; :func:`run_iiwa_comparison`
runs several controllers (by default nominal, learned and oracle) on the same task and mismatch.

Default learning choices (measured, see the project's issue 4 report): the GP input is ``(q, q̇, u)`` with the
commanded acceleration ``u`` instead of the finite-difference ``q̈`` -- the query is ``(q_k, q̇_k, u_k)``, so the data
lie where the queries are, and no finite-difference noise enters the input. The mismatch is drawn with
``distribution="signs"``: every mass, COM coordinate and principal second moment is off by exactly ±mismatch (the
paper's "deviation of about 20 %"; "uniform" draws would average only half of it).

GP input scaling (:class:`fl_drake.diagrams.tracking.LearnerOptions`): ``q`` and ``q̇`` per joint by the task's
range, the acceleration block by one common scale, the largest task acceleration range (9.87 rad/s² here). With the
paper's input ``X = (q, q̇, q̈)`` (:meth:`IiwaTrackingConfig.paper`) the data sit at ``q̈`` and the queries at ``u``;
before anything is learned they differ by ``q̈ - u = -M⁻¹(ΔM u + Δn)`` (RMS 1.2-11.7 rad/s² on joints 1-6 and
8.3 rad/s² on the resting joint 7, whose per-joint scale would be 0.99 rad/s²). With per-joint acceleration scales
(``acceleration_scale="per_joint"``) that gap is ≈ 9 lengthscales on joint 7 and the paper's configuration never
starts learning (nominal/learned 1.0 on every joint); with the common scale it learns to the oracle.

Final-period RMS ratios, joints 1-6 (20 % mismatch, seed 0, 20 s; joint 7 rests), measured with
``fl-drake iiwa [--encoder-bits N] [--friction] [--gp-input measured]``:

===================================  ======================================  =======================
sensing, ``--gp-input``              nominal / learned                       learned / oracle
===================================  ======================================  =======================
ideal, ``commanded`` (default)       110, 368, 170, 253, 361, 275            1.01-1.14
ideal, ``measured`` (paper)          109, 366, 168, 252, 361, 270            1.02-1.15
20 bit + friction, ``commanded``     52, 141, 72, 68, 65, 29                 (oracle: no friction)
16 bit, ``commanded``                66, 127, 100, 111, 146, 124             1.6-2.7
20 bit + friction, ``measured``      1.07, 1.11, 1.07, 1.10, 1.11, 1.00      (oracle: no friction)
16 bit, ``measured``                 1.04, 2.2, 1.9, 2.0, 2.3, 2.1           105-165
===================================  ======================================  =======================

Per-joint acceleration scales gave 110, 365, 170, 251, 358, 274 (ideal), 46, 101, 67, 58, 51, 26 (20 bit +
friction) and 29, 41, 36, 44, 44, 44 (16 bit) with the commanded input, so the common scale is kept for both inputs.
With a quantised encoder the measured ``q̈`` is noisy (≈ 4 rad/s² at 20 bit, 68 rad/s² at 16 bit) and sits in the
input and, times ``M̂``, in the target (errors in variables): the paper's input then barely helps, with or without the
recommended smoothing (``IiwaTrackingConfig.paper(encoder_bits=20)``, no friction, no smoothing: 0.49-3.3).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.systems.analysis import Simulator

from fl_drake._validation import _check_choice
from fl_drake.diagrams.tracking import CONTROLLERS, LearnerOptions, TrackingDiagramConfig, build_tracking_diagram
from fl_drake.perturbation import ParameterPerturbation
from fl_drake.systems.feedback_linearization import FLGains
from fl_drake.systems.finite_difference import FiniteDifferenceConfig
from fl_drake.systems.joint_encoder import EncoderConfig
from fl_drake.systems.joint_friction import FrictionParameters
from fl_drake.systems.trajectory_source import SinusoidalTrajectoryConfig

__all__ = ["IiwaComparison", "IiwaTrackingConfig", "TrackingResult", "run_iiwa_comparison", "run_iiwa_tracking"]

_IIWA_JOINTS = 7


def _default_learner() -> LearnerOptions:
    return LearnerOptions(acceleration_input="commanded")


@dataclass(frozen=True)
class IiwaTrackingConfig:
    """One iiwa tracking run.

    Parameters
    ----------
    mismatch : float
        Relative error of every inertial parameter of the nominal model, in [0, 1).
    seed : int
        Seed of the perturbation (>= 0).
    duration_s : float
        Simulated time [s], > 0.
    controller : {"nominal", "learned", "oracle", "pd"}
        See :class:`fl_drake.diagrams.tracking.TrackingDiagramConfig`.
    control_period_s : float
        Tc [s], > 0.
    encoder_bits : int, optional
        Encoder resolution (``2**bits`` counts/rev); None = ideal.
    friction : bool
        Unmodeled viscous + Coulomb friction in the true plant (:meth:`FrictionParameters.iiwa_default`).
    gains : FLGains
        Outer-loop gains (one value or 7 per gain).
    gp : LearnerOptions
        GP options of the learned controller.
    smoothing_window : int, optional
        Savitzky-Golay window of the estimator's a-posteriori samples (odd, >= 5); None = central differences.
    trajectory : SinusoidalTrajectoryConfig
        The task (7 joints); default :meth:`SinusoidalTrajectoryConfig.iiwa_default`.
    perturbation_distribution : {"signs", "uniform"}
        How the parameter errors are drawn (see the module docstring).
    ee_stride : int
        Report the end-effector path every ``ee_stride`` control periods (>= 1).
    """

    mismatch: float = 0.2
    seed: int = 0
    duration_s: float = 20.0
    controller: str = "learned"
    control_period_s: float = 1e-3
    encoder_bits: int | None = None
    friction: bool = False
    gains: FLGains = field(default_factory=FLGains)
    gp: LearnerOptions = field(default_factory=_default_learner)
    smoothing_window: int | None = None
    trajectory: SinusoidalTrajectoryConfig = field(default_factory=SinusoidalTrajectoryConfig.iiwa_default)
    perturbation_distribution: str = "signs"
    ee_stride: int = 10

    def __post_init__(self) -> None:
        owner = "IiwaTrackingConfig"
        m = self.mismatch
        if isinstance(m, bool) or not isinstance(m, int | float) or not (math.isfinite(m) and 0.0 <= m < 1.0):
            raise ValueError(f"{owner}.mismatch: expected a value in [0, 1), received {m!r}")
        _check_choice(owner, "controller", self.controller, CONTROLLERS)
        for name in ("duration_s", "control_period_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{owner}.{name}: expected a finite value > 0 [s], received {v!r}")
        bits = self.encoder_bits
        if bits is not None and (isinstance(bits, bool) or not isinstance(bits, int) or not 1 <= bits <= 62):
            raise ValueError(f"{owner}.encoder_bits: expected None or an int in [1, 62], received {bits!r}")
        if not isinstance(self.friction, bool):
            raise ValueError(f"{owner}.friction: expected a bool, received {self.friction!r}")
        if not isinstance(self.gains, FLGains):
            raise ValueError(f"{owner}.gains: expected an FLGains, received {self.gains!r}")
        self.gains.as_arrays(_IIWA_JOINTS)  # raises ValueError naming FLGains.kp / FLGains.kd on a wrong length
        if not isinstance(self.gp, LearnerOptions):
            raise ValueError(f"{owner}.gp: expected a LearnerOptions, received {self.gp!r}")
        if self.smoothing_window is not None:
            FiniteDifferenceConfig(period_s=self.control_period_s, smoothing_window=self.smoothing_window)
        if not isinstance(self.trajectory, SinusoidalTrajectoryConfig):
            raise ValueError(f"{owner}.trajectory: expected a SinusoidalTrajectoryConfig, received {self.trajectory!r}")
        if self.trajectory.num_joints != _IIWA_JOINTS:
            raise ValueError(f"{owner}.trajectory: expected {_IIWA_JOINTS} joints, "
                             f"received {self.trajectory.num_joints}")
        if isinstance(self.ee_stride, bool) or not isinstance(self.ee_stride, int) or self.ee_stride < 1:
            raise ValueError(f"{owner}.ee_stride: expected an int >= 1, received {self.ee_stride!r}")

    @classmethod
    def recommended(cls, encoder_bits: int | None = None, friction: bool = False, **overrides: object
                    ) -> IiwaTrackingConfig:
        """The measured best learning options for a sensing setting (issue 4's sensing study).

        Ideal encoder: GP input ``(q, q̇, u)``, central differences, GP noise variance 1e-4 (scaled units); the
        acceleration block of the input has one common scale (``LearnerOptions.acceleration_scale="common"``).
        Quantised encoder: the same input, a centred Savitzky-Golay window of 21 samples (lag 10 ms) on the
        a-posteriori samples and noise variance 1e-2 -- finite-difference noise (≈ 4 rad/s² at 20 bit, 68 rad/s² at
        16 bit) would otherwise be fitted as signal.

        Parameters
        ----------
        encoder_bits : int, optional
            Encoder resolution; None = ideal.
        friction : bool
            Unmodeled friction in the true plant.
        **overrides
            Any other :class:`IiwaTrackingConfig` field.
        """
        if encoder_bits is None:
            options = {"gp": LearnerOptions(acceleration_input="commanded", noise_variance=1e-4),
                       "smoothing_window": None}
        else:
            options = {"gp": LearnerOptions(acceleration_input="commanded", noise_variance=1e-2),
                       "smoothing_window": 21}
        options.update(overrides)
        return cls(encoder_bits=encoder_bits, friction=friction, **options)

    @classmethod
    def paper(cls, encoder_bits: int | None = None, friction: bool = False, **overrides: object) -> IiwaTrackingConfig:
        """The paper's learning configuration: GP input ``X = (q, q̇, q̈)`` with q̈ from central differences.

        Training pairs ``X = (q, q̇, q̈)``, ``Y = M̂(u - q̈) + ε``; queries at ``(q_k, q̇_k, u_k)``; no smoothing; GP
        noise variance 1e-4 (scaled units); the acceleration block of the input scaled by one common scale
        (:class:`LearnerOptions`, ``acceleration_scale="common"``), without which this pairing never starts
        learning. With an ideal encoder it learns to the oracle like :meth:`recommended` (module docstring); with a
        quantised encoder the finite-difference noise enters the input (errors in variables) and it degrades.

        Parameters
        ----------
        encoder_bits : int, optional
            Encoder resolution; None = ideal.
        friction : bool
            Unmodeled friction in the true plant.
        **overrides
            Any other :class:`IiwaTrackingConfig` field (``gp`` and ``smoothing_window`` included).
        """
        options = {"gp": LearnerOptions(acceleration_input="measured", noise_variance=1e-4), "smoothing_window": None}
        options.update(overrides)
        return cls(encoder_bits=encoder_bits, friction=friction, **options)

    def diagram_config(self) -> TrackingDiagramConfig:
        """The :class:`TrackingDiagramConfig` of this run (iiwa model, loggers at Tc)."""
        tc = self.control_period_s
        return TrackingDiagramConfig(
            trajectory=self.trajectory,
            controller=self.controller,
            mismatch=self.mismatch,
            seed=self.seed,
            perturbation_distribution=self.perturbation_distribution,
            control_period_s=tc,
            gains=self.gains,
            encoder=EncoderConfig.from_bits(self.encoder_bits, period_s=tc),
            estimator=FiniteDifferenceConfig(period_s=tc, smoothing_window=self.smoothing_window),
            friction=FrictionParameters.iiwa_default() if self.friction else None,
            learner=self.gp,
        )


@dataclass(frozen=True)
class TrackingResult:
    """Time series and metrics of one run (see :func:`run_iiwa_tracking`).

    Attributes
    ----------
    t : numpy.ndarray
        ``(N,)`` sample times [s] (every Tc, from 0 to duration).
    q, q_d : numpy.ndarray
        ``(N, n)`` actual and desired joint positions [rad].
    tau : numpy.ndarray
        ``(N, n)`` applied (saturated) joint torques [N·m]; ``tau[i]`` acts over ``[t_i, t_i + Tc)``.
    eps : numpy.ndarray
        ``(N, n)`` learned correction ε included in ``tau`` [N·m] (zero unless learned).
    rms_error, max_error : numpy.ndarray
        ``(n,)`` RMS and maximum ``|q - q_d|`` over the whole run [rad].
    final_period_rms_error : numpy.ndarray
        ``(n,)`` RMS ``|q - q_d|`` over the last trajectory period (``final_period_s``) [rad].
    final_period_s : float
        Length of that window [s] (the common period, or the run if shorter).
    ee_time : numpy.ndarray
        ``(M,)`` times of the end-effector samples [s].
    ee_desired, ee_actual : numpy.ndarray
        ``(M, 3)`` end-effector (flange frame origin) positions in the world frame for ``q_d`` and ``q`` [m].
    saturation_fraction : float
        Fraction of control periods in which some joint torque sat at its effort limit.
    gp_samples : int
        Final GP dataset size (0 unless learned).
    wall_time_s : float
        Wall-clock time of the simulation alone [s].
    real_time_factor : float
        ``duration_s / wall_time_s``.
    config : IiwaTrackingConfig
        The configuration of the run.
    perturbation : ParameterPerturbation or None
        True vs nominal inertial parameters (None for the oracle).
    """

    t: np.ndarray
    q: np.ndarray
    q_d: np.ndarray
    tau: np.ndarray
    eps: np.ndarray
    rms_error: np.ndarray
    max_error: np.ndarray
    final_period_rms_error: np.ndarray
    final_period_s: float
    ee_time: np.ndarray
    ee_desired: np.ndarray
    ee_actual: np.ndarray
    saturation_fraction: float
    gp_samples: int
    wall_time_s: float
    real_time_factor: float
    config: IiwaTrackingConfig
    perturbation: ParameterPerturbation | None

    @property
    def error(self) -> np.ndarray:
        """``(N, n)`` tracking error ``q - q_d`` [rad]."""
        return self.q - self.q_d

    def rms_error_over(self, start_s: float, end_s: float | None = None) -> np.ndarray:
        """``(n,)`` RMS error over ``start_s <= t <= end_s`` [rad].

        Parameters
        ----------
        start_s : float
            Window start [s].
        end_s : float, optional
            Window end [s]; default the end of the run.
        """
        end = self.t[-1] if end_s is None else end_s
        mask = (self.t >= start_s - 1e-9) & (self.t <= end + 1e-9)
        if not mask.any():
            raise ValueError(f"start_s, end_s: expected a window inside [0, {self.t[-1]}], received "
                             f"[{start_s}, {end_s}]")
        return np.sqrt(np.mean(self.error[mask] ** 2, axis=0))

    def metrics(self) -> dict[str, object]:
        """JSON-ready metrics (no time series)."""
        return {
            "controller": self.config.controller,
            "mismatch": self.config.mismatch,
            "seed": self.config.seed,
            "duration_s": self.config.duration_s,
            "encoder_bits": self.config.encoder_bits,
            "friction": self.config.friction,
            "smoothing_window": self.config.smoothing_window,
            "rms_error": self.rms_error.tolist(),
            "max_error": self.max_error.tolist(),
            "final_period_rms_error": self.final_period_rms_error.tolist(),
            "final_period_s": self.final_period_s,
            "saturation_fraction": self.saturation_fraction,
            "gp_samples": self.gp_samples,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
        }


@dataclass(frozen=True)
class IiwaComparison:
    """Several controllers on the same task (see :func:`run_iiwa_comparison`).

    Attributes
    ----------
    results : dict[str, TrackingResult]
        By controller name.
    """

    results: dict[str, TrackingResult]

    def ratio(self, numerator: str, denominator: str) -> np.ndarray:
        """Per-joint ``final_period_rms_error`` ratio ``numerator / denominator``.

        Parameters
        ----------
        numerator, denominator : str
            Controller names present in :attr:`results` (e.g. "nominal", "learned").
        """
        for name in (numerator, denominator):
            if name not in self.results:
                raise ValueError(f"controller: expected one of {sorted(self.results)}, received {name!r}")
        return self.results[numerator].final_period_rms_error / self.results[denominator].final_period_rms_error

    def metrics(self) -> dict[str, object]:
        """JSON-ready metrics of every run plus the nominal/learned and learned/oracle ratios when available."""
        out: dict[str, object] = {name: r.metrics() for name, r in self.results.items()}
        if {"nominal", "learned"} <= self.results.keys():
            out["nominal_over_learned"] = self.ratio("nominal", "learned").tolist()
        if {"learned", "oracle"} <= self.results.keys():
            out["learned_over_oracle"] = self.ratio("learned", "oracle").tolist()
        return out


def run_iiwa_tracking(config: IiwaTrackingConfig, progress: Callable[[float], None] | None = None) -> TrackingResult:
    """Simulate one iiwa tracking run.

    Parameters
    ----------
    config : IiwaTrackingConfig
        The run.
    progress : callable, optional
        Called with the simulated fraction in (0, 1] about once per simulated second.

    Returns
    -------
    TrackingResult
        Time series and metrics.
    """
    if not isinstance(config, IiwaTrackingConfig):
        raise ValueError(f"config: expected an IiwaTrackingConfig, received {type(config).__name__}")
    tracking = build_tracking_diagram(config.diagram_config())
    simulator = Simulator(tracking.diagram)
    context = simulator.get_mutable_context()
    tracking.set_initial_state(context)
    simulator.Initialize()
    duration = float(config.duration_s)
    start = time.perf_counter()
    chunk = 1.0
    t_next = min(chunk, duration)
    while True:
        simulator.AdvanceTo(t_next)
        if progress is not None:
            progress(t_next / duration)
        if t_next >= duration:
            break
        t_next = min(t_next + chunk, duration)
    wall = time.perf_counter() - start

    n = tracking.plant.num_positions()
    state_log = tracking.loggers["state"].FindLog(context)
    t = state_log.sample_times().copy()
    q = state_log.data()[:n].T.copy()
    q_d = tracking.loggers["desired"].FindLog(context).data()[:n].T.copy()
    tau = tracking.loggers["torque"].FindLog(context).data().T.copy()
    eps = tracking.loggers["correction"].FindLog(context).data().T.copy()
    error = q - q_d
    period = min(config.trajectory.base_period_s, duration)
    final = t >= duration - period - 1e-9
    limits = tracking.controller.effort_limits
    saturated = np.any(np.abs(tau) >= limits * (1.0 - 1e-12), axis=1)

    plant = tracking.plant
    plant_context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(tracking.end_effector_frame)
    rows = np.arange(0, t.size, config.ee_stride)
    ee_desired = np.empty((rows.size, 3))
    ee_actual = np.empty((rows.size, 3))
    for j, i in enumerate(rows):
        plant.SetPositions(plant_context, q_d[i])
        ee_desired[j] = frame.CalcPoseInWorld(plant_context).translation()
        plant.SetPositions(plant_context, q[i])
        ee_actual[j] = frame.CalcPoseInWorld(plant_context).translation()
    gp_samples = 0
    if tracking.learner is not None:
        gp_samples = tracking.learner.gp_in(tracking.learner.GetMyContextFromRoot(context)).n_samples
    return TrackingResult(
        t=t, q=q, q_d=q_d, tau=tau, eps=eps,
        rms_error=np.sqrt(np.mean(error**2, axis=0)), max_error=np.max(np.abs(error), axis=0),
        final_period_rms_error=np.sqrt(np.mean(error[final] ** 2, axis=0)), final_period_s=period,
        ee_time=t[rows], ee_desired=ee_desired, ee_actual=ee_actual,
        saturation_fraction=float(np.mean(saturated)), gp_samples=int(gp_samples),
        wall_time_s=wall, real_time_factor=duration / wall if wall > 0 else math.inf,
        config=config, perturbation=tracking.perturbation,
    )


def run_iiwa_comparison(
    config: IiwaTrackingConfig,
    controllers: Sequence[str] = ("nominal", "learned", "oracle"),
    progress: Callable[[str, float], None] | None = None,
) -> IiwaComparison:
    """Run ``config`` once per controller (same task, mismatch, seed and sensing).

    Parameters
    ----------
    config : IiwaTrackingConfig
        The shared settings; its ``controller`` field is replaced per run.
    controllers : sequence of str
        Controller names (each in ``CONTROLLERS``), run in this order.
    progress : callable, optional
        Called as ``progress(controller, fraction)`` during each run.

    Returns
    -------
    IiwaComparison
        The results by controller.
    """
    names = tuple(controllers)
    if not names or any(name not in CONTROLLERS for name in names):
        raise ValueError(f"controllers: expected a non-empty sequence of {CONTROLLERS}, received {controllers!r}")
    results = {}
    for name in names:
        callback = None if progress is None else (lambda f, name=name: progress(name, f))
        results[name] = run_iiwa_tracking(replace(config, controller=name), callback)
    return IiwaComparison(results=results)
