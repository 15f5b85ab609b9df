"""Training pairs for the actuated-row residual ε_a of a collocated PFL, from the torque that actually acted.

The true plant obeys the reduced actuated dynamics M̄(q) q̈_a + n̄(q, q̇) + Δ = τ_a exactly (the passive row
eliminated with the true passive dynamics), where M̄, n̄ are the *nominal* collocated terms and Δ the torque the
nominal model misses. With the measured q̈_a of one step and the joint torque τ_a applied over that same step ::

    Y_a = τ_a − M̄(q) q̈_a − n̄(q, q̇)  ( = M̄(u − q̈_a) + ε_a  when τ_a = M̄u + n̄ + ε_a was not clipped ),

so the pair stays exact when the PFL saturates. Pairing: at every tick t_k the periodic update stores the actuation
read on ``applied_actuation`` (the value the discrete plant's update at t_k uses) and the command ``u_k``; the
last ``lag`` records are kept. The outputs combine the estimator's a-posteriori ``sample`` of step k − lag with the
record of that same step. X = (q, q̇, q̈_a) ("measured", the paper) or (q, q̇, u) ("commanded", no
finite-difference noise in X).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from fl_drake.systems.partial_feedback_linearization import ReducedActuatedModel

__all__ = ["ActuatedResidualTarget", "ActuatedResidualTargetConfig"]

_INPUTS = ("measured", "commanded")


@dataclass(frozen=True)
class ActuatedResidualTargetConfig:
    """Settings of :class:`ActuatedResidualTarget`.

    Parameters
    ----------
    period_s : float
        Control period Tc [s], > 0.
    lag : int
        Steps between the current step and the estimator's sample (``FiniteDifferenceEstimator.lag``), >= 1.
    acceleration_input : {"measured", "commanded"}
        Last block of X: the measured q̈_a or the command u of the step.
    """

    period_s: float = 1e-3
    lag: int = 1
    acceleration_input: str = "measured"

    def __post_init__(self) -> None:
        if not (isinstance(self.period_s, int | float) and math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(
                f"ActuatedResidualTargetConfig.period_s: expected a value > 0 [s], received {self.period_s!r}"
            )
        if isinstance(self.lag, bool) or not isinstance(self.lag, int) or self.lag < 1:
            raise ValueError(f"ActuatedResidualTargetConfig.lag: expected an int >= 1, received {self.lag!r}")
        if self.acceleration_input not in _INPUTS:
            raise ValueError(
                f"ActuatedResidualTargetConfig.acceleration_input: expected one of {_INPUTS}, "
                f"received {self.acceleration_input!r}"
            )


class ActuatedResidualTarget(LeafSystem):
    """GP pair X = (q, q̇, q̈_a or u), Y_a = τ_a − M̄ q̈_a − n̄ of step k − lag, and its validity.

    Parameters
    ----------
    plant : MultibodyPlant
        The finalized nominal plant (nq == nv = n, m actuators, n − m > 0 passive joints).
    context : Context, optional
        Context with the nominal parameters (cloned).
    config : ActuatedResidualTargetConfig, optional
        Defaults to ``ActuatedResidualTargetConfig()``.

    Notes
    -----
    Ports:

    * input ``sample`` (3n,): (q, q̇, q̈) of step k − lag from the estimator;
    * input ``sample_valid`` (1,);
    * input ``applied_actuation`` (m,): the saturated actuator command acting over the current step [N·m];
    * input ``acceleration_command`` (m,): the PFL's u at the current step [rad/s²];
    * output ``training_input`` (2n + m,), ``training_target`` (m,) [N·m], ``training_valid`` (1,).

    The outputs depend on ``sample``/``sample_valid`` and the stored records only. Discrete state:
    ``[count, record_{k-1}, ..., record_{k-lag}]``, record = (actuation, u) (2m). The cloned nominal context is a
    performance cache without memory.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        context: Context | None = None,
        config: ActuatedResidualTargetConfig | None = None,
    ) -> None:
        super().__init__()
        config = ActuatedResidualTargetConfig() if config is None else config
        if not isinstance(config, ActuatedResidualTargetConfig):
            raise ValueError(f"config: expected ActuatedResidualTargetConfig, received {type(config).__name__}")
        self._config = config
        self._model = ReducedActuatedModel(plant, context)
        n, m = self._model.num_velocities, self._model.num_actuators
        self._n, self._m, self._lag = n, m, config.lag
        self._state_index = self.DeclareDiscreteState(np.zeros(1 + 2 * m * config.lag))
        self._sample_port = self.DeclareVectorInputPort("sample", 3 * n)
        self._valid_port = self.DeclareVectorInputPort("sample_valid", 1)
        self._actuation_port = self.DeclareVectorInputPort("applied_actuation", m)
        self._command_port = self.DeclareVectorInputPort("acceleration_command", m)
        xd = self.xd_ticket()
        sample = self.input_port_ticket(self._sample_port.get_index())
        valid = self.input_port_ticket(self._valid_port.get_index())
        self._input_port = self.DeclareVectorOutputPort(
            "training_input", 2 * n + m, self._calc_input, prerequisites_of_calc={sample, xd}
        )
        self._target_port = self.DeclareVectorOutputPort(
            "training_target", m, self._calc_target, prerequisites_of_calc={sample, xd}
        )
        self._valid_out_port = self.DeclareVectorOutputPort(
            "training_valid", 1, self._calc_valid, prerequisites_of_calc={valid, xd}
        )
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._store)

    @property
    def config(self) -> ActuatedResidualTargetConfig:
        """The target's settings."""
        return self._config

    def _oldest_record(self, context: Context) -> tuple[np.ndarray, np.ndarray, int]:
        x = context.get_discrete_state(self._state_index).get_value()
        m = self._m
        record = x[1 + 2 * m * (self._lag - 1) : 1 + 2 * m * self._lag]
        return record[:m], record[m:], int(round(x[0]))

    def _split(self, sample: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self._n
        return sample[: 2 * n], sample[2 * n :][self._model.actuated]

    def target(self, sample: np.ndarray, actuation: np.ndarray) -> np.ndarray:
        """Y_a = B_a·actuation − M̄ q̈_a − n̄ [N·m].

        Parameters
        ----------
        sample : numpy.ndarray
            (q, q̇, q̈) of one step, (3n,).
        actuation : numpy.ndarray
            The actuator command that acted over that step, (m,) [N·m].
        """
        x, qdd_a = self._split(np.asarray(sample, dtype=float))
        M_bar, n_bar = self._model.terms(x)
        return self._model.actuated_rows_of_B @ np.asarray(actuation, dtype=float) - M_bar @ qdd_a - n_bar

    def _calc_input(self, context: Context, output: BasicVector) -> None:
        sample = self._sample_port.Eval(context)
        x, qdd_a = self._split(sample)
        if self._config.acceleration_input == "commanded":
            qdd_a = self._oldest_record(context)[1]
        output.SetFromVector(np.concatenate([x, qdd_a]))

    def _calc_target(self, context: Context, output: BasicVector) -> None:
        actuation, _, _ = self._oldest_record(context)
        output.SetFromVector(self.target(self._sample_port.Eval(context), actuation))

    def _calc_valid(self, context: Context, output: BasicVector) -> None:
        count = self._oldest_record(context)[2]
        ok = count >= self._lag and self._valid_port.Eval(context)[0] > 0.5
        output.SetFromVector([1.0 if ok else 0.0])

    def _store(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state_index).get_value()
        m = self._m
        record = np.concatenate([self._actuation_port.Eval(context), self._command_port.Eval(context)])
        new = np.concatenate([[min(x[0] + 1.0, float(self._lag))], record, x[1 : 1 + 2 * m * (self._lag - 1)]])
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)

    def get_sample_input_port(self):
        """Input ``sample`` (3n,)."""
        return self._sample_port

    def get_sample_valid_input_port(self):
        """Input ``sample_valid`` (1,)."""
        return self._valid_port

    def get_applied_actuation_input_port(self):
        """Input ``applied_actuation`` (m,)."""
        return self._actuation_port

    def get_acceleration_command_input_port(self):
        """Input ``acceleration_command`` (m,)."""
        return self._command_port

    def get_training_input_output_port(self):
        """Output ``training_input`` (2n + m,)."""
        return self._input_port

    def get_training_target_output_port(self):
        """Output ``training_target`` (m,)."""
        return self._target_port

    def get_training_valid_output_port(self):
        """Output ``training_valid`` (1,)."""
        return self._valid_out_port
