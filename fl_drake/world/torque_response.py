"""First-order motor torque response with additive torque noise: what the motor applies, given the command.

:class:`TorqueResponse` outputs the motor torque of step k,

    ``τ_k = clip(τ_{k−1} + k_r ⊙ (τ_des,k − τ_{k−1}) + w_k, −τ_max, τ_max)``,   ``τ_{−1} = 0``,

the DFKI benchmark's torque responsiveness and torque noise (``u_out = u_last + k_r (u − u_last) + N(σ)``, then
clipped to the motor limit; their ``u_last`` is the previous applied torque, noise and clipping included, as
``τ_{k−1}`` here). ``k_r = 1`` is an ideal motor (``τ_k = τ_des,k + w_k``); ``k_r < 1`` lags, ``1 < k_r <= 2``
overshoots and rings (``(1 − k_r)^k``); for a step ``τ_des = U`` without noise or clipping
``τ_k = U (1 − (1 − k_r)^{k+1})``. The noise ``w_k`` comes in on the optional ``torque_noise`` input (0 when not
connected), e.g. from a :class:`~fl_drake.world.noise_source.GaussianNoiseSource`.

Timing
------
The same scheme as :class:`~fl_drake.world.JointEncoder`: ``τ_k`` is a direct-feedthrough function of the command
of step k and the stored ``τ_{k−1}``, formed once per tick in a cache entry; a periodic *unrestricted* update at
``t_k`` stores ``(k, τ_k)`` from the same context from which a discrete MultibodyPlant takes its step, so the plant
applies ``τ_k`` over ``k → k+1``. While the stored index equals the current step the output is the held ``τ_k``
(loggers, later update phases and faster plants read the same value within the step).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

from fl_drake import _validation as v
from fl_drake._sampling import step_index

__all__ = ["TorqueResponse"]


class TorqueResponse(LeafSystem):
    """Motor torque of a first-order response to the commanded torque, plus torque noise, clipped to the limits.

    Ports
    -----
    input ``commanded_torque`` : (m,)
        τ_des,k [N·m] (the controller's saturated actuation).
    input ``torque_noise`` : (m,)
        w_k [N·m]; optional: an unconnected (or unfixed) port counts as 0.
    output ``motor_torque`` : (m,)
        τ_k [N·m]; connect (padded, if the true plant has more actuators) to ``plant.get_actuation_input_port()``.

    Discrete state ``[k_held, τ_held (m)]``, initially ``[−1, 0]``, updated at every ``period_s``.

    Parameters
    ----------
    num_inputs : int
        m, >= 1.
    response : float or sequence of float
        k_r per actuator (a scalar for all), each in (0, 2].
    period_s : float
        Tc [s], > 0.
    torque_limits : float or sequence of float, optional
        τ_max per actuator [N·m], each > 0 (inf allowed); None = no clipping.
    """

    def __init__(self, num_inputs: int, response: float | tuple[float, ...], period_s: float,
                 torque_limits: float | tuple[float, ...] | None = None):
        super().__init__()
        owner = type(self).__name__
        m = v.integer(owner, "num_inputs", num_inputs, 1)
        gain = np.asarray(v.real_tuple(owner, "response", (response,) * m if v.is_real(response) else response,
                                       size=m, low=0.0, low_open=True))
        if np.any(gain > 2.0):
            raise v.fail(owner, "response", f"{m} values in (0, 2]", response)
        self._gain = gain
        self._period = v.positive(owner, "period_s", period_s, unit="s")
        self._limits = None
        if torque_limits is not None:
            limits = (torque_limits,) * m if v.is_real(torque_limits) else torque_limits
            if isinstance(limits, str | bytes) or not isinstance(limits, tuple | list | np.ndarray):
                raise v.fail(owner, "torque_limits", f"None or {m} values > 0 [N·m]", torque_limits)
            array = np.asarray([float(x) if v.is_real(x) else math.nan for x in limits])
            if array.size != m or np.any(~(array > 0.0)):
                raise v.fail(owner, "torque_limits", f"None or {m} values > 0 [N·m]", torque_limits)
            self._limits = array
        self._m = m
        self._state_index = self.DeclareDiscreteState(np.concatenate([[-1.0], np.zeros(m)]))
        self._commanded_port = self.DeclareVectorInputPort("commanded_torque", m)
        self._noise_port = self.DeclareVectorInputPort("torque_noise", m)
        self._tick_cache = self.DeclareCacheEntry(
            "motor torque of the current step",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(m + 1)).Clone, calc=self._calc_tick),
            {self.time_ticket(), self.xd_ticket(), self._commanded_port.ticket(), self._noise_port.ticket()},
        )
        self._motor_port = self.DeclareVectorOutputPort("motor_torque", m, self._calc_motor_torque,
                                                        prerequisites_of_calc={self._tick_cache.ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._store)

    @property
    def response(self) -> np.ndarray:
        """k_r per actuator, ``(m,)``."""
        return self._gain.copy()

    @property
    def torque_limits(self) -> np.ndarray | None:
        """τ_max per actuator ``(m,)`` [N·m], or None."""
        return None if self._limits is None else self._limits.copy()

    def get_commanded_torque_input_port(self):
        """Input port ``commanded_torque`` (m) [N·m]."""
        return self._commanded_port

    def get_torque_noise_input_port(self):
        """Input port ``torque_noise`` (m) [N·m] (optional)."""
        return self._noise_port

    def get_motor_torque_output_port(self):
        """Output port ``motor_torque`` (m) [N·m]."""
        return self._motor_port

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        out = value.get_mutable_value()
        k = max(step_index(context.get_time(), self._period), 0)
        x = context.get_discrete_state(self._state_index).get_value()
        out[0] = float(k)
        if x[0] == k:
            out[1:] = x[1:]
            return
        previous = x[1:]
        torque = previous + self._gain * (self._commanded_port.Eval(context) - previous)
        if self._noise_port.HasValue(context):
            torque = torque + self._noise_port.Eval(context)
        if self._limits is not None:
            torque = np.clip(torque, -self._limits, self._limits)
        out[1:] = torque

    def _calc_motor_torque(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[1:])

    def _store(self, context: Context, state: State) -> None:
        state.get_mutable_discrete_state(self._state_index).SetFromVector(self._tick_cache.Eval(context))
