"""The estimator and the torque-residual target of the learned FL loop in one system: one cache entry, one update.

:class:`TorqueResidualSampler` is :class:`~fl_drake.systems.FiniteDifferenceEstimator` and
:class:`~fl_drake.systems.TorqueResidualTarget` fused, with the same arithmetic (the estimator's
:class:`~fl_drake.systems.finite_difference.PositionWindow`; the target's base
:class:`~fl_drake.systems.residual_targets.TorqueResidualTargetBase`) and the same timing:

* ``estimated_state`` ``(q_k, q̇_k)`` is a direct-feedthrough output of the measured positions and the held
  window, formed in the one per-tick cache entry (read by the controller for the plant's step at ``t_k``);
* one periodic *unrestricted* update at ``t_k`` shifts the window, stores the record of step k (the state estimate,
  u, ε and the requested torque the controller used at ``t_k``), forms the pair ``(X, Y)`` of step ``k − lag``
  from the sample of the shifted window, and holds it with the query ``(q̂_k, q̂̇_k, u_k)`` in discrete state, read
  through *state* output ports (no Python when the learner reads them in the discrete phase of ``t_k``).

What the fusion saves per control period against the two systems: the estimator's own update event, its
``sample`` and ``sample_valid`` output evaluations, and the target's evaluations of them (measured in
``benchmarks/bench_tracking.py``). The tracking builder uses it for the learned controller and names it
``estimator`` (the estimator is its direct-feedthrough half; the residual target its update).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, State, ValueProducer

from fl_drake import _validation as v
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.systems.finite_difference import PositionWindow
from fl_drake.systems.residual_targets import ResidualTargetConfig, TorqueResidualTargetBase
from fl_drake.systems.step_records import step_index

__all__ = ["TorqueResidualSampler"]


class TorqueResidualSampler(TorqueResidualTargetBase):
    """Finite-difference estimator + torque-residual target (see the module docstring).

    Ports
    -----
    input ``measured_position`` : (n,)
        Measured joint positions [rad], one sample per period.
    inputs ``applied_state``, ``applied_acceleration``, ``applied_correction``, ``requested_force``
        As :class:`~fl_drake.systems.residual_targets.TorqueResidualTargetBase` (``applied_state``: the
        ``estimated_state`` the controller uses, possibly with added noise).
    output ``estimated_state`` : (2n,)
        ``(q_k, q̇_k)`` [rad, rad/s], backward difference (direct feedthrough).
    outputs ``training_input``, ``training_target``, ``training_valid``, ``query`` : (3n,), (n,), (1,), (3n,)
        As :class:`~fl_drake.systems.TorqueResidualTarget` (held state).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context or None
        Its context with the nominal parameters (cloned); None = the default context.
    estimator : EstimatorConfig
        Central differences or a Savitzky–Golay window.
    config : ResidualTargetConfig
        The pairing (e.g. :meth:`ResidualTargetConfig.for_estimator` of ``estimator``); its period is the
        sampling period, its lag at least the estimator's.
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None, estimator: EstimatorConfig,
                 config: ResidualTargetConfig) -> None:
        o = "TorqueResidualSampler"
        v.instance(o, "estimator", estimator, EstimatorConfig)
        v.instance(o, "config", config, ResidualTargetConfig)
        if config.lag < estimator.lag:
            raise v.fail(o, "config.lag", f">= the estimator's lag {estimator.lag}", config.lag)
        super().__init__(plant, plant_context, config)
        self._estimator, self._period = estimator, config.period_s
        self._window = PositionWindow(self._n, estimator, self._period)
        self._window_index = self.DeclareDiscreteState(self._window.initial())
        self._measured_position = self.DeclareVectorInputPort("measured_position", self._n)
        self._tick_cache = self.DeclareCacheEntry(
            "window, estimate and sample of the current step",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(self._window.tick_size)).Clone, calc=self._calc_tick),
            {self.time_ticket(), self.discrete_state_ticket(self._window_index), self._measured_position.ticket()},
        )
        self._estimated_state = self.DeclareVectorOutputPort(
            "estimated_state", 2 * self._n, self._calc_estimated_state,
            prerequisites_of_calc={self._tick_cache.ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)

    @property
    def estimator(self) -> EstimatorConfig:
        """The estimator configuration."""
        return self._estimator

    @property
    def lag(self) -> int:
        """Steps between the current step and the estimator's sample."""
        return self._estimator.lag

    def get_measured_position_input_port(self):
        """Input port ``measured_position`` (n)."""
        return self._measured_position

    def get_estimated_state_output_port(self):
        """Output port ``estimated_state`` (2n)."""
        return self._estimated_state

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        self._window.tick(context.get_discrete_state(self._window_index).get_value(),
                          step_index(context.get_time(), self._period),
                          lambda: self._measured_position.Eval(context), value.get_mutable_value())

    def _calc_estimated_state(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._window.estimate_slice])

    def _update(self, context: Context, state: State) -> None:
        window, tick = self._window, self._tick_cache.Eval(context)
        discrete = state.get_mutable_discrete_state()
        if self.record_and_pair(context, discrete, step_index(context.get_time(), self._period),
                                lambda: tick[window.sample_slice], tick[window.valid_slice][0] > 0.5):
            discrete.get_mutable_value(self._window_index)[:] = tick[window.state_slice]
