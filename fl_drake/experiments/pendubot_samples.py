"""Residual samples of whole Pendubot (or acrobot) trials (offline, between trials) and the GPs of the loop.

The formulas are those of :mod:`fl_drake.residual.formulas` -- the same the online
:class:`~fl_drake.residual.ActuatedResidualTarget` uses -- evaluated with the closed-form nominal collocated terms
(:meth:`~fl_drake.planning.PendubotDynamics.reduced_actuated_terms`) on the trial's positions smoothed non-causally
(centred Savitzky–Golay over the whole record, :func:`~fl_drake.residual.savgol_derivatives`):

* ε_u: X_u = (q, q̇, q̈_a), Y_u = q̈_u − q̈_u^pred (:func:`passive_residual_samples`);
* ε_a: X = (q, q̇, q̈_a), Y_a = τ − M̄ q̈_a − n̄ with the applied torque (:func:`actuated_residual_samples`).

:func:`trial_samples` keeps the samples of a trial the fits may use (model-free :class:`TrialSamples`, whose
targets :func:`residual_targets` forms for the current nominal model); :func:`online_actuated_gp` and
:func:`fit_offline_gp` build the GPs from their :class:`~fl_drake.config.ResidualLearningConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fl_drake import _validation as v
from fl_drake.choices import SampleVelocity
from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.controller.trajectory_stabilizer import wrap_angle
from fl_drake.experiments.pendubot_results import TrialRecord
from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.learning.basis_gp import BasisGaussianProcess, basis_features, basis_weights
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.residual.finite_difference import savgol_derivatives
from fl_drake.residual.formulas import actuated_residual, passive_residual

__all__ = [
    "TrialSamples",
    "actuated_residual_samples",
    "evenly",
    "PASSIVE_BASIS",
    "fit_offline_gp",
    "online_actuated_gp",
    "passive_residual_samples",
    "residual_targets",
    "smoothed_samples",
    "trial_samples",
]

_NUM_INPUTS = 5

PASSIVE_BASIS = "pendubot_passive"
"""The basis of ε_u when ``OfflineLearningConfig.passive_basis`` is on (:mod:`fl_drake.learning._bases`)."""


@dataclass(frozen=True)
class TrialSamples:
    """Smoothed samples of the true robot: what the offline fits need, model-free (targets are formed later).

    Attributes
    ----------
    q, qd, qdd : numpy.ndarray
        (M, 2) positions [rad], velocities [rad/s], accelerations [rad/s²] (centred Savitzky–Golay).
    torque : numpy.ndarray
        (M,) torque of the actuated joint applied at those steps [N·m].
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray

    @classmethod
    def empty(cls) -> TrialSamples:
        """No samples."""
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))

    @property
    def size(self) -> int:
        """Number of samples M."""
        return self.q.shape[0]

    def take(self, rows: np.ndarray | slice) -> TrialSamples:
        """The samples at ``rows``.

        Parameters
        ----------
        rows : numpy.ndarray or slice
            Row indices.
        """
        return TrialSamples(self.q[rows], self.qd[rows], self.qdd[rows], self.torque[rows])

    def join(self, other: TrialSamples, capacity: int | None = None) -> TrialSamples:
        """These samples followed by ``other``, the most recent ``capacity`` kept.

        Parameters
        ----------
        other : TrialSamples
            Newer samples.
        capacity : int, optional
            Most rows kept (None = all).
        """
        keep = slice(None) if capacity is None else slice(-capacity, None)
        return TrialSamples(*(np.concatenate([a, b])[keep] for a, b in (
            (self.q, other.q), (self.qd, other.qd), (self.qdd, other.qdd), (self.torque, other.torque))))


def smoothed_samples(measured: np.ndarray, torque: np.ndarray, period_s: float,
                     smoothing: EstimatorConfig) -> TrialSamples:
    """Every sample of a trial, smoothed non-causally (centred Savitzky–Golay over the whole record).

    Parameters
    ----------
    measured : numpy.ndarray
        (N, 2) measured positions every ``period_s`` [rad].
    torque : numpy.ndarray
        (N,) applied (saturated) actuated-joint torque at the same steps [N·m]. The torque logged at step k is the one a
        discrete plant applies over [t_k, t_k+1], which is what the centred second difference at k measures, so
        the samples are index-aligned.
    period_s : float
        [s].
    smoothing : EstimatorConfig
        The Savitzky–Golay window and degree (a ``smoothing_window`` is required) and the sample velocity:
        ``"central"`` (the centred derivative) or ``"backward"`` (q̇ − Tc/2·q̈: the state velocity of a discrete
        semi-implicit-Euler plant at the sample).
    """
    v.instance("smoothed_samples", "smoothing", smoothing, EstimatorConfig)
    if smoothing.smoothing_window is None:
        raise v.fail("smoothed_samples", "smoothing", "an EstimatorConfig with a smoothing_window", smoothing)
    backward = smoothing.sample_velocity == SampleVelocity.BACKWARD
    measured = np.asarray(measured, dtype=float)
    torque = np.asarray(torque, dtype=float).ravel()
    if torque.shape[0] != measured.shape[0]:
        raise ValueError(
            f"torque: expected {measured.shape[0]} samples (one per measured position), received {torque.shape[0]}"
        )
    q, qd, qdd = savgol_derivatives(measured, period_s, smoothing.smoothing_window, smoothing.polyorder)
    return TrialSamples(q, qd - 0.5 * period_s * qdd if backward else qd, qdd, torque)


def residual_targets(dynamics: PendubotDynamics, samples: TrialSamples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X = (q, q̇, q̈_a), Y_u = q̈_u − q̈_u^pred and Y_a = τ − M̄ q̈_a − n̄ of ``samples`` for a nominal model.

    a and u are the model's actuated and passive joints (:attr:`~fl_drake.planning.PendubotDynamics.actuated_joint`:
    the Pendubot's shoulder and elbow, the acrobot's elbow and shoulder); ``samples.torque`` is the actuated joint's.

    Parameters
    ----------
    dynamics : PendubotDynamics
        Nominal model (its residuals are ignored) and its actuated joint.
    samples : TrialSamples
        The samples.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray]
        X (M, 5), Y_u (M, 1) [rad/s²], Y_a (M, 1) [N·m].
    """
    nominal = dynamics.with_residuals()
    states = np.vstack([samples.q.T, samples.qd.T])
    a = samples.qdd[:, nominal.actuated_joint]
    predicted = nominal.passive_acceleration_prediction(states, a)
    m_bar, n_bar = nominal.reduced_actuated_terms(states)
    X = np.column_stack([samples.q, samples.qd, a])
    Y_u = passive_residual(samples.qdd[:, nominal.passive_joint], predicted)[:, None]
    return X, Y_u, actuated_residual(samples.torque[:, None], m_bar, a[:, None], n_bar[:, None])


def passive_residual_samples(dynamics: PendubotDynamics, measured: np.ndarray, period_s: float,
                             smoothing: EstimatorConfig) -> tuple[np.ndarray, np.ndarray]:
    """ε_u samples of a whole trial: X_u = (q, q̇, q̈_a), Y_u = q̈_u − q̈_u^pred (nominal model, no residual).

    Parameters
    ----------
    dynamics : PendubotDynamics
        Nominal model (its residuals are ignored).
    measured : numpy.ndarray
        (N, 2) measured positions every ``period_s`` [rad].
    period_s : float
        [s].
    smoothing : EstimatorConfig
        The centred, non-causal Savitzky–Golay smoothing (see :func:`smoothed_samples`).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        X (N, 5), Y (N, 1) [rad/s²].
    """
    samples = smoothed_samples(measured, np.zeros(np.shape(measured)[0]), period_s, smoothing)
    X, Y_u, _ = residual_targets(dynamics, samples)
    return X, Y_u


def actuated_residual_samples(dynamics: PendubotDynamics, measured: np.ndarray, torque: np.ndarray, period_s: float,
                              smoothing: EstimatorConfig) -> tuple[np.ndarray, np.ndarray]:
    """Offline ε_a samples of a whole trial: X = (q, q̇, q̈_a), Y_a = τ − M̄(q) q̈_a − n̄(q, q̇) (nominal model).

    Parameters
    ----------
    dynamics : PendubotDynamics
        Nominal model (its residuals are ignored).
    measured : numpy.ndarray
        (N, 2) measured positions every ``period_s`` [rad].
    torque : numpy.ndarray
        (N,) applied (saturated) actuated-joint torque at the same steps [N·m] (see :func:`smoothed_samples`).
    period_s : float
        [s].
    smoothing : EstimatorConfig
        The centred, non-causal Savitzky–Golay smoothing (see :func:`smoothed_samples`).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        X (N, 5), Y (N, 1) [N·m].
    """
    X, _, Y_a = residual_targets(dynamics, smoothed_samples(measured, torque, period_s, smoothing))
    return X, Y_a


def trial_samples(record: TrialRecord, *, period_s: float, smoothing: EstimatorConfig, error_limit: float,
                  velocity_limit: float) -> TrialSamples:
    """The samples of one trial the offline fits may use.

    Samples are kept up to 0.2 s after the first time the tracking error exceeds ``error_limit`` (beyond, the
    trial no longer explores the plan's neighbourhood), away from the record's ends (half a window, where the
    smoothing extrapolates) and where both smoothed velocities are below ``velocity_limit``.

    Parameters
    ----------
    record : TrialRecord
        The trial's logs (times, true and reference states for the tracking error, measured positions, torque).
    period_s : float
        [s].
    smoothing : EstimatorConfig
        The offline smoothing (see :func:`smoothed_samples`; ``TrialDataConfig.smoothing`` once resolved).
    error_limit : float
        [rad].
    velocity_limit : float
        [rad/s].

    Returns
    -------
    TrialSamples
        Empty when the trial is shorter than the window.
    """
    v.instance("trial_samples", "record", record, TrialRecord)
    v.instance("trial_samples", "smoothing", smoothing, EstimatorConfig)
    if smoothing.smoothing_window is None:
        raise v.fail("trial_samples", "smoothing", "an EstimatorConfig with a smoothing_window", smoothing)
    times, states, reference, measured = record.times, record.states, record.reference, record.measured
    n, window = measured.shape[0], smoothing.smoothing_window
    if n < window:
        return TrialSamples.empty()
    samples = smoothed_samples(measured, record.torque[:n], period_s, smoothing)
    error = np.abs(wrap_angle(states[:n, :2] - reference[:n, :2])).max(axis=1)
    beyond = np.flatnonzero(error > error_limit)
    t_end = times[beyond[0]] + 0.2 if beyond.size else times[n - 1]
    inside = np.zeros(n, dtype=bool)
    inside[window // 2: n - window // 2] = True
    keep = inside & (times[:n] <= t_end) & np.all(np.abs(samples.qd) < velocity_limit, axis=1)
    return samples.take(np.flatnonzero(keep))


def evenly(count: int, points: int) -> np.ndarray:
    """``min(points, count)`` indices spread evenly over ``range(count)``.

    Parameters
    ----------
    count : int
        Number of rows.
    points : int
        Wanted (>= 1).
    """
    return np.linspace(0, count - 1, min(points, count)).astype(int) if count else np.zeros(0, dtype=int)


def _kernel_and_scales(learning: ResidualLearningConfig, output_scale: float
                       ) -> tuple[SquaredExponentialKernel, np.ndarray, np.ndarray, GPConfig]:
    if learning.gp is None:
        raise ValueError("learning.gp: expected a GPConfig (resolve the experiment config first), received None")
    scale = np.ones(_NUM_INPUTS) if learning.input_scale is None else np.asarray(learning.input_scale)
    if scale.shape != (_NUM_INPUTS,):
        raise ValueError(f"learning.input_scale: expected {_NUM_INPUTS} scales, received {learning.input_scale!r}")
    kernel = SquaredExponentialKernel((learning.lengthscale_factor,) * _NUM_INPUTS, learning.signal_variance)
    return kernel, scale, np.array([output_scale]), learning.gp


def online_actuated_gp(learning: ResidualLearningConfig) -> OnlineGaussianProcess:
    """The empty online ε_a GP of ``learning`` (input (q, q̇, q̈_a or u), output ε_a [N·m]).

    Parameters
    ----------
    learning : ResidualLearningConfig
        Resolved ε_a settings (``gp`` set; ``output_scale`` a scalar or None = 0.5 N·m).
    """
    out = learning.output_scale
    out = 0.5 if out is None else float(out if not isinstance(out, tuple) else out[0])
    kernel, in_scale, out_scale, gp = _kernel_and_scales(learning, out)
    return OnlineGaussianProcess(_NUM_INPUTS, 1, kernel, gp, input_scale=in_scale, output_scale=out_scale)


def fit_offline_gp(learning: ResidualLearningConfig, X: np.ndarray, Y: np.ndarray, seed: int,
                   basis: str | None = None) -> OnlineGaussianProcess:
    """A GP of one offline dataset (ε_u or the planner's ε_a), with the bounded hyperparameter fit of ``learning``.

    Parameters
    ----------
    learning : ResidualLearningConfig
        Resolved settings (``gp`` set); ``output_scale`` None = the data's standard deviation (floor 1e-3).
    X : numpy.ndarray
        (M, 5) inputs.
    Y : numpy.ndarray
        (M, 1) targets.
    seed : int
        Seed of the fit's restarts.
    basis : str, optional
        Explicit basis functions of a :class:`~fl_drake.learning.basis_gp.BasisGaussianProcess` (e.g.
        ``"pendubot_passive"`` for ε_u): their weights are fitted first and the GP takes what they leave, its
        output scale (when ``learning.output_scale`` is None) that remainder's. None = a plain GP.
    """
    if basis is not None:
        beta = basis_weights(basis, X, Y)
        Y_rest = Y - basis_features(basis, X)[0] @ beta
    else:
        Y_rest = Y
    out = learning.output_scale
    out = max(float(np.std(Y_rest)), 1e-3) if out is None else float(out if not isinstance(out, tuple) else out[0])
    kernel, in_scale, out_scale, config = _kernel_and_scales(learning, out)
    if basis is None:
        gp = OnlineGaussianProcess(_NUM_INPUTS, 1, kernel, config, input_scale=in_scale, output_scale=out_scale)
    else:
        gp = BasisGaussianProcess(_NUM_INPUTS, 1, kernel, config, input_scale=in_scale, output_scale=out_scale,
                                  basis=basis, weights=beta)
    if learning.fit_hyperparameters and X.shape[0] >= 10:
        gp.fit_hyperparameters(X, Y, lengthscale_bounds=learning.lengthscale_bounds,
                               signal_variance_bounds=learning.signal_variance_bounds,
                               noise_variance_bounds=learning.noise_variance_bounds, seed=seed)
    else:
        gp.add_batch(X, Y)
    return gp
