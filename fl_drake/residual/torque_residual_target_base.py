"""The machinery every torque-residual target shares: step records, window averages, the pair and query ports.

:class:`TorqueResidualTargetBase` forms the training pairs ``X``, ``Y = M̂(q)(ū − q̈) + ε̄`` that
:mod:`fl_drake.residual.residual_targets` derives (paper eq. (10), averaged over the estimator's window);
:class:`ResidualTargetConfig` holds their settings. Its subclasses say where the a-posteriori sample comes from and
when the update runs: :class:`~fl_drake.residual.TorqueResidualTarget` (input ports, unrestricted phase),
:class:`~fl_drake.residual.TorqueResidualSampler` (FIR weights on recorded positions, discrete phase).

**Record scheme** (:class:`~fl_drake.residual.step_records.StepRecords`, a ring): the periodic update at every tick
``t_k = k Tc`` stores the record of step k -- the controller's state estimate ``(q̂, q̂̇)``, its ``u``, the ``ε`` it
adds, and whether the requested torque exceeded the effort limits -- and forms the pair of the sample's step (records
looked up by their step index: a missing record -- the first ticks, a time jump -- is simply not found). It holds
``[X, Y, valid]`` in one discrete group (the state output port ``training_pair``, no Python on the read path, and its
pieces ``training_input``, ``training_target``, ``training_valid``) and the query ``(q̂_k, q̂̇_k, u_k)`` in another
(``query``).

*Cost per tick* (one O(1) record write, one product): the window averages ``(ū, ε̄)``, the window's saturation
count and -- for :class:`~fl_drake.residual.TorqueResidualSampler`, whose records also hold the measured positions --
the FIR sample ``(q, q̇, q̈)`` come from one ``(r, depth) @ (depth, record)`` product of a per-phase weight table with
the ring (:meth:`StepRecords.phase_table`); then ``M̂(q)`` and :func:`~fl_drake.residual.formulas.torque_residual`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.config.sensing import acceleration_average_weights
from fl_drake.residual._residual_records import generalized_effort_limits, window_records
from fl_drake.residual.formulas import torque_residual
from fl_drake.residual.step_records import StepRecords

__all__ = ["ResidualTargetConfig", "TorqueResidualTargetBase"]


@dataclass(frozen=True)
class ResidualTargetConfig:
    """Settings of the torque-residual targets (:class:`~fl_drake.residual.TorqueResidualTarget`,
    :class:`~fl_drake.residual.TorqueResidualSampler`; the same fields as the Pendubot's actuated-residual target).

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
        estimator's q̈ (see :mod:`fl_drake.residual.residual_targets`); None = the sample's step alone, ``(1.0,)``.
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
            Pair with the window average of u and ε (:mod:`fl_drake.residual.residual_targets`); False: the sample's
            step alone.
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

    Subclasses add where the a-posteriori sample comes from (:class:`~fl_drake.residual.TorqueResidualTarget`: input
    ports; :class:`~fl_drake.residual.TorqueResidualSampler`: FIR weights on measured positions kept in the records)
    and declare the periodic update that calls :meth:`record_and_pair`. The records are a
    :class:`~fl_drake.residual.step_records.StepRecords` ring of fields (``position`` n, with ``sample_weights``),
    ``state`` 2n, ``u`` n, ``eps`` n, ``saturated`` 1, deep enough for the window ``j − m … j + m`` of the sample's
    step j (and the FIR stencil); one more discrete group holds the pair ``[X, Y, valid]`` and one the query.

    Ports (declared here)
    ---------------------
    input ``applied_state`` (2n), ``applied_acceleration`` (n), ``applied_correction`` (n), ``requested_force`` (n)
        What the controller used, commanded, added and requested (before clipping) at this step; or, with
        ``packed_applied``, the one input ``applied`` (5n) of the four stacked.
    output ``training_pair`` (4n + 1)
        The held ``[X (3n), Y (n), valid (1)]`` (a state output port).
    output ``training_input`` (3n), ``training_target`` (n), ``training_valid`` (1)
        Its pieces (evaluated in Python: for loggers and tests).
    output ``query`` (3n)
        The held query ``(q̂_k, q̂̇_k, u_k)`` of the stored step (a state output port; with ``hold_query``).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context or None
        Context holding the nominal parameters (cloned, never mutated); None = the plant's default context.
    config : ResidualTargetConfig
        Period, lag, pairing and input choices.
    sample_weights : numpy.ndarray, optional
        ``(3, H)`` FIR weights (newest first) of the sample ``(q, q̇, q̈)`` on the positions of the last H records
        (:func:`fl_drake.config.sensing.fir_weights`); the records then hold a ``position`` field that the subclass
        fills.
    packed_applied : bool
        One input port ``applied`` (5n) = ``[applied_state, applied_acceleration, applied_correction,
        requested_force]`` (e.g. a ``Multiplexer`` of the four signals) instead of the four ports: one port
        evaluation per tick.
    sample_age : int
        Steps between the stored step k and the sample's step at a tick: ``lag`` (the sample of step ``k − lag``;
        :class:`~fl_drake.residual.TorqueResidualTarget`) or ``lag − 1``
        (:class:`~fl_drake.residual.TorqueResidualSampler`, whose record of step k holds the position measured at the
        end of that step).
    hold_query : bool
        Declare and hold the ``query`` port.

    Notes
    -----
    Performance cache: the cloned nominal context is scratch space (positions set per pair), and so are the work
    buffers (overwritten before every read).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None, config: ResidualTargetConfig,
                 sample_weights: np.ndarray | None = None, packed_applied: bool = False,
                 sample_age: int | None = None, hold_query: bool = True) -> None:
        super().__init__()
        n = v.check_plant(plant)
        o = type(self).__name__
        self._config, self._n, self._plant = config, n, plant
        if plant_context is None:
            self._plant_context = plant.CreateDefaultContext()
        else:
            plant.ValidateContext(plant_context)
            self._plant_context = plant_context.Clone()
        self._age = config.lag if sample_age is None else v.integer(o, "sample_age", sample_age, config.lag - 1,
                                                                    config.lag)
        self._records, self._table = window_records(n, self._age, config.acceleration_weights, sample_weights)
        records = self._records  # self._table: (depth, r, depth), see window_records
        self._combined = np.zeros((self._table.shape[1], records.record_size))
        r = 3 if sample_weights is not None else 0
        self._average_row, self._mask_row = r, r + 1
        self._state_cols, self._u_cols = records.columns("state"), records.columns("u")
        self._eps_cols, self._sat_col = records.columns("eps"), records.columns("saturated").start
        self._query_cols = slice(self._state_cols.start, self._u_cols.stop)  # state then u: one copy
        self._position_cols = records.columns("position") if sample_weights is not None else None
        self._limits = generalized_effort_limits(plant)
        self._limited = bool(np.isfinite(self._limits).any())
        self._from_applied = config.state_source == StateSource.APPLIED
        self._measured = config.acceleration_input == AccelerationInput.MEASURED
        self._skip = config.skip_saturated
        self._period, self._depth, self._record_size = config.period_s, records.depth, records.record_size
        self._records_index = self.DeclareDiscreteState(records.initial())
        self._pair_index = self.DeclareDiscreteState(np.zeros(4 * n + 1))
        self._packed = v.boolean(o, "packed_applied", packed_applied)
        self._applied = self._applied_state = self._applied_acceleration = None
        self._applied_correction = self._requested_force = None
        if self._packed:
            self._applied = self.DeclareVectorInputPort("applied", 5 * n)
        else:
            self._applied_state = self.DeclareVectorInputPort("applied_state", 2 * n)
            self._applied_acceleration = self.DeclareVectorInputPort("applied_acceleration", n)
            self._applied_correction = self.DeclareVectorInputPort("applied_correction", n)
            self._requested_force = self.DeclareVectorInputPort("requested_force", n)
        self._training_pair = self.DeclareStateOutputPort("training_pair", self._pair_index)
        ticket = {self.discrete_state_ticket(self._pair_index)}
        pieces = {"training_input": slice(0, 3 * n), "training_target": slice(3 * n, 4 * n),
                  "training_valid": slice(4 * n, 4 * n + 1)}
        ports = {name: self.DeclareVectorOutputPort(
            name, piece.stop - piece.start, lambda context, output, piece=piece: output.SetFromVector(
                context.get_discrete_state(self._pair_index).get_value()[piece]), prerequisites_of_calc=ticket)
            for name, piece in pieces.items()}
        self._training_input, self._training_target = ports["training_input"], ports["training_target"]
        self._training_valid = ports["training_valid"]
        self._query_index = self._query = None
        if v.boolean(o, "hold_query", hold_query):
            self._query_index = self.DeclareDiscreteState(np.zeros(3 * n))
            self._query = self.DeclareStateOutputPort("query", self._query_index)

    @property
    def config(self) -> ResidualTargetConfig:
        """The target configuration."""
        return self._config

    @property
    def records(self) -> StepRecords:
        """The record layout (the records' discrete-state group)."""
        return self._records

    def _port(self, port, name: str):
        if port is None:
            raise RuntimeError(f"{name} is not declared by this {type(self).__name__} (packed_applied="
                               f"{self._packed}, hold_query={self._query is not None})")
        return port

    def get_applied_state_input_port(self):
        """Input port ``applied_state`` (2n) (not with ``packed_applied``)."""
        return self._port(self._applied_state, "applied_state")

    def get_applied_acceleration_input_port(self):
        """Input port ``applied_acceleration`` (n) (not with ``packed_applied``)."""
        return self._port(self._applied_acceleration, "applied_acceleration")

    def get_applied_correction_input_port(self):
        """Input port ``applied_correction`` (n) (not with ``packed_applied``)."""
        return self._port(self._applied_correction, "applied_correction")

    def get_requested_force_input_port(self):
        """Input port ``requested_force`` (n) (not with ``packed_applied``)."""
        return self._port(self._requested_force, "requested_force")

    def get_applied_input_port(self):
        """Input port ``applied`` (5n): the four inputs stacked (``packed_applied`` only)."""
        return self._port(self._applied, "applied")

    def get_training_pair_output_port(self):
        """Output port ``training_pair`` (4n + 1): ``[X, Y, valid]``, held state."""
        return self._training_pair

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
        """Output port ``query`` (3n): ``(q̂_k, q̂̇_k, u_k)`` (with ``hold_query``)."""
        return self._port(self._query, "query")

    def record_and_pair(self, context: Context, discrete: object, k: int,
                        sample: Callable[[], np.ndarray] | None, sample_valid: bool,
                        position: np.ndarray | None = None) -> int:
        """Store the record of step ``k`` and hold the pair of the sample's step (and the query): the update's body.

        Parameters
        ----------
        context : Context
            This system's context at ``t_k`` (the inputs of step k).
        discrete : DiscreteValues
            The update's mutable discrete state: Drake initialises an update's state with the current one, so only
            the header and one record row are written.
        k : int
            Step index.
        sample : callable or None
            Returns the ``(3n,)`` a-posteriori sample ``(q, q̇, q̈)`` of the sample's step (called only if needed);
            None with ``sample_weights``: the FIR of the recorded positions.
        sample_valid : bool
            Whether that sample is valid (with ``sample_weights``: the records' count decides).
        position : numpy.ndarray, optional
            ``(n,)`` position stored in the record (with ``sample_weights``).

        Returns
        -------
        int
            The number of consecutive records held (0 if step k was already stored: nothing changed).
        """
        records = discrete.get_mutable_value(self._records_index)  # Drake's copy of the current records
        if records[1] > 0.5 and records[0] == k:  # already stored at this step (time did not advance)
            return 0
        n, depth = self._n, self._depth
        # StepRecords.advance, inlined: the hot path of every tick
        count = min(int(records[1] + 0.5) + 1, depth) if records[1] > 0.5 and records[0] == k - 1 else 1
        records[0], records[1] = k, count
        offset = 2 + (k % depth) * self._record_size
        row = records[offset: offset + self._record_size]
        if self._packed:  # [state 2n, u n, eps n, requested n]: the record's state, u, eps are contiguous
            applied = self._applied.Eval(context)
            row[self._state_cols.start: self._eps_cols.stop] = applied[:4 * n]
            requested = applied[4 * n:]
        else:
            row[self._state_cols] = self._applied_state.Eval(context)
            row[self._u_cols] = self._applied_acceleration.Eval(context)
            row[self._eps_cols] = self._applied_correction.Eval(context)
            requested = self._requested_force.Eval(context) if self._limited else None
        if position is not None:
            row[self._position_cols] = position
        if self._limited:
            row[self._sat_col] = (np.abs(requested) > self._limits).any()
        if self._query_index is not None:
            discrete.get_mutable_value(self._query_index)[:] = row[self._query_cols]
        pair = discrete.get_mutable_value(self._pair_index)
        if count < depth or not sample_valid or not self._pair(records, k, sample, pair):
            pair[:] = 0.0
        return count

    def _pair(self, records: np.ndarray, k: int, sample: Callable[[], np.ndarray] | None, pair: np.ndarray) -> bool:
        n, combined, depth = self._n, self._combined, self._depth
        np.dot(self._table[k % depth], records[2:].reshape(depth, self._record_size), out=combined)
        if self._skip and combined[self._mask_row, self._sat_col] > 0.5:
            return False
        values = combined[:3, self._position_cols] if sample is None else sample().reshape(3, n)  # q, q̇, q̈
        qddot = values[2]
        offset = 2 + ((k - self._age) % depth) * self._record_size  # the record of the sample's own step
        own = records[offset: offset + self._record_size]
        if self._from_applied and not self._measured:  # the default: (q̂, q̂̇, u) of the step, one copy
            pair[:3 * n] = own[self._query_cols]
        else:
            if self._from_applied:
                pair[:2 * n] = own[self._state_cols]
            else:
                pair[:n], pair[n:2 * n] = values[0], values[1]
            pair[2 * n:3 * n] = qddot if self._measured else own[self._u_cols]
        self._plant.SetPositions(self._plant_context, pair[:n])
        average = combined[self._average_row]
        torque_residual(self._plant.CalcMassMatrix(self._plant_context), average[self._u_cols], qddot,
                        average[self._eps_cols], out=pair[3 * n:4 * n])
        pair[4 * n] = 1.0
        return True
