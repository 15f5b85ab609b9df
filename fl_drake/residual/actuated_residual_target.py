"""Training pairs for the actuated-row residual ε_a of a collocated PFL, from the torque that actually acted.

The true plant obeys the reduced actuated dynamics M̄(q) q̈_a + n̄(q, q̇) + Δ = τ_a exactly (the passive row
eliminated with the true passive dynamics), where M̄, n̄ are the *nominal* collocated terms and Δ the torque the
nominal model misses. With the measured q̈_a of one step and the joint torque τ_a applied over that same step
(:func:`fl_drake.residual.formulas.actuated_residual`) ::

    Y_a = τ_a − M̄(q) q̈_a − n̄(q, q̇)  ( = M̄(u − q̈_a) + ε_a  when τ_a = M̄u + n̄ + ε_a was not clipped ),

so the pair stays exact when the PFL saturates. Which joints are actuated (a) and passive is read from the nominal
plant's actuation matrix (:func:`~fl_drake.residual.reduced_model.actuated_and_passive_indices`): the Pendubot's
shoulder, or the acrobot's elbow (``add_pendubot(..., actuated_joint=1)``: q̈_a = q̈_2, τ_a = τ_2).
X = (q, q̇, q̈_a) (``"measured"``, the paper) or (q, q̇, u) (``"commanded"``: no finite-difference noise in X; clipped
steps are then dropped with ``skip_saturated``, since the realised q̈_a is not the u of the pair).

Record scheme (:class:`~fl_drake.residual.step_records.StepRecords`, the scheme of the iiwa's
:class:`~fl_drake.residual.TorqueResidualTarget`): a periodic **unrestricted** update at every tick ``t_k = k Tc``
stores the record of step k -- the controller's state estimate, the actuation it applied, its acceleration command
and its saturation flag, read from the same context as the discrete plant's own update at ``t_k`` -- and keeps the
last ``lag + 2`` records (``lag + 1`` with ``discrete_plant``), indexed by step. The outputs pair the estimator's
a-posteriori ``sample`` of step ``k − lag`` with the record *whose step index is* ``k − lag`` (``k = floor(t / Tc)``;
and, unless ``discrete_plant``, the record before it, whose actuation acted over the first half of the sample's
stencil): it is held both before and after this system's update at ``t_k``, so a learner updating at ``t_k`` (in the
discrete phase, after the unrestricted one) adds the pair of step ``k − lag`` either way, and a missing record (the
first ticks) is simply not found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem, State, ValueProducer

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.residual._lag_search import LagSearch
from fl_drake.residual._pairing import check_pairing_fields, check_search_fields, pairing_for_estimator
from fl_drake.residual.formulas import actuated_residual
from fl_drake.residual.reduced_model import ReducedActuatedModel
from fl_drake.residual.residual_targets import RESTART, RESTART_AND_ADD
from fl_drake.residual.step_records import StepRecords, step_index

__all__ = ["ActuatedResidualTarget", "ActuatedPairingConfig"]


@dataclass(frozen=True)
class ActuatedPairingConfig:
    """Settings of :class:`ActuatedResidualTarget`.

    Parameters
    ----------
    period_s : float
        Control period Tc [s], > 0 (the estimator's and the controller's).
    lag : int
        Steps between the current step and the estimator's sample (``FiniteDifferenceEstimator.lag``), >= 1.
    acceleration_input : AccelerationInput
        Last block of X: the measured q̈_a (``"measured"``) or the command u of the step (``"commanded"``).
    state_source : StateSource
        (q, q̇) of X and of M̄, n̄: the estimate the controller applied at the sample's step (``"applied"``; with an
        ideal encoder the discrete plant's own state of that step) or the estimator's a-posteriori ``"sample"``.
    skip_saturated : bool
        Flag the pairs of clipped steps invalid (needed with ``"commanded"``; Y_a itself stays exact).
    discrete_plant : bool
        How the sample's q̈ relates to the torques. True: the robot is a discrete plant stepping at Tc
        (semi-implicit Euler, fl_drake's own default simulation), whose central q̈ of step s is exactly the
        acceleration produced by τ_s: the pair uses τ_s. False (default: a physical robot, or any continuous
        simulation behind a zero-order hold, e.g. DFKI's RK4 loop): the central q̈ of step s averages the
        acceleration over [t_{s−1}, t_{s+1}], half under τ_{s−1} and half under τ_s: the pair uses their mean.
        Measured in DFKI's 2-ms RK4 loop (C.0, 30 %, seeds 0–9): the mean made the swing-up succeed at median
        trial 2 (v2 ≥ 0.665 on 9 seeds) against 3 (v2 min 0.44) with τ_s alone.
    max_extra_lag, lag_memory_s, lag_margin
        The online search of an unannounced delay, as for
        :class:`~fl_drake.residual.torque_pairing.TorquePairingConfig` (on the actuated joints' q̈_a and τ_a).
    """

    period_s: float = 1e-3
    lag: int = 1
    acceleration_input: AccelerationInput = AccelerationInput.MEASURED
    state_source: StateSource = StateSource.APPLIED
    skip_saturated: bool = False
    discrete_plant: bool = False
    max_extra_lag: int = 0
    lag_memory_s: float = 0.1
    lag_margin: float = 0.3

    def __post_init__(self) -> None:
        o = check_pairing_fields(self)
        object.__setattr__(self, "discrete_plant", v.boolean(o, "discrete_plant", self.discrete_plant))
        check_search_fields(self, o)

    @classmethod
    def for_estimator(cls, estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig,
                      delay_steps: int = 0, discrete_plant: bool = False) -> ActuatedPairingConfig:
        """The target that pairs the samples of ``estimator`` (as
        :meth:`~fl_drake.residual.torque_pairing.TorquePairingConfig.for_estimator` for the fully actuated one).

        Parameters
        ----------
        estimator, period_s, learning, delay_steps
            As for :meth:`~fl_drake.residual.torque_pairing.TorquePairingConfig.for_estimator`.
        discrete_plant : bool
            See the class's field.
        """
        return pairing_for_estimator(cls, estimator, period_s, learning, delay_steps=delay_steps,
                                     extra=lambda: {"discrete_plant": discrete_plant})


class ActuatedResidualTarget(LeafSystem):
    """GP pair X = (q, q̇, q̈_a or u), Y_a = τ_a − M̄ q̈_a − n̄ of step k − lag, and its validity.

    Parameters
    ----------
    plant : MultibodyPlant
        The finalized nominal plant (nq == nv = n, m actuators, n − m > 0 passive joints).
    context : Context, optional
        Context with the nominal parameters (cloned).
    config : ActuatedPairingConfig, optional
        Defaults to ``ActuatedPairingConfig()``.

    Notes
    -----
    Ports (n velocities, m actuators):

    * input ``sample`` (3n,): (q, q̇, q̈) of step k − lag from the estimator [rad, rad/s, rad/s²];
    * input ``sample_valid`` (1,): > 0.5 when ``sample`` is valid;
    * input ``applied_state`` (2n,): the state estimate the controller uses at the current step;
    * input ``applied_actuation`` (m,): the saturated actuator command acting over the current step [N·m];
    * input ``acceleration_command`` (m,): the PFL's u at the current step [rad/s²];
    * input ``applied_saturated`` (1,): the PFL's saturation flag at the current step;
    * output ``training_pair`` (2n + 2m + 1,): ``[X (2n + m), Y_a (m) [N·m], valid (1)]`` (``valid`` is
      ``RESTART`` / ``RESTART_AND_ADD`` at the tick the delay search changes the lag, as for
      :class:`~fl_drake.residual.TorqueResidualTarget`);
    * output ``estimated_delay`` (1,): the extra lag in use × Tc [s].

    The outputs depend on time, ``sample``, ``sample_valid`` and the records only (never on the ``applied_*``
    inputs, which only the update reads). Discrete state: :attr:`records`, ``lag + 2`` (``discrete_plant``:
    ``lag + 1``) records of the fields
    ``state`` (2n), ``actuation`` (m), ``command`` (m), ``saturated`` (1). The cloned nominal context is a
    performance cache without memory.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        context: Context | None = None,
        config: ActuatedPairingConfig | None = None,
    ) -> None:
        super().__init__()
        config = ActuatedPairingConfig() if config is None else config
        v.instance("ActuatedResidualTarget", "config", config, ActuatedPairingConfig)
        self._config = config
        self._model = ReducedActuatedModel(plant, context)
        n, m = self._model.num_velocities, self._model.num_actuators
        self._n, self._m = n, m
        self._span = 1 if config.discrete_plant else 2  # the steps whose actuation the sample's q̈ averages
        search_depth = config.max_extra_lag + 1 if config.max_extra_lag else 0
        self._records = StepRecords({"state": 2 * n, "actuation": m, "command": m, "saturated": 1},
                                    config.lag + self._span + search_depth)
        self._state_index = self.DeclareDiscreteState(self._records.initial())
        self._search = None
        if config.max_extra_lag:  # [step of the last switch (−1: none), the search]
            self._search = LagSearch(m, config.max_extra_lag, config.period_s, config.lag_memory_s, config.lag_margin)
            self._search_index = self.DeclareDiscreteState(np.concatenate([[-1.0], self._search.initial()]))
            self._steps_back = config.lag + np.arange(config.max_extra_lag + 1 + self._span)
            self._actuation_cols = self._records.columns("actuation")
        self._sample_port = self.DeclareVectorInputPort("sample", 3 * n)
        self._valid_port = self.DeclareVectorInputPort("sample_valid", 1)
        self._applied_state_port = self.DeclareVectorInputPort("applied_state", 2 * n)
        self._actuation_port = self.DeclareVectorInputPort("applied_actuation", m)
        self._command_port = self.DeclareVectorInputPort("acceleration_command", m)
        self._saturated_port = self.DeclareVectorInputPort("applied_saturated", 1)
        self._pair_cache = self.DeclareCacheEntry(
            "training pair (X, Y_a, valid)",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(2 * n + 2 * m + 1)).Clone, calc=self._calc_pair),
            {self.time_ticket(), self._sample_port.ticket(), self._valid_port.ticket(), self.xd_ticket()},
        )
        self._estimated_delay = self.DeclareVectorOutputPort(
            "estimated_delay", 1, lambda context, output: output.SetAtIndex(
                0, self.extra_lag(context) * config.period_s), prerequisites_of_calc={self.xd_ticket()})
        self._pair_port = self.DeclareVectorOutputPort(
            "training_pair", 2 * n + 2 * m + 1, lambda context, output: output.SetFromVector(
                self._pair_cache.Eval(context)), prerequisites_of_calc={self._pair_cache.ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._store)

    @property
    def config(self) -> ActuatedPairingConfig:
        """The target's settings."""
        return self._config

    @property
    def records(self) -> StepRecords:
        """Layout of the discrete state (step-indexed records, newest first)."""
        return self._records

    def pair(self, sample: np.ndarray, state: np.ndarray, actuation: np.ndarray,
             command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pair (X, Y_a) of one step from its sample and what acted over it.

        Parameters
        ----------
        sample : numpy.ndarray
            (q, q̇, q̈) of the step, (3n,) [rad, rad/s, rad/s²].
        state : numpy.ndarray
            The state estimate the controller applied at that step, (2n,) (used with ``state_source="applied"``).
        actuation : numpy.ndarray
            The actuator command that acted over that step, (m,) [N·m].
        command : numpy.ndarray
            The acceleration command u of that step, (m,) [rad/s²].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            X (2n + m,) and Y_a (m,) [N·m].
        """
        n = self._n
        sample = np.asarray(sample, dtype=float)
        x = np.asarray(state, dtype=float) if self._config.state_source == StateSource.APPLIED else sample[: 2 * n]
        qdd_a = sample[2 * n:][self._model.actuated]
        m_bar, n_bar = self._model.terms(x)
        tau_a = self._model.actuated_rows_of_B @ np.asarray(actuation, dtype=float)
        target = actuated_residual(tau_a, m_bar, qdd_a, n_bar)
        last = qdd_a if self._config.acceleration_input == AccelerationInput.MEASURED else np.asarray(command, float)
        return np.concatenate([x, last]), target

    def extra_lag(self, context: Context) -> int:
        """The extra pairing lag in use in ``context`` [periods] (0 without a search).

        Parameters
        ----------
        context : Context
            This system's context.
        """
        if self._search is None:
            return 0
        return LagSearch.lag(context.get_discrete_state(self._search_index).get_value()[1:])

    def _pairing_lag(self, context: Context) -> int | None:
        """The extra lag to pair with, None while the search trusts no lag."""
        if self._search is None:
            return 0
        search = context.get_discrete_state(self._search_index).get_value()[1:]
        return LagSearch.lag(search) if LagSearch.trusted(search) else None

    def _calc_pair(self, context: Context, value: AbstractValue) -> None:
        out = value.get_mutable_value()
        out[:] = 0.0
        extra = self._pairing_lag(context)
        k = step_index(context.get_time(), self._config.period_s)
        if self._search is not None and context.get_discrete_state(self._search_index).get_value()[0] == k:
            out[-1] = RESTART  # the lag changed at this tick: the learner forgets the earlier pairs
        if extra is None:
            return
        state = context.get_discrete_state(self._state_index).get_value()
        step = k - self._config.lag - extra
        slot = self._records.slot(state, step)
        older = slot if self._config.discrete_plant else self._records.slot(state, step - 1)
        if slot is None or older is None or self._valid_port.Eval(context)[0] <= 0.5:
            return
        field = lambda name, at=slot: self._records.field(state, at, name)  # noqa: E731
        if self._config.skip_saturated and (field("saturated")[0] > 0.5 or field("saturated", older)[0] > 0.5):
            return
        n, m = self._n, self._m
        actuation = field("actuation") if older == slot else 0.5 * (field("actuation") + field("actuation", older))
        x, y = self.pair(self._sample_port.Eval(context), field("state"), actuation, field("command"))
        out[: 2 * n + m] = x
        out[2 * n + m: 2 * n + 2 * m] = y
        out[-1] = RESTART_AND_ADD if out[-1] == RESTART else 1.0

    def _store(self, context: Context, state: State) -> None:
        old = context.get_discrete_state(self._state_index).get_value()
        step = step_index(context.get_time(), self._config.period_s)
        if self._records.newest_step(old) == step:  # already stored at this step (time did not advance)
            return
        new = state.get_mutable_discrete_state(self._state_index).get_mutable_value()
        self._records.push(old, new, step, {
            "state": self._applied_state_port.Eval(context),
            "actuation": self._actuation_port.Eval(context),
            "command": self._command_port.Eval(context),
            "saturated": self._saturated_port.Eval(context),
        })
        if self._search is not None:
            self._search_step(context, state.get_mutable_discrete_state(self._search_index).get_mutable_value(),
                              new, step)

    def _search_step(self, context: Context, search: np.ndarray, records: np.ndarray, k: int) -> None:
        """Add this tick's sample to the delay search (``search`` = [switch step, search state], in place)."""
        span, d = self._span, self._config.max_extra_lag
        if self._records.count(records) < self._records.depth or self._valid_port.Eval(context)[0] <= 0.5:
            self._search.restart(search[1:])  # (the statistics start once every candidate's records are held)
            return
        # row i: the actuation of step k − lag − i (the sample's step for the extra lag i), one fancy index
        actuation = self._records.rows(records)[(k - self._steps_back) % self._records.depth, self._actuation_cols]
        torque = actuation[:d + 2] if span == 1 else 0.5 * (actuation[:d + 2] + actuation[1:])
        qdd_a = self._sample_port.Eval(context)[2 * self._n:][self._model.actuated]
        if self._search.update(search[1:], qdd_a, torque[:-1] - torque[1:]):
            search[0] = k

    def get_sample_input_port(self):
        """Input ``sample`` (3n,)."""
        return self._sample_port

    def get_sample_valid_input_port(self):
        """Input ``sample_valid`` (1,)."""
        return self._valid_port

    def get_applied_state_input_port(self):
        """Input ``applied_state`` (2n,)."""
        return self._applied_state_port

    def get_applied_actuation_input_port(self):
        """Input ``applied_actuation`` (m,)."""
        return self._actuation_port

    def get_acceleration_command_input_port(self):
        """Input ``acceleration_command`` (m,)."""
        return self._command_port

    def get_applied_saturated_input_port(self):
        """Input ``applied_saturated`` (1,)."""
        return self._saturated_port

    def get_training_pair_output_port(self):
        """Output ``training_pair`` (2n + 2m + 1,): ``[X (2n + m), Y_a (m), valid (1)]``, the learner's layout."""
        return self._pair_port

    def get_estimated_delay_output_port(self):
        """Output ``estimated_delay`` (1,) [s]: the extra lag in use × Tc (0 without a search)."""
        return self._estimated_delay
