"""Finite-difference state and acceleration estimation from sampled joint positions.

:class:`FiniteDifferenceEstimator` turns the measured positions ``q_k`` (one sample per period Tc) into

* ``estimated_state`` = ``(q_k, q̇_k)`` for the controller at step k, with the backward difference
  ``q̇_k = (q_k - q_{k-1}) / Tc`` (causal; ``q̇ = 0`` while only one sample exists). For a discrete
  MultibodyPlant with ``time_step = Tc`` (semi-implicit Euler, ``q_{k+1} = q_k + Tc·v_{k+1}`` for revolute
  joints) this *is* the plant's velocity ``v_k``, exactly.
* ``sample`` = ``(q, q̇, q̈)`` of the earlier step ``k - lag``, formed a posteriori with ``q_k`` already known:

  - central differences (``smoothing_window=None``, ``lag = 1``):
    ``q = q_{k-1}``, ``q̇ = (q_k - q_{k-2}) / (2 Tc)``, ``q̈ = (q_k - 2 q_{k-1} + q_{k-2}) / Tc²``;
  - a centred (non-causal) Savitzky-Golay window of odd length w (``lag = (w - 1) // 2``): the value, first and
    second derivative at the window's centre of the least-squares polynomial of degree ``polyorder`` through the
    last w samples. The FIR weights come from :func:`scipy.signal.savgol_coeffs` once, at construction; each
    evaluation is one ``(3, w) @ (w, n)`` product.

  Both are exact on trajectories that are polynomials of degree <= 2 in t (SG for any ``polyorder >= 2``).
  For a discrete plant at Tc the central ``q̈`` is exactly the acceleration realised over step ``k - 1`` (under
  the torque applied in that step). The SG ``q̈`` is a weighted average ``Σ_j c_j a_j`` (weights summing to 1) of
  the realised accelerations ``a_j = (q_{j+1} - 2 q_j + q_{j-1}) / Tc²`` across the window: it equals the
  acceleration of step ``k - lag`` while those vary at most linearly across the window (polyorder 2 or 3), so
  pairing it with that one step's torque is otherwise an approximation.
  ``sample_velocity="backward"`` replaces q̇ by ``q̇ - (Tc / 2) q̈`` (for central differences:
  ``(q_{k-1} - q_{k-2}) / Tc``): the velocity of the state from which a discrete semi-implicit-Euler plant at Tc
  computed the acceleration q̈ -- use it when the sample must be the plant's own (q, v) of step ``k - lag`` (e.g. to
  evaluate dynamics at the sample's state); "central" is the second-order estimate of the continuous q̇(t).
* ``sample_valid`` = 1.0 once the history holds the whole stencil (3 or w samples), else 0.0 (``sample`` = 0 then).

Timing: the outputs are direct-feedthrough functions of the input plus the history held in discrete state, which
a periodic *unrestricted* update at ``period_s`` shifts, with the step index stored beside it (the same rule, and the
same reason for an unrestricted update, as :class:`~fl_drake.systems.joint_encoder.JointEncoder`): before the updates
at ``t_k`` the window is ``[input, stored history]``; once the estimator's own update at ``t_k`` has stored ``q_k``
(stored index = current step) the window is the stored history. So a discrete plant's update at ``t_k`` gets a
torque computed from ``(q_k, q̇_k)`` with no extra delay, and a logger or another system's discrete update at ``t_k``
reads the same values before or after the updates at ``t_k``: the sample of step ``k - lag``, formed with ``q_k``.

:func:`savgol_derivatives` is the offline counterpart for a whole logged trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer
from scipy.signal import savgol_coeffs, savgol_filter

__all__ = ["FiniteDifferenceConfig", "FiniteDifferenceEstimator", "savgol_derivatives"]

_STEP_TOLERANCE = 1e-6  # fraction of a period: t within this of a sample instant counts as that instant
_SAMPLE_VELOCITIES = ("central", "backward")


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _check_window(owner: str, window: object, polyorder: object) -> None:
    """Validate a Savitzky-Golay window (odd int >= 5) and polyorder (int, 2 <= polyorder < window)."""
    if not (_is_int(window) and window >= 5 and window % 2 == 1):
        raise ValueError(f"{owner}: smoothing_window: expected None or an odd int >= 5, received {window!r}")
    if not (_is_int(polyorder) and 2 <= polyorder < window):
        raise ValueError(
            f"{owner}: polyorder: expected an int with 2 <= polyorder < window={window}, received {polyorder!r}"
        )


def _check_period(owner: str, period_s: object) -> None:
    if not (isinstance(period_s, int | float) and math.isfinite(period_s) and period_s > 0):
        raise ValueError(f"{owner}: period_s: expected a finite value > 0 [s], received {period_s!r}")


@dataclass(frozen=True)
class FiniteDifferenceConfig:
    """Configuration of a :class:`FiniteDifferenceEstimator`.

    Parameters
    ----------
    period_s : float
        Sampling period Tc [s], > 0 (the estimator's update period; equal to the encoder's).
    smoothing_window : int or None
        None = central differences (lag 1); else the length w of a centred Savitzky-Golay window, odd, >= 5
        (lag ``(w - 1) // 2``).
    polyorder : int
        Degree of the Savitzky-Golay polynomial, ``2 <= polyorder < smoothing_window`` (ignored without a window).
    sample_velocity : str
        "central" (the centred derivative estimate) or "backward" (``q̇ - Tc/2·q̈``: the velocity of a discrete
        semi-implicit-Euler plant's state at the sample's step). See the module docstring.
    """

    period_s: float = 1e-3
    smoothing_window: int | None = None
    polyorder: int = 2
    sample_velocity: str = "central"

    def __post_init__(self) -> None:
        _check_period("FiniteDifferenceConfig", self.period_s)
        if self.smoothing_window is not None:
            _check_window("FiniteDifferenceConfig", self.smoothing_window, self.polyorder)
        if self.sample_velocity not in _SAMPLE_VELOCITIES:
            raise ValueError(
                f"FiniteDifferenceConfig.sample_velocity: expected one of {_SAMPLE_VELOCITIES}, "
                f"received {self.sample_velocity!r}"
            )

    @property
    def lag(self) -> int:
        """Steps between the current step and the sample's step: 1, or ``(w - 1) // 2`` with a window."""
        return 1 if self.smoothing_window is None else (self.smoothing_window - 1) // 2

    @property
    def history_length(self) -> int:
        """Number of samples in the stencil: 3, or w with a window."""
        return 3 if self.smoothing_window is None else self.smoothing_window


def _sample_weights(config: FiniteDifferenceConfig) -> np.ndarray:
    """FIR weights W (3, H) such that ``W @ window`` = (q, q̇, q̈) of step ``k - lag``; window newest first."""
    h = config.period_s
    if config.smoothing_window is None:
        weights = np.array(
            [[0.0, 1.0, 0.0], [1.0 / (2.0 * h), 0.0, -1.0 / (2.0 * h)], [1.0 / h**2, -2.0 / h**2, 1.0 / h**2]]
        )
    else:
        w, p = config.smoothing_window, config.polyorder
        # use="dot" gives weights for the window in chronological order (oldest first); reverse to newest first.
        weights = np.vstack([savgol_coeffs(w, p, deriv=d, delta=h, use="dot")[::-1] for d in range(3)])
    if config.sample_velocity == "backward":
        weights[1] = weights[1] - 0.5 * h * weights[2]
    return weights


class FiniteDifferenceEstimator(LeafSystem):
    """State estimate ``(q_k, q̇_k)`` and a-posteriori samples ``(q, q̇, q̈)_{k-lag}`` from sampled positions.

    Ports
    -----
    input ``measured_position`` : (n,)
        Measured joint positions [rad], one sample per period (e.g. a JointEncoder's output).
    output ``estimated_state`` : (2n,)
        ``(q_k, q̇_k)`` [rad, rad/s], backward difference.
    output ``sample`` : (3n,)
        ``(q, q̇, q̈)`` of step ``k - lag`` [rad, rad/s, rad/s²]; zeros while ``sample_valid`` is 0.
    output ``sample_valid`` : (1,)
        1.0 once the history holds the whole stencil, else 0.0.

    Discrete state: ``[k_held, n_held, q_k, q_{k-1}, ..., q_{k-H+1}]`` (step index of the newest stored sample,
    number of valid samples, then H positions newest first), shifted at every ``period_s``.

    Performance: the window, the estimate, the sample and its flag are formed once per tick in one Drake cache
    entry (prerequisites: time, discrete state, ``measured_position``) that the three outputs and the shift read;
    it lives in the Context, so there is nothing outside the Context to reset.

    Parameters
    ----------
    num_positions : int
        n, >= 1.
    config : FiniteDifferenceConfig or None
        None = central differences at 1 ms.
    """

    def __init__(self, num_positions: int, config: FiniteDifferenceConfig | None = None):
        super().__init__()
        if not (_is_int(num_positions) and num_positions >= 1):
            raise ValueError(
                f"FiniteDifferenceEstimator: num_positions: expected an int >= 1, received {num_positions!r}"
            )
        if config is None:
            config = FiniteDifferenceConfig()
        if not isinstance(config, FiniteDifferenceConfig):
            raise ValueError(
                f"FiniteDifferenceEstimator: config: expected a FiniteDifferenceConfig or None, received {config!r}"
            )
        self._n = int(num_positions)
        self._config = config
        self._history = config.history_length
        self._weights = _sample_weights(config)
        n, h = self._n, self._history
        self._state_size = 2 + h * n
        self._state_index = self.DeclareDiscreteState(np.concatenate([[-1.0, 0.0], np.zeros(h * n)]))
        self._measured_position_port = self.DeclareVectorInputPort("measured_position", n)
        # One cache entry per tick holds everything derived from the window: the state after this tick's shift,
        # then the three outputs, so the window is formed once however many readers (and the update) need it.
        s = self._state_size
        self._state_slice, self._estimate_slice = slice(0, s), slice(s, s + 2 * n)
        self._sample_slice, self._valid_slice = slice(s + 2 * n, s + 5 * n), slice(s + 5 * n, s + 5 * n + 1)
        self._tick_cache = self.DeclareCacheEntry(
            "window, estimate and sample of the current step",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(s + 5 * n + 1)).Clone, calc=self._calc_tick),
            {self.time_ticket(), self.xd_ticket(), self._measured_position_port.ticket()},
        )
        prerequisites = {self._tick_cache.ticket()}
        self._estimated_state_port = self.DeclareVectorOutputPort(
            "estimated_state", 2 * n, self._calc_estimated_state, prerequisites_of_calc=prerequisites
        )
        self._sample_port = self.DeclareVectorOutputPort(
            "sample", 3 * n, self._calc_sample, prerequisites_of_calc=prerequisites
        )
        self._sample_valid_port = self.DeclareVectorOutputPort(
            "sample_valid", 1, self._calc_sample_valid, prerequisites_of_calc=prerequisites
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._shift)

    @property
    def config(self) -> FiniteDifferenceConfig:
        """The estimator's configuration."""
        return self._config

    @property
    def lag(self) -> int:
        """Steps between the current step and the sample's step."""
        return self._config.lag

    @property
    def sample_weights(self) -> np.ndarray:
        """(3, H) FIR weights applied to the position window (newest first) to form the sample (a copy)."""
        return self._weights.copy()

    def get_measured_position_input_port(self):
        """Input port ``measured_position`` (n) [rad]."""
        return self._measured_position_port

    def get_estimated_state_output_port(self):
        """Output port ``estimated_state`` (2n): (q_k, q̇_k)."""
        return self._estimated_state_port

    def get_sample_output_port(self):
        """Output port ``sample`` (3n): (q, q̇, q̈) of step k - lag."""
        return self._sample_port

    def get_sample_valid_output_port(self):
        """Output port ``sample_valid`` (1): 1.0 once the history is full."""
        return self._sample_valid_port

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        """Fill the per-tick cache: ``[k, count, window (H, n) newest first, (q, q̇)_k, sample, valid]``."""
        n, h, s = self._n, self._history, self._state_size
        out = value.get_mutable_value()
        k = math.floor(context.get_time() / self._config.period_s + _STEP_TOLERANCE)
        x = context.get_discrete_state(self._state_index).get_value()
        held_count = int(x[1] + 0.5)  # the step index and count are stored as float integers
        window = out[2:s]
        if held_count > 0 and x[0] == k:
            window[:] = x[2:]
            count = held_count
        else:  # the current measurement followed by the stored history
            window[:n] = self._measured_position_port.Eval(context)
            window[n:] = x[2: s - n]
            count = min(held_count + 1, h)
        out[0], out[1] = float(k), float(count)
        estimate = out[s: s + 2 * n]
        estimate[:n] = window[:n]
        if count >= 2:
            np.subtract(window[:n], window[n: 2 * n], out=estimate[n:])
            estimate[n:] *= 1.0 / self._config.period_s
        else:
            estimate[n:] = 0.0
        sample = out[s + 2 * n: s + 5 * n]
        if count < h:
            sample[:] = 0.0
            out[s + 5 * n] = 0.0
        else:
            np.dot(self._weights, window.reshape(h, n), out=sample.reshape(3, n))
            out[s + 5 * n] = 1.0

    def _calc_estimated_state(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._estimate_slice])

    def _calc_sample(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._sample_slice])

    def _calc_sample_valid(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._valid_slice])

    def _shift(self, context: Context, state: State) -> None:
        state.get_mutable_discrete_state(self._state_index).SetFromVector(
            self._tick_cache.Eval(context)[self._state_slice]
        )


def savgol_derivatives(
    q: np.ndarray, period_s: float, window: int, polyorder: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centred Savitzky-Golay smoothing of a whole logged trial: positions, velocities and accelerations.

    Offline (non-causal) counterpart of the estimator's smoothed sample; the ends are handled by scipy's
    ``mode="interp"`` (a polynomial fitted to the first / last ``window`` samples).

    Parameters
    ----------
    q : (N, n) array or (N,) array
        Positions [rad] sampled every ``period_s``, oldest first; N >= window.
    period_s : float
        Sampling period [s], > 0.
    window : int
        Window length, odd, >= 5.
    polyorder : int
        Polynomial degree, ``2 <= polyorder < window``.

    Returns
    -------
    (q, qdot, qddot) : three arrays of the shape of ``q``
        Smoothed positions [rad], velocities [rad/s] and accelerations [rad/s²]; exact for polynomials of degree
        <= polyorder.
    """
    _check_period("savgol_derivatives", period_s)
    _check_window("savgol_derivatives", window, polyorder)
    q = np.asarray(q, dtype=float)
    if q.ndim not in (1, 2) or q.shape[0] < window:
        raise ValueError(
            f"savgol_derivatives: q: expected an (N,) or (N, n) array with N >= window={window}, "
            f"received shape {q.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ValueError("savgol_derivatives: q: expected finite values, received non-finite entries")
    return tuple(savgol_filter(q, window, polyorder, deriv=d, delta=period_s, axis=0, mode="interp") for d in range(3))
