"""Results of the iiwa tracking runs: :class:`TrackingResult` (one run) and :class:`IiwaComparison` (several).

Both serialise to JSON-ready ``metrics()`` (sweeps stream them). Errors are ``q − q_d`` [rad]; "final period" is the
last trajectory period of the run. Around a payload change (:class:`~fl_drake.Payload`) the metrics work on the error
norm over joints (:mod:`fl_drake.analysis.tracking`): the RMS over the trajectory period before the change, the peak
after it, the recovery time (forward moving-window RMS over one trajectory period back within 2× the pre-change
value) and the RMS over the final period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from fl_drake.analysis.tracking import peak_after, recovery_time
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.perturbation import ParameterPerturbation

__all__ = ["RECOVERY_FACTOR", "IiwaComparison", "PayloadMetrics", "TrackingResult", "config_summary"]

RECOVERY_FACTOR = 2.0
"""Recovery threshold: the forward moving RMS back within this multiple of its pre-change value."""


@dataclass(frozen=True)
class PayloadMetrics:
    """Error-norm metrics around a payload change (see the module docstring) [rad, s].

    Attributes
    ----------
    attach_at_s : float
        Time of the change [s].
    pre_change_rms : float
        RMS of ``‖e‖`` over the trajectory period before the change [rad].
    peak_after : float
        Largest ``‖e‖`` after the change [rad].
    recovery_time_s : float or None
        Recovery time [s]; None if the error never recovers within the run.
    post_change_rms : float
        RMS of ``‖e‖`` over the final period of the run [rad].
    """

    attach_at_s: float
    pre_change_rms: float
    peak_after: float
    recovery_time_s: float | None
    post_change_rms: float

    @property
    def post_over_pre(self) -> float:
        """``post_change_rms / pre_change_rms``."""
        return self.post_change_rms / self.pre_change_rms if self.pre_change_rms > 0 else math.inf


@dataclass(frozen=True)
class TrackingResult:
    """Time series and metrics of one run (see :func:`~fl_drake.experiments.run_iiwa_tracking`).

    Attributes
    ----------
    t : numpy.ndarray
        ``(N,)`` sample times [s] (every Tc, from 0 to duration).
    q, q_d : numpy.ndarray
        ``(N, n)`` actual and desired joint positions [rad].
    tau : numpy.ndarray
        ``(N, n)`` applied (clipped) joint torques of the controller [N·m]; ``tau[i]`` acts over ``[t_i, t_i + Tc)``.
    eps : numpy.ndarray
        ``(N, n)`` correction ε included in ``tau`` [N·m] (zero unless learned, or the oracle's payload knowledge).
    rms_error, max_error : numpy.ndarray
        ``(n,)`` RMS and maximum ``|q − q_d|`` over the whole run [rad].
    final_period_rms_error : numpy.ndarray
        ``(n,)`` RMS ``|q − q_d|`` over the last trajectory period (``final_period_s``) [rad].
    final_period_s : float
        Length of that window [s] (the common period, or the run if shorter).
    ee_time : numpy.ndarray
        ``(M,)`` times of the end-effector samples [s].
    ee_desired, ee_actual : numpy.ndarray
        ``(M, 3)`` end-effector frame origin in the world frame for ``q_d`` and ``q`` [m].
    saturation_fraction : float
        Fraction of control periods in which some joint torque sat at its effort limit.
    gp_samples : int
        Final GP dataset size (0 unless learned).
    wall_time_s : float
        Wall-clock time of the simulation alone [s].
    real_time_factor : float
        ``duration_s / wall_time_s``.
    config : TrackingDiagramConfig
        The resolved configuration of the run (an ``IiwaTrackingConfig``).
    perturbation : ParameterPerturbation or None
        True vs nominal inertial parameters (None for the oracle).
    payload : PayloadMetrics or None
        Metrics around the payload change (None without a payload).
    gp : OnlineGaussianProcess or None
        The learned GP at the end of the run (a snapshot; None unless learned).
    gp_metadata : dict
        What the GP is for (robot, joints, input layout, period): pass to ``gp.save(path, metadata=...)``.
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
    config: object
    perturbation: ParameterPerturbation | None
    payload: PayloadMetrics | None = None
    gp: OnlineGaussianProcess | None = None
    gp_metadata: dict | None = None

    @property
    def error(self) -> np.ndarray:
        """``(N, n)`` tracking error ``q − q_d`` [rad]."""
        return self.q - self.q_d

    @property
    def recovery_time_s(self) -> float | None:
        """Recovery time after the payload change [s] (None without a payload or without recovery)."""
        return None if self.payload is None else self.payload.recovery_time_s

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

    def save_gp(self, path: str | Path) -> Path:
        """Write the learned GP with its metadata (``OnlineGaussianProcess.save``); returns the path.

        Parameters
        ----------
        path : str or Path
            Destination ``.npz`` file (parent directories are created).

        Raises
        ------
        ValueError
            If the run learned no GP.
        """
        if self.gp is None:
            raise ValueError("save_gp: expected a result of the learned controller, received one without a GP")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.gp.save(path, metadata=self.gp_metadata)
        return Path(path)

    def metrics(self) -> dict[str, object]:
        """JSON-ready metrics (no time series), with the resolved configuration (:func:`config_summary`)."""
        out = {
            "controller": str(self.config.controller),
            "config": config_summary(self.config),
            "rms_error": self.rms_error.tolist(),
            "max_error": self.max_error.tolist(),
            "final_period_rms_error": self.final_period_rms_error.tolist(),
            "final_period_s": self.final_period_s,
            "first_second_rms_error": self.rms_error_over(0.0, min(1.0, float(self.t[-1]))).tolist(),
            "saturation_fraction": self.saturation_fraction,
            "gp_samples": self.gp_samples,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
            "recovery_time_s": self.recovery_time_s,
        }
        if self.payload is not None:
            out["payload"] = {f.name: getattr(self.payload, f.name) for f in fields(self.payload)}
        return out


def payload_metrics(t: np.ndarray, error: np.ndarray, attach_at_s: float, period_s: float) -> PayloadMetrics | None:
    """The :class:`PayloadMetrics` of a record, or None if the change is not inside it with a period on each side.

    Parameters
    ----------
    t : numpy.ndarray
        ``(N,)`` times [s].
    error : numpy.ndarray
        ``(N, n)`` errors [rad].
    attach_at_s : float
        Time of the change [s].
    period_s : float
        The window: one trajectory period [s].
    """
    if attach_at_s - period_s < t[0] - 1e-9 or attach_at_s + period_s > t[-1] + 1e-9:
        return None
    norm = np.linalg.norm(error, axis=1)
    before = (t >= attach_at_s - period_s - 1e-9) & (t < attach_at_s - 1e-9)
    final = t >= t[-1] - period_s - 1e-9
    return PayloadMetrics(
        attach_at_s=float(attach_at_s),
        pre_change_rms=float(np.sqrt(np.mean(norm[before] ** 2))),
        peak_after=peak_after(t, error, attach_at_s),
        recovery_time_s=recovery_time(t, error, attach_at_s, period_s, factor=RECOVERY_FACTOR),
        post_change_rms=float(np.sqrt(np.mean(norm[final] ** 2))),
    )


@dataclass(frozen=True)
class IiwaComparison:
    """Several controllers on the same task (see :func:`~fl_drake.experiments.run_iiwa_comparison`).

    Attributes
    ----------
    results : dict[str, TrackingResult]
        By label (the controller's name, or e.g. ``"learned_measured"`` for a variant).
    """

    results: dict[str, TrackingResult]

    def ratio(self, numerator: str, denominator: str) -> np.ndarray:
        """Per-joint ``final_period_rms_error`` ratio ``numerator / denominator``.

        Parameters
        ----------
        numerator, denominator : str
            Labels present in :attr:`results` (e.g. "nominal", "learned").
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


def config_summary(config: object) -> dict[str, object]:
    """A JSON-ready dict of a (resolved) tracking config: enums as strings, nested configs as dicts.

    Parameters
    ----------
    config : TrackingDiagramConfig
        Any frozen config dataclass.
    """
    return {f.name: _plain(getattr(config, f.name)) for f in fields(config)}


def _plain(value: object) -> object:
    if value is None or isinstance(value, bool | int | float | str):
        return value.value if isinstance(value, Enum) else value
    if isinstance(value, Enum):
        return value.value
    if hasattr(value, "as_dict"):
        return value.as_dict()
    if is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(x) for x in value]
    if isinstance(value, dict):
        return {str(k): _plain(x) for k, x in value.items()}
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray | np.generic):
        return np.asarray(value).tolist()
    return repr(value)
