"""Training pairs for learned feedback linearization: ``Y = M̂(q)(u − q̈) + ε`` from the command that actually acted.

Paper, eq. (10) (:func:`fl_drake.residuals.torque_residual`): under ``τ = M̂u + n̂ + ε`` a plant ``M q̈ + n = τ``
satisfies ``M̂(q)(u − q̈) + ε = ΔM(q) q̈ + Δn(q, q̇)``: the left side is computable a posteriori from the measured
acceleration and the command, the right side is the torque the nominal model misses. The identity holds only if
``u`` and ``ε`` are the ones that produced the torque acting over the step whose acceleration ``q̈`` is measured.

**Pairing over the estimator's window.** The estimator's ``q̈`` of the sample's step is a weighted average of the
accelerations the plant realised step by step, ``q̈ = Σ_j w_j a_j`` (weights summing to 1, from
:func:`fl_drake.config.sensing.acceleration_average_weights`: ``w = (1,)`` for central differences, a bump over
``w − 2`` steps for a Savitzky–Golay window of length w). Each ``a_j`` is paired exactly, at its own state, with the
``u_j`` and ``ε_j`` that produced it: ``Y_j = M̂(q_j)(u_j − a_j) + ε_j = Δτ_j``. Averaged with the same weights, and
with ``M̂`` taken at the sample's ``q`` (the window spans a few ms, over which M̂ barely changes), the target is ::

    Y = M̂(q)(ū − q̈) + ε̄ = Σ_j w_j Y_j ≈ Σ_j w_j Δτ_j,     ū = Σ_j w_j u_j,  ε̄ = Σ_j w_j ε_j,

the same weighted average of the commands and corrections that acted over the window (``acceleration_weights``),
not those of the centre step alone: while ε is being learned it changes quickly, and pairing the smoothed q̈ with
one step's ε was inconsistent (measured: 20-bit encoder with friction, a 21-sample window and GP noise 1e-4 gave
nominal/learned ≈ 1 with the one-step pair, 58-283 with the averaged one; see :class:`fl_drake.config.SensingConfig`).
The input's acceleration block stays the command ``u`` of the sample's own step (``acceleration_input =
"commanded"``): the queries are at the commands of single steps, and data at the window average ``ū`` instead
measured 2-4× worse. With central differences the averaged and the one-step pair coincide.

**Record scheme** (:class:`~fl_drake.systems.step_records.StepRecords`): a periodic *unrestricted* update at every
tick ``t_k = k Tc`` stores the record of step k -- the controller's state estimate ``(q̂, q̂̇)``, its ``u``, the ``ε``
it adds, and whether the requested torque exceeded the effort limits -- read from the same context as a discrete
plant's own update at ``t_k`` (Drake applies every unrestricted update of a tick together, before the discrete
updates). In the same update it forms the pair of the sample of step ``k − lag`` (records looked up by their step
index: a missing record -- the first ticks, a time jump -- is simply not found) and the query ``(q̂_k, q̂̇_k, u_k)``,
and holds them in discrete state. The outputs are *state* output ports (no Python on the read path): a learner
updating in the discrete phase of ``t_k`` reads the pair of step ``k − lag`` and the query of step k.

``lag`` includes a stated measurement delay (the sample of tick k is then of the physical step ``k − lag``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex
from pydrake.systems.framework import Context, LeafSystem, State

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.config.sensing import acceleration_average_weights
from fl_drake.residuals import torque_residual
from fl_drake.systems.step_records import StepRecords, step_index

__all__ = ["ACCELERATION_INPUTS", "STATE_SOURCES", "ResidualTargetConfig", "TorqueResidualTarget",
           "TorqueResidualTargetBase"]

ACCELERATION_INPUTS = tuple(m.value for m in AccelerationInput)
"""Deprecated (one release): use :class:`fl_drake.choices.AccelerationInput`."""
STATE_SOURCES = tuple(m.value for m in StateSource)
"""Deprecated (one release): use :class:`fl_drake.choices.StateSource`."""


@dataclass(frozen=True)
class ResidualTargetConfig:
    """Settings of :class:`TorqueResidualTarget` (the same fields as the Pendubot's actuated-residual target).

    Parameters
    ----------
    period_s : float
        Control period Tc [s], > 0 (the estimator's and the controller's).
    lag : int
        Periods between the current step and the sample's physical step: the estimator's lag plus a stated
        measurement delay, >= 1.
    acceleration_input : AccelerationInput
        Last block of X: the measured q̈ (``"measured"``, the paper) or the command u of the sample's step
        (``"commanded"``).
    state_source : StateSource
        (q, q̇) of X and the q of M̂: the estimate the controller applied at the sample's step (``"applied"``) or the
        estimator's a-posteriori ``"sample"``.
    skip_saturated : bool
        Flag the pairs invalid when a step of the window requested more than the effort limits.
    acceleration_weights : tuple[float, ...] or None
        Weights of the steps ``k − lag − m … k − lag + m`` (oldest first, odd length 2m + 1 with m < lag) in the
        estimator's q̈ (see the module docstring); None = the sample's step alone, ``(1.0,)``.
    """

    period_s: float = 1e-3
    lag: int = 1
    acceleration_input: AccelerationInput = AccelerationInput.MEASURED
    state_source: StateSource = StateSource.APPLIED
    skip_saturated: bool = True
    acceleration_weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        o = "ResidualTargetConfig"
        object.__setattr__(self, "period_s", v.positive(o, "period_s", self.period_s, unit="s"))
        object.__setattr__(self, "lag", v.integer(o, "lag", self.lag, 1))
        object.__setattr__(self, "acceleration_input", v.choice(o, "acceleration_input", self.acceleration_input,
                                                                AccelerationInput))
        object.__setattr__(self, "state_source", v.choice(o, "state_source", self.state_source, StateSource))
        object.__setattr__(self, "skip_saturated", v.boolean(o, "skip_saturated", self.skip_saturated))
        if self.acceleration_weights is not None:
            weights = v.real_tuple(o, "acceleration_weights", self.acceleration_weights)
            if len(weights) % 2 == 0 or len(weights) // 2 >= self.lag:
                raise v.fail(o, "acceleration_weights", f"an odd number 2m + 1 of weights with m < lag = {self.lag}",
                             self.acceleration_weights)
            object.__setattr__(self, "acceleration_weights", weights)

    @classmethod
    def for_estimator(cls, estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig,
                      delay_steps: int = 0, average: bool = True) -> ResidualTargetConfig:
        """The target that pairs the samples of ``estimator`` (the learning choices of ``learning``).

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator whose samples the target reads.
        period_s : float
            Control period Tc [s].
        learning : ResidualLearningConfig
            ``acceleration_input``, ``state_source``, ``skip_saturated``.
        delay_steps : int
            Stated measurement delay in periods, >= 0 (added to the lag).
        average : bool
            Pair with the window average of u and ε (the module docstring); False: the sample's step alone.
        """
        v.instance("ResidualTargetConfig.for_estimator", "estimator", estimator, EstimatorConfig)
        v.instance("ResidualTargetConfig.for_estimator", "learning", learning, ResidualLearningConfig)
        weights = tuple(acceleration_average_weights(estimator, period_s)[::-1]) if average else None
        return cls(period_s=period_s, lag=estimator.lag + v.integer("ResidualTargetConfig", "delay_steps",
                                                                    delay_steps, 0),
                   acceleration_input=learning.acceleration_input, state_source=learning.state_source,
                   skip_saturated=learning.skip_saturated, acceleration_weights=weights)


class TorqueResidualTargetBase(LeafSystem):
    """What every torque-residual target shares: the records, the pair formula, the pair and query ports.

    Subclasses add where the a-posteriori sample comes from (:class:`TorqueResidualTarget`: input ports;
    :class:`~fl_drake.systems.TorqueResidualSampler`: its own estimator) and declare the periodic unrestricted update
    that calls :meth:`record_and_pair`. The records are a :class:`~fl_drake.systems.step_records.StepRecords` of
    fields ``state`` 2n, ``u`` n, ``eps`` n, ``saturated`` 1, depth ``lag + m + 1`` (the window
    ``k − lag − m … k − lag + m``); then one discrete group per held output.

    Ports (declared here)
    ---------------------
    input ``applied_state`` (2n), ``applied_acceleration`` (n), ``applied_correction`` (n), ``requested_force`` (n)
        What the controller used, commanded, added and requested (before clipping) at this step.
    output ``training_input`` (3n), ``training_target`` (n), ``training_valid`` (1), ``query`` (3n)
        The held pair of step ``k − lag`` and the query ``(q̂_k, q̂̇_k, u_k)`` (state output ports).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context or None
        Context holding the nominal parameters (cloned, never mutated); None = the plant's default context.
    config : ResidualTargetConfig
        Period, lag, pairing and input choices.

    Notes
    -----
    Performance cache: the cloned nominal context is scratch space (positions set per pair).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None, config: ResidualTargetConfig) -> None:
        super().__init__()
        n = v.check_plant(plant)
        self._config, self._n, self._plant = config, n, plant
        if plant_context is None:
            self._plant_context = plant.CreateDefaultContext()
        else:
            plant.ValidateContext(plant_context)
            self._plant_context = plant_context.Clone()
        weights = (1.0,) if config.acceleration_weights is None else config.acceleration_weights
        self._weights = np.asarray(weights)[::-1].copy()  # newest first: slots lag − m … lag + m
        half = len(weights) // 2
        self._first_slot, self._last_slot = config.lag - half, config.lag + half
        self._records = StepRecords({"state": 2 * n, "u": n, "eps": n, "saturated": 1}, self._last_slot + 1)
        self._limits = _generalized_effort_limits(plant)
        self._limited = bool(np.isfinite(self._limits).any())
        self._ones = np.ones(len(weights))
        self._lag_row = config.lag - self._first_slot  # row of the sample's own step in the window
        self._applied = config.state_source == StateSource.APPLIED
        self._measured = config.acceleration_input == AccelerationInput.MEASURED
        self._records_index = self.DeclareDiscreteState(self._records.initial())
        self._x_index = self.DeclareDiscreteState(np.zeros(3 * n))
        self._y_index = self.DeclareDiscreteState(np.zeros(n))
        self._valid_index = self.DeclareDiscreteState(np.zeros(1))
        self._query_index = self.DeclareDiscreteState(np.zeros(3 * n))
        self._applied_state = self.DeclareVectorInputPort("applied_state", 2 * n)
        self._applied_acceleration = self.DeclareVectorInputPort("applied_acceleration", n)
        self._applied_correction = self.DeclareVectorInputPort("applied_correction", n)
        self._requested_force = self.DeclareVectorInputPort("requested_force", n)
        self._training_input = self.DeclareStateOutputPort("training_input", self._x_index)
        self._training_target = self.DeclareStateOutputPort("training_target", self._y_index)
        self._training_valid = self.DeclareStateOutputPort("training_valid", self._valid_index)
        self._query = self.DeclareStateOutputPort("query", self._query_index)

    @property
    def config(self) -> ResidualTargetConfig:
        """The target configuration."""
        return self._config

    @property
    def records(self) -> StepRecords:
        """The record layout (the records' discrete-state group)."""
        return self._records

    def get_applied_state_input_port(self):
        """Input port ``applied_state`` (2n)."""
        return self._applied_state

    def get_applied_acceleration_input_port(self):
        """Input port ``applied_acceleration`` (n)."""
        return self._applied_acceleration

    def get_applied_correction_input_port(self):
        """Input port ``applied_correction`` (n)."""
        return self._applied_correction

    def get_requested_force_input_port(self):
        """Input port ``requested_force`` (n)."""
        return self._requested_force

    def get_training_input_output_port(self):
        """Output port ``training_input`` (3n): X."""
        return self._training_input

    def get_training_target_output_port(self):
        """Output port ``training_target`` (n): Y."""
        return self._training_target

    def get_training_valid_output_port(self):
        """Output port ``training_valid`` (1)."""
        return self._training_valid

    def get_query_output_port(self):
        """Output port ``query`` (3n): ``(q̂_k, q̂̇_k, u_k)``."""
        return self._query

    def record_and_pair(self, context: Context, discrete: object, k: int, sample: Callable[[], np.ndarray],
                        sample_valid: bool) -> bool:
        """Store the record of step ``k``, hold the query and the pair of step ``k − lag`` (the update's body).

        Parameters
        ----------
        context : Context
            This system's context at ``t_k`` (the inputs of step k).
        discrete : DiscreteValues
            The update's mutable discrete state.
        k : int
            Step index.
        sample : callable
            Returns the ``(3n,)`` a-posteriori sample ``(q, q̇, q̈)`` of step ``k − lag`` (called only if needed).
        sample_valid : bool
            Whether that sample is valid.

        Returns
        -------
        bool
            False if step k was already stored (nothing changed).
        """
        records, n = self._records, self._n
        old = context.get_discrete_state(self._records_index).get_value()
        if records.newest_step(old) == k:  # already stored at this step (time did not advance)
            return False
        applied_state = self._applied_state.Eval(context)
        u = self._applied_acceleration.Eval(context)
        saturated = 0.0
        if self._limited:
            saturated = float((np.abs(self._requested_force.Eval(context)) > self._limits).any())
        new = discrete.get_mutable_value(self._records_index)
        records.push(old, new, k, {"state": applied_state, "u": u, "eps": self._applied_correction.Eval(context),
                                   "saturated": saturated})
        query = discrete.get_mutable_value(self._query_index)
        query[:2 * n] = applied_state
        query[2 * n:] = u
        x = discrete.get_mutable_value(self._x_index)
        y = discrete.get_mutable_value(self._y_index)
        valid = discrete.get_mutable_value(self._valid_index)
        if sample_valid and k >= self._last_slot and records.count(new) > self._last_slot and self._pair(
                new, sample, x, y):
            valid[0] = 1.0
        else:
            x[:], y[:], valid[0] = 0.0, 0.0, 0.0
        return True

    def _pair(self, records_state: np.ndarray, sample: Callable[[], np.ndarray], x: np.ndarray,
              y: np.ndarray) -> bool:
        n, records = self._n, self._records
        # Records are consecutive rows of named fields (the StepRecords layout): state 2n | u n | eps n | saturated.
        window = records_state[2:].reshape(records.depth, records.record_size)[self._first_slot:self._last_slot + 1]
        if self._config.skip_saturated and window[:, 4 * n].dot(self._ones) > 0.5:
            return False
        values = sample()
        averages = self._weights.dot(window[:, 2 * n:4 * n])  # (ū, ε̄)
        x[:2 * n] = window[self._lag_row, :2 * n] if self._applied else values[:2 * n]
        qddot = values[2 * n:]
        x[2 * n:] = qddot if self._measured else window[self._lag_row, 2 * n:3 * n]
        self._plant.SetPositions(self._plant_context, x[:n])
        torque_residual(self._plant.CalcMassMatrix(self._plant_context), averages[:n], qddot, averages[n:], out=y)
        return True


class TorqueResidualTarget(TorqueResidualTargetBase):
    """GP training pair ``X = (q, q̇, q̈ or u)``, ``Y = M̂(q)(ū − q̈) + ε̄`` of step ``k − lag``, and the query.

    Ports
    -----
    input ``sample`` : (3n,)
        The estimator's a-posteriori ``(q, q̇, q̈)`` of step ``k − lag`` [rad, rad/s, rad/s²].
    input ``sample_valid`` : (1,)
        > 0.5 when ``sample`` is valid.
    inputs ``applied_state``, ``applied_acceleration``, ``applied_correction``, ``requested_force``
        See :class:`TorqueResidualTargetBase`; the step counts as saturated when some joint of ``requested_force``
        exceeds the nominal plant's effort limit.
    outputs ``training_input`` (3n), ``training_target`` (n), ``training_valid`` (1), ``query`` (3n)
        X, Y [N·m], 1.0 if the sample and every record it needs are valid (and, with ``skip_saturated``,
        unclipped), and ``(q̂_k, q̂̇_k, u_k)``: held, see the module docstring.

    A pair whose records are incomplete is held as zeros with ``training_valid = 0``.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context, optional
        Context holding the nominal parameters (cloned, never mutated); default: the plant's default context.
    config : ResidualTargetConfig, optional
        Period, lag, pairing and input choices; ``ResidualTargetConfig()`` by default.
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None,
                 config: ResidualTargetConfig | None = None) -> None:
        config = ResidualTargetConfig() if config is None else v.instance("TorqueResidualTarget", "config", config,
                                                                          ResidualTargetConfig)
        super().__init__(plant, plant_context, config)
        self._sample = self.DeclareVectorInputPort("sample", 3 * self._n)
        self._sample_valid = self.DeclareVectorInputPort("sample_valid", 1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._update)

    def get_sample_input_port(self):
        """Input port ``sample`` (3n)."""
        return self._sample

    def get_sample_valid_input_port(self):
        """Input port ``sample_valid`` (1)."""
        return self._sample_valid

    def _update(self, context: Context, state: State) -> None:
        self.record_and_pair(context, state.get_mutable_discrete_state(),
                             step_index(context.get_time(), self._config.period_s),
                             lambda: self._sample.Eval(context), self._sample_valid.Eval(context)[0] > 0.5)


def _generalized_effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """``(n,)`` effort limits per generalized velocity [N·m] (inf where unlimited or unactuated)."""
    limits = np.full(plant.num_velocities(), math.inf)
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        limit = actuator.effort_limit()
        if limit > 0.0 and math.isfinite(limit):
            limits[actuator.joint().velocity_start()] = limit
    return limits
