"""Finite-difference state and acceleration estimation from sampled joint positions.

:class:`FiniteDifferenceEstimator` turns the measured positions ``q_k`` (one sample per period Tc) into

* ``estimated_state`` = ``(q_k, q̇_k)`` for the controller at step k, with the backward difference
  ``q̇_k = (q_k - q_{k-1}) / Tc`` (causal; ``q̇ = 0`` while only one sample exists). For a discrete
  MultibodyPlant with ``time_step = Tc`` (semi-implicit Euler, ``q_{k+1} = q_k + Tc·v_{k+1}`` for revolute
  joints) this *is* the plant's velocity ``v_k``, exactly. Or a causal FIR ``q̇_k = Σ_i c_i q_{k−i}``
  (``velocity_weights``, e.g. the least-squares slope of :func:`fl_drake.config.sensing.causal_slope_weights` that
  :meth:`fl_drake.config.SensingConfig.controller_velocity_weights` picks for a coarse encoder) once w samples
  exist.
* ``sample`` = ``(q, q̇, q̈)`` of the earlier step ``k - lag``, formed a posteriori with ``q_k`` already known:

  - central differences (``smoothing_window=None``, ``lag = 1``):
    ``q = q_{k-1}``, ``q̇ = (q_k - q_{k-2}) / (2 Tc)``, ``q̈ = (q_k - 2 q_{k-1} + q_{k-2}) / Tc²``;
  - a centred (non-causal) Savitzky-Golay window of odd length w (``lag = (w - 1) // 2``): the value, first and
    second derivative at the window's centre of the least-squares polynomial of degree ``polyorder`` through the
    last w samples. The FIR weights come from :func:`scipy.signal.savgol_coeffs` once, at construction; each
    evaluation is one ``(3, w) @ (w, n)`` product.

  Both are exact on trajectories that are polynomials of degree <= 2 in t (SG for any ``polyorder >= 2``).
  For a discrete plant at Tc the central ``q̈`` is exactly the acceleration realised over step ``k - 1`` (under
  the torque applied in that step). The SG ``q̈`` is a weighted average ``Σ_j w_j a_j`` (weights summing to 1,
  :func:`fl_drake.config.sensing.acceleration_average_weights`) of the realised accelerations
  ``a_j = (q_{j+1} - 2 q_j + q_{j-1}) / Tc²`` across the window, so the residual target pairs it with the same
  average of the torques that acted (:mod:`fl_drake.residual.residual_targets`).
  ``sample_velocity="backward"`` replaces q̇ by ``q̇ - (Tc / 2) q̈`` (for central differences:
  ``(q_{k-1} - q_{k-2}) / Tc``): the velocity of the state from which a discrete semi-implicit-Euler plant at Tc
  computed the acceleration q̈ -- use it when the sample must be the plant's own (q, v) of step ``k - lag`` (e.g. to
  evaluate dynamics at the sample's state); "central" is the second-order estimate of the continuous q̇(t).
* ``sample_valid`` = 1.0 once the history holds the whole stencil (3 or w samples), else 0.0 (``sample`` = 0 then).

Timing: the outputs are direct-feedthrough functions of the input plus the history held in discrete state, which
a periodic *unrestricted* update at ``period_s`` shifts, with the step index stored beside it (the same rule, and the
same reason for an unrestricted update, as :class:`~fl_drake.world.joint_encoder.JointEncoder`): before the updates
at ``t_k`` the window is ``[input, stored history]``; once the estimator's own update at ``t_k`` has stored ``q_k``
(stored index = current step) the window is the stored history. So a discrete plant's update at ``t_k`` gets a
torque computed from ``(q_k, q̇_k)`` with no extra delay, and a logger or another system's discrete update at ``t_k``
reads the same values before or after the updates at ``t_k``: the sample of step ``k - lag``, formed with ``q_k``.

:func:`savgol_derivatives` is the offline counterpart for a whole logged trial. The numpy arithmetic --
:class:`PositionWindow` (memory, estimate, sample), :func:`shift_history` (shared with the encoder) and
:func:`check_velocity_weights` -- lives in a private module and is re-exported here.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer
from scipy.signal import savgol_filter

from fl_drake import _validation as v
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.residual._position_window import PositionWindow, check_velocity_weights, shift_history
from fl_drake.residual.step_records import step_index

__all__ = ["FiniteDifferenceEstimator", "PositionWindow", "check_velocity_weights", "savgol_derivatives",
           "shift_history"]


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
    entry (prerequisites: time, discrete state, ``measured_position``) that the three outputs and the shift read.
    A tick invalidates that entry more often than its value changes (the clock reaching t_k, this system's own
    update), so the entry's calculation keeps a memo of its last result, keyed by everything the result depends on
    (the step index, the memory and the measurement); it changes no value and holds nothing a simulation could see.

    Parameters
    ----------
    num_positions : int
        n, >= 1.
    config : EstimatorConfig or None
        Central differences (None) or a Savitzky–Golay window.
    period_s : float, optional
        Sampling period Tc [s], > 0 (keyword; default 1e-3 s).
    velocity_weights : array_like, optional
        Causal FIR weights [1/s] of the estimate's velocity, newest first (keyword; :func:`check_velocity_weights`,
        e.g. :meth:`fl_drake.config.SensingConfig.controller_velocity_weights`); None = the backward difference.
        With w > 2 weights the memory keeps ``max(H, w)`` positions and the estimate uses the filter once w
        samples exist (the backward difference before).
    """

    def __init__(self, num_positions: int, config: EstimatorConfig | None = None, *,
                 period_s: float | None = None, velocity_weights: np.ndarray | None = None):
        super().__init__()
        owner = "FiniteDifferenceEstimator"
        n = v.integer(owner, "num_positions", num_positions, 1)
        config = EstimatorConfig() if config is None else v.instance(owner, "config", config, EstimatorConfig)
        self._period = v.positive(owner, "period_s", 1e-3 if period_s is None else period_s, unit="s")
        self._n = n
        self._config = config
        self._window = PositionWindow(n, config, self._period, velocity_weights)
        self._memo: dict[tuple[int, bytes, bytes], np.ndarray] = {}  # the last tick's result (see Performance)
        self._state_index = self.DeclareDiscreteState(self._window.initial())
        self._measured_position_port = self.DeclareVectorInputPort("measured_position", n)
        # One cache entry per tick holds everything derived from the window: the state after this tick's shift,
        # then the three outputs, so the window is formed once however many readers (and the update) need it.
        self._tick_cache = self.DeclareCacheEntry(
            "window, estimate and sample of the current step",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(self._window.tick_size)).Clone, calc=self._calc_tick),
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
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._shift)

    @property
    def config(self) -> EstimatorConfig:
        """The estimator's configuration."""
        return self._config

    @property
    def period_s(self) -> float:
        """Sampling period Tc [s]."""
        return self._period

    @property
    def lag(self) -> int:
        """Steps between the current step and the sample's step."""
        return self._config.lag

    @property
    def sample_weights(self) -> np.ndarray:
        """(3, H) FIR weights applied to the position window (newest first) to form the sample (a copy)."""
        return self._window.weights

    @property
    def velocity_weights(self) -> np.ndarray:
        """(w,) FIR weights of the estimate's velocity [1/s], newest first (a copy)."""
        return self._window.velocity_weights

    @property
    def velocity_lag_s(self) -> float:
        """How far behind t_k the velocity estimate's time lies [s]: δ = −½ Tc² Σ_i i² c_i.

        For weights c_i on q_{k−i} (Σ c_i = 0, −Tc Σ i c_i = 1) the estimate of a quadratic q(t) is exactly
        q̇(t_k − δ): the backward difference's δ is Tc/2, a least-squares slope over w samples' (w − 1)·Tc/2.
        A stabilizer that compares the estimate with a plan's velocity at t_k instead sees a false error of
        δ·q̈_d (:class:`~fl_drake.controller.trajectory_stabilizer.TrajectoryStabilizer`'s ``velocity_lag_s``).
        """
        c = self._window.velocity_weights
        return float(-0.5 * self._period**2 * np.sum(np.arange(c.size) ** 2 * c))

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
        k = step_index(context.get_time(), self._period)
        held = context.get_discrete_state(self._state_index).get_value()
        # after this system's update at t_k the memory stores step k and the measurement is not read
        measured = None if int(held[1] + 0.5) > 0 and held[0] == k else self._measured_position_port.Eval(context)
        key = (k, held.tobytes(), b"" if measured is None else measured.tobytes())
        out = value.get_mutable_value()
        known = self._memo.get(key)
        if known is not None:
            out[:] = known
            return
        self._window.tick(held, k, lambda: measured, out)
        known = out.copy()  # the same tick seen after the shift: memory = this result's, measurement unread
        self._memo = {key: known, (k, known[self._window.state_slice].tobytes(), b""): known}

    def _calc_estimated_state(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._window.estimate_slice])

    def _calc_sample(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._window.sample_slice])

    def _calc_sample_valid(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._window.valid_slice])

    def _shift(self, context: Context, state: State) -> None:
        state.get_mutable_discrete_state(self._state_index).SetFromVector(
            self._tick_cache.Eval(context)[self._window.state_slice]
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
    v.positive("savgol_derivatives", "period_s", period_s, unit="s")
    try:
        EstimatorConfig(smoothing_window=window, polyorder=polyorder)
    except ValueError as err:
        raise ValueError(f"savgol_derivatives.window, polyorder: expected an odd window in [5, 101] and "
                         f"2 <= polyorder < window, received ({window!r}, {polyorder!r}) ({err})") from None
    q = np.asarray(q, dtype=float)
    if q.ndim not in (1, 2) or q.shape[0] < window:
        raise ValueError(
            f"savgol_derivatives: q: expected an (N,) or (N, n) array with N >= window={window}, "
            f"received shape {q.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ValueError("savgol_derivatives: q: expected finite values, received non-finite entries")
    return tuple(savgol_filter(q, window, polyorder, deriv=d, delta=period_s, axis=0, mode="interp") for d in range(3))
