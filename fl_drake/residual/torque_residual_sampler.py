"""The estimator and the torque-residual target of the learned FL loop in one system: one update per tick, no Python
output.

:class:`TorqueResidualSampler` does what :class:`~fl_drake.residual.FiniteDifferenceEstimator` and
:class:`~fl_drake.residual.TorqueResidualTarget` do together, with the same arithmetic (the FIR weights of
:func:`fl_drake.config.sensing.fir_weights`; the pair of the base
:class:`~fl_drake.residual.residual_targets.TorqueResidualTargetBase`). In the paper's terms it is the block that turns
the measured positions into the controller's state estimate (numerical differentiation) *and* the block that forms
the a-posteriori data point ``(X, Y)`` of eq. (10); both read the same position history, so it is kept once.

**Timing: it samples after the plant's step.** Its one periodic *discrete* update at ``t_k`` runs after the discrete
plant has stepped (Drake 1.51 steps a discrete MultibodyPlant in the unrestricted phase, before the discrete updates
of the tick), so the measured position it reads is ``q_{k+1}``, the sample of the *next* tick, while everything the
controller used over step k is still held: its estimate (this system's state), ``u_k`` and the requested torque (the
FL law's outputs, functions of held state and of ``t_k``) and ``ε_k`` (the learner's held prediction). The update

* stores the record of step k -- the estimate, u, ε and the clipping flag of step k and the position ``q_{k+1}``
  measured at its end -- in a :class:`~fl_drake.residual.step_records.StepRecords` ring (O(1));
* holds the estimate of step k + 1, ``(q_{k+1}, q̇_{k+1})``, in discrete state: ``estimated_state`` is a *state*
  output port (no Python when the controller reads it). ``q̇_{k+1} = (q_{k+1} − q_k) / Tc`` (the backward
  difference; for a discrete plant at Tc exactly its velocity), or the causal ``velocity_weights`` given
  (:meth:`fl_drake.config.SensingConfig.controller_velocity_weights`) once enough samples exist;
* forms the sample ``(q, q̇, q̈)`` of step ``k + 1 − lag`` from the recorded positions and the pair with the window
  averages ``(ū, ε̄)`` of the records (one product) and holds ``[X, Y, valid]`` (``training_pair``). A learner
  updating in the discrete phase of ``t_{k+1}`` adds it: the pair of step ``k + 1 − lag``, as with the unrestricted
  :class:`~fl_drake.residual.TorqueResidualTarget` (which forms it at ``t_{k+1}``). The learner predicts at the query
  ``(q̂_k, q̂̇_k, u_k)`` read live (this system's held estimate and the FL law's ``u``; the tracking builder
  multiplexes them), so this system holds no query.

An initialization event sets the estimate of step 0 to ``(q_0, 0)`` from the measured position at t = 0 (before any
step); ``Simulator.Initialize()`` runs it. The measurement path must not hold samples taken *before* the plant's
step unless it is meant to delay them: a sample-and-hold stage (a :class:`~fl_drake.world.JointEncoder` with a
delay d) read here delivers ``m_{k−d}`` at ``t_k``, i.e. a delay of ``d + 1`` for this reader (the tracking builder
builds the measurement path with one period less; :func:`~fl_drake.diagrams.build_tracking_diagram`).

What it saves per control period against the unrestricted estimator + target: the Python output port of the estimate
(and its evaluation by the controller and the loggers), a second update event and the separate window shift
(measured in ``benchmarks/bench_tracking.py``). The tracking builder names it ``estimator_and_residual_target``.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, EventStatus

from fl_drake import _validation as v
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.sensing import fir_weights
from fl_drake.residual.finite_difference import check_velocity_weights
from fl_drake.residual.residual_targets import ResidualTargetConfig, TorqueResidualTargetBase
from fl_drake.residual.step_records import STEP_TOLERANCE

__all__ = ["TorqueResidualSampler"]


class TorqueResidualSampler(TorqueResidualTargetBase):
    """Finite-difference estimator + torque-residual target, sampling after the plant's step (see the module).

    Ports
    -----
    input ``measured_position`` : (n,)
        Measured joint positions [rad]; read in the discrete phase of ``t_k``: the sample of step k + 1.
    inputs ``applied_state``, ``applied_acceleration``, ``applied_correction``, ``requested_force`` (or ``applied``)
        As :class:`~fl_drake.residual.residual_targets.TorqueResidualTargetBase`: what acted over step k
        (``applied_state``: the ``estimated_state`` the controller uses, possibly with added noise).
    output ``estimated_state`` : (2n,)
        ``(q_k, q̇_k)`` [rad, rad/s], held state.
    outputs ``training_pair`` (4n + 1); ``training_input``, ``training_target``, ``training_valid``
        The pair of step ``k − lag`` during step k (held state).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context or None
        Its context with the nominal parameters (cloned); None = the default context.
    estimator : EstimatorConfig
        Central differences or a Savitzky–Golay window (the a-posteriori sample).
    config : ResidualTargetConfig
        The pairing (e.g. :meth:`ResidualTargetConfig.for_estimator` of ``estimator``); its period is the
        sampling period, its lag at least the estimator's.
    velocity_weights : array_like, optional
        ``(w,)`` causal FIR weights [1/s] of the controller's velocity, newest first
        (:func:`~fl_drake.residual.finite_difference.check_velocity_weights`); None = the backward difference.
    packed_applied : bool
        One input ``applied`` (5n) instead of the four ``applied_*`` / ``requested_force`` ports (see the base).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None, estimator: EstimatorConfig,
                 config: ResidualTargetConfig, velocity_weights: np.ndarray | None = None, *,
                 packed_applied: bool = False) -> None:
        o = "TorqueResidualSampler"
        v.instance(o, "estimator", estimator, EstimatorConfig)
        v.instance(o, "config", config, ResidualTargetConfig)
        if config.lag < estimator.lag:
            raise v.fail(o, "config.lag", f">= the estimator's lag {estimator.lag}", config.lag)
        period = config.period_s
        velocity = check_velocity_weights(o, velocity_weights, period)
        sample = fir_weights(estimator, period)
        if velocity.size > sample.shape[1]:  # keep as many positions as the velocity filter reads
            sample = np.hstack([sample, np.zeros((3, velocity.size - sample.shape[1]))])
        super().__init__(plant, plant_context, config, sample_weights=sample, packed_applied=packed_applied,
                         sample_age=config.lag - 1, hold_query=False)
        self._estimator, self._velocity = estimator, velocity
        n, records = self._n, self._records
        self._taps = velocity.size
        # The FIR velocity over the recorded end-of-step positions (newest first), as a table over the ring.
        self._velocity_table = records.phase_table(velocity).reshape(records.depth, records.depth)
        self._inverse_period = 1.0 / period
        self._estimate_index = self.DeclareDiscreteState(np.zeros(2 * n))
        self._measured_position = self.DeclareVectorInputPort("measured_position", n)
        self._estimated_state = self.DeclareStateOutputPort("estimated_state", self._estimate_index)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    @property
    def estimator(self) -> EstimatorConfig:
        """The estimator configuration."""
        return self._estimator

    @property
    def lag(self) -> int:
        """Steps between the current step and the estimator's sample."""
        return self._estimator.lag

    @property
    def velocity_weights(self) -> np.ndarray:
        """``(w,)`` FIR weights of the controller's velocity [1/s], newest first (a copy)."""
        return self._velocity.copy()

    def get_measured_position_input_port(self):
        """Input port ``measured_position`` (n)."""
        return self._measured_position

    def get_estimated_state_output_port(self):
        """Output port ``estimated_state`` (2n)."""
        return self._estimated_state

    def _initialize(self, context: Context, discrete) -> EventStatus:
        """At t = 0 (before any step): the estimate ``(q_0, 0)``, no records."""
        estimate = discrete.get_mutable_value(self._estimate_index)
        estimate[:self._n] = self._measured_position.Eval(context)
        estimate[self._n:] = 0.0
        discrete.get_mutable_value(self._records_index)[:] = self._records.initial()
        return EventStatus.Succeeded()

    def _update(self, context: Context, discrete) -> EventStatus:
        n = self._n
        k = int(context.get_time() * self._inverse_period + STEP_TOLERANCE)
        position = self._measured_position.Eval(context)  # q_{k+1}: the plant has stepped
        records = discrete.get_mutable_value(self._records_index)
        first = records[1] < 0.5  # the first update of the run: the previous sample is the initial estimate
        consecutive = first or records[0] == k - 1
        count = self.record_and_pair(context, discrete, k, None, True, position)
        if count == 0:  # step k was stored already
            return EventStatus.Succeeded()
        estimate = discrete.get_mutable_value(self._estimate_index)
        velocity = estimate[n:]
        if count >= self._taps > 2:
            positions = records[2:].reshape(self._depth, self._record_size)[:, self._position_cols]
            np.dot(self._velocity_table[k % self._depth], positions, out=velocity)
        elif consecutive:
            np.subtract(position, estimate[:n], out=velocity)
            velocity *= self._inverse_period
        else:  # a time jump: no previous sample of this run
            velocity[:] = 0.0
        estimate[:n] = position
        return EventStatus.Succeeded()
