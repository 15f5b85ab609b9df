"""Training pairs for learned feedback linearization: ``Y = M̂(q)(u - q̈) + ε`` from the command that actually acted.

Paper, eq. (10): under ``τ = M̂u + n̂ + ε`` a plant ``M q̈ + n = τ`` satisfies
``M̂(q)(u - q̈) + ε = ΔM(q) q̈ + Δn(q, q̇)``: the left side is computable a posteriori from the measured
acceleration and the command, the right side is the torque the nominal model misses. The identity holds only if
``u`` and ``ε`` are the ones that produced the torque acting over the step whose acceleration ``q̈`` is measured.

:class:`TorqueResidualTarget` guarantees that pairing. At every tick ``t_k`` its periodic update stores the record
``(k, q̂_k, q̂̇_k, u_k, ε_k, saturated_k)`` read from the controller's inputs and outputs (the values the plant's
update at ``t_k`` uses too) and keeps the last ``lag + 1`` records. Its outputs are direct-feedthrough functions of
the estimator's a-posteriori ``sample`` of step ``k - lag`` and of the stored record *whose step index is*
``k - lag`` (``k = floor(t / Tc)``), so the pair is the same whether a learner reads it before or after this
system's own update at ``t_k``, and a learner updating at ``t_k`` adds the pair of step ``k - lag``.

The update is an *unrestricted* update, like the encoder's and the estimator's: Drake applies all unrestricted
updates of a tick together, from the same context, before the discrete updates (a discrete MultibodyPlant with
sampled output ports steps there too). Updating in the same phase as the plant and the sensing chain reads the
cached control outputs instead of re-evaluating the chain after that phase.

The GP input ``X = (q, q̇, a)`` uses

* ``state_source="applied"``: the state estimate the controller used at that step (with an ideal encoder the
  plant's own state of the step), or ``"sample"``: the estimator's a-posteriori (possibly smoothed) ``(q, q̇)``;
* ``acceleration_input="measured"``: the finite-difference ``q̈`` (the paper), or ``"commanded"``: the ``u`` of the
  step, which carries no finite-difference noise (the query is ``(q_k, q̇_k, u_k)`` either way). With "measured"
  the data lie at ``q̈`` and the queries at ``u``, which differ by ``q̈ - u = -M⁻¹(ΔM u + Δn)`` until ε is learned:
  the GP's lengthscale in that block must span this gap (see ``fl_drake.diagrams.tracking.LearnerOptions``).

``M̂`` is evaluated at the ``q`` of ``X``. Steps whose actuation was clipped are flagged invalid (``skip_saturated``):
for them the applied torque is not ``M̂u + n̂ + ε`` and the identity fails.

The same idea serves other residuals: only the target formula changes (see the architecture notes for the
collocated PFL variant ``Y_a = M̄(u - q̈_a) + ε_a``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

from fl_drake._validation import _check_choice, _check_plant

__all__ = ["ACCELERATION_INPUTS", "STATE_SOURCES", "ResidualTargetConfig", "TorqueResidualTarget"]

STATE_SOURCES = ("applied", "sample")
ACCELERATION_INPUTS = ("measured", "commanded")
_STEP_TOLERANCE = 1e-6  # fraction of a period: t within this of a sample instant counts as that instant
_EMPTY = -1.0e12  # step index of an empty record slot (matches no step)


@dataclass(frozen=True)
class ResidualTargetConfig:
    """Settings of :class:`TorqueResidualTarget`.

    Parameters
    ----------
    period_s : float
        Control period Tc [s], > 0 (equal to the estimator's); records are stored at every ``t_k = k Tc`` (first at
        t = 0).
    lag : int
        Steps between the current step and the estimator's sample (``FiniteDifferenceEstimator.lag``), >= 1.
    state_source : {"applied", "sample"}
        Where ``(q, q̇)`` of ``X`` (and the ``q`` of ``M̂``) come from (see the module docstring).
    acceleration_input : {"measured", "commanded"}
        Third block of ``X``: the measured ``q̈`` or the commanded ``u``.
    skip_saturated : bool
        Flag samples of steps with clipped actuation invalid.
    """

    period_s: float = 1e-3
    lag: int = 1
    state_source: str = "applied"
    acceleration_input: str = "measured"
    skip_saturated: bool = True

    def __post_init__(self) -> None:
        p = self.period_s
        if isinstance(p, bool) or not isinstance(p, int | float) or not math.isfinite(p) or p <= 0.0:
            raise ValueError(f"ResidualTargetConfig.period_s: expected a finite value > 0 [s], received {p!r}")
        if isinstance(self.lag, bool) or not isinstance(self.lag, int | np.integer) or self.lag < 1:
            raise ValueError(f"ResidualTargetConfig.lag: expected an int >= 1, received {self.lag!r}")
        _check_choice("ResidualTargetConfig", "state_source", self.state_source, STATE_SOURCES)
        _check_choice("ResidualTargetConfig", "acceleration_input", self.acceleration_input, ACCELERATION_INPUTS)
        if not isinstance(self.skip_saturated, bool):
            raise ValueError(f"ResidualTargetConfig.skip_saturated: expected a bool, received {self.skip_saturated!r}")


class TorqueResidualTarget(LeafSystem):
    """GP training pair ``X = (q, q̇, q̈ or u)``, ``Y = M̂(q)(u - q̈) + ε`` of step ``k - lag``, and its validity.

    Ports
    -----
    input ``sample`` : (3n,)
        The estimator's a-posteriori ``(q, q̇, q̈)`` of step ``k - lag`` [rad, rad/s, rad/s²].
    input ``sample_valid`` : (1,)
        > 0.5 when ``sample`` is valid.
    input ``applied_state`` : (2n,)
        The state estimate the controller uses at this step.
    input ``applied_acceleration`` : (n,)
        The controller's ``u`` at this step [rad/s²].
    input ``applied_correction`` : (n,)
        The ``ε`` the controller adds at this step [N·m] (the learner's held prediction).
    input ``applied_saturated`` : (1,)
        The controller's saturation flag at this step.
    output ``training_input`` : (3n,)
        ``X`` (see :class:`ResidualTargetConfig` for the blocks).
    output ``training_target`` : (n,)
        ``Y`` [N·m].
    output ``training_valid`` : (1,)
        1.0 if the sample and its record are valid (and, with ``skip_saturated``, the step was not clipped).
    output ``query`` : (3n,)
        ``(q̂_k, q̂̇_k, u_k)`` of the current step: where the learner predicts the next correction.

    The training outputs depend on time, ``sample``, ``sample_valid`` and the state only -- not on the ``applied_*``
    inputs, which are read by the update (and by ``query``) alone; ``query`` does not depend on
    ``applied_correction``. Discrete state: ``lag + 1`` records, newest first, each ``(step, q̂, q̂̇, u, ε,
    saturated)`` (``4n + 2`` values; step = -1e12 while empty), then the held pair ``(step, X, Y, valid)``.
    The update at ``t_k`` stores record ``k`` and the pair of step ``k - lag``; afterwards (same tick) the outputs
    are read from the state, so a learner updating after it does not re-evaluate the sensing chain.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context, optional
        Context holding the nominal parameters (cloned, never mutated); default: the plant's default context.
    config : ResidualTargetConfig, optional
        Period, lag and input choices; ``ResidualTargetConfig()`` by default.

    Notes
    -----
    Performance cache: the cloned nominal context is scratch space (positions set per evaluation); it carries no
    information between evaluations.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        plant_context: Context | None = None,
        config: ResidualTargetConfig | None = None,
    ) -> None:
        super().__init__()
        n = _check_plant(plant)
        config = ResidualTargetConfig() if config is None else config
        if not isinstance(config, ResidualTargetConfig):
            raise ValueError(f"config: expected a ResidualTargetConfig, received {type(config).__name__}")
        self._config, self._n, self._plant = config, n, plant
        if plant_context is None:
            self._plant_context = plant.CreateDefaultContext()
        else:
            plant.ValidateContext(plant_context)
            self._plant_context = plant_context.Clone()
        self._record_size = 4 * n + 2
        self._lag = int(config.lag)
        self._depth = self._lag + 1
        self._pair_offset = self._depth * self._record_size
        initial = np.zeros(self._pair_offset + 4 * n + 2)
        initial[: self._pair_offset: self._record_size] = _EMPTY
        initial[self._pair_offset] = _EMPTY
        self._state_index = self.DeclareDiscreteState(initial)

        self._sample = self.DeclareVectorInputPort("sample", 3 * n)
        self._sample_valid = self.DeclareVectorInputPort("sample_valid", 1)
        self._applied_state = self.DeclareVectorInputPort("applied_state", 2 * n)
        self._applied_acceleration = self.DeclareVectorInputPort("applied_acceleration", n)
        self._applied_correction = self.DeclareVectorInputPort("applied_correction", n)
        self._applied_saturated = self.DeclareVectorInputPort("applied_saturated", 1)
        self._pair_cache = self.DeclareCacheEntry(
            "training pair (X, Y, valid)",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(4 * n + 1)).Clone, calc=self._calc_pair),
            {self.time_ticket(), self._sample.ticket(), self._sample_valid.ticket(), self.xd_ticket()},
        )
        tickets = {self._pair_cache.ticket()}
        self._training_input = self.DeclareVectorOutputPort(
            "training_input", 3 * n, self._calc_training_input, prerequisites_of_calc=tickets)
        self._training_target = self.DeclareVectorOutputPort(
            "training_target", n, self._calc_training_target, prerequisites_of_calc=tickets)
        self._training_valid = self.DeclareVectorOutputPort(
            "training_valid", 1, self._calc_training_valid, prerequisites_of_calc=tickets)
        self._query = self.DeclareVectorOutputPort(
            "query", 3 * n, self._calc_query, prerequisites_of_calc={
                self.time_ticket(), self.xd_ticket(), self._applied_state.ticket(),
                self._applied_acceleration.ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._store_record)

    # ------------------------------------------------------------------ properties and ports
    @property
    def config(self) -> ResidualTargetConfig:
        """The target configuration."""
        return self._config

    def get_sample_input_port(self):
        """Input port ``sample`` (3n)."""
        return self._sample

    def get_sample_valid_input_port(self):
        """Input port ``sample_valid`` (1)."""
        return self._sample_valid

    def get_applied_state_input_port(self):
        """Input port ``applied_state`` (2n)."""
        return self._applied_state

    def get_applied_acceleration_input_port(self):
        """Input port ``applied_acceleration`` (n)."""
        return self._applied_acceleration

    def get_applied_correction_input_port(self):
        """Input port ``applied_correction`` (n)."""
        return self._applied_correction

    def get_applied_saturated_input_port(self):
        """Input port ``applied_saturated`` (1)."""
        return self._applied_saturated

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

    # ------------------------------------------------------------------ computation
    def _step(self, context: Context) -> int:
        return math.floor(context.get_time() / self._config.period_s + _STEP_TOLERANCE)

    def _store_record(self, context: Context, state: State) -> None:
        x = context.get_discrete_state(self._state_index).get_value()
        size, n, offset = self._record_size, self._n, self._pair_offset
        k = self._step(context)
        if x[0] == k:  # already stored at this step (time did not advance)
            return
        new = state.get_mutable_discrete_state(self._state_index).get_mutable_value()  # starts as a copy of x
        self._compute_pair(context, x, k, new[offset + 1:])  # reads the records of x before they move
        new[offset] = k - self._lag
        new[size:offset] = x[: offset - size]  # shift older records back by one slot
        new[0] = k
        new[1:2 * n + 1] = self._applied_state.Eval(context)
        new[2 * n + 1:3 * n + 1] = self._applied_acceleration.Eval(context)
        new[3 * n + 1:4 * n + 1] = self._applied_correction.Eval(context)
        new[4 * n + 1] = self._applied_saturated.Eval(context)[0]

    def _compute_pair(self, context: Context, x: np.ndarray, k: int, out: np.ndarray) -> None:
        """Write (X, Y, valid) of step ``k - lag`` into ``out`` (4n + 1) from the records in ``x`` and the sample."""
        n, cfg, size = self._n, self._config, self._record_size
        wanted = k - self._lag
        slot = int(x[0]) - wanted  # records are stored once per step, newest first
        if (not 0 <= slot < self._depth or x[slot * size] != wanted or self._sample_valid.Eval(context)[0] <= 0.5
                or (cfg.skip_saturated and x[(slot + 1) * size - 1] > 0.5)):
            out[:] = 0.0
            return
        record = x[slot * size + 1:(slot + 1) * size]  # the record of step k - lag
        sample = self._sample.Eval(context)
        state = record[:2 * n] if cfg.state_source == "applied" else sample[:2 * n]
        qddot = sample[2 * n:]
        u, eps = record[2 * n:3 * n], record[3 * n:4 * n]
        self._plant.SetPositions(self._plant_context, state[:n])
        inertia = self._plant.CalcMassMatrix(self._plant_context)
        out[:2 * n] = state
        out[2 * n:3 * n] = qddot if cfg.acceleration_input == "measured" else u
        target = out[3 * n:4 * n]
        np.subtract(u, qddot, out=target)
        np.dot(inertia, target.copy(), out=target)
        target += eps
        out[4 * n] = 1.0

    def _calc_pair(self, context: Context, value: AbstractValue) -> None:
        out = value.get_mutable_value()
        x = context.get_discrete_state(self._state_index).get_value()
        k = self._step(context)
        offset = self._pair_offset
        if x[offset] == k - self._lag:  # held: this tick's update already formed the pair
            out[:] = x[offset + 1:]
        else:
            self._compute_pair(context, x, k, out)

    def _calc_query(self, context: Context, output: BasicVector) -> None:
        n = self._n
        x = context.get_discrete_state(self._state_index).get_value()
        if x[0] == self._step(context):  # held: record k already stored
            output.SetFromVector(x[1:3 * n + 1])
        else:
            output.SetFromVector(np.concatenate((self._applied_state.Eval(context),
                                                 self._applied_acceleration.Eval(context))))

    def _calc_training_input(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pair_cache.Eval(context)[: 3 * self._n])

    def _calc_training_target(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pair_cache.Eval(context)[3 * self._n: 4 * self._n])

    def _calc_training_valid(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pair_cache.Eval(context)[4 * self._n:])
