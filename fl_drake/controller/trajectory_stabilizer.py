"""Outer loop of the swing-up: u = u_d(t) − K(t)(x − x_d(t)) along a plan, then a fixed LQR around the goal.

The gains are a precomputed schedule (e.g. a time-varying LQR from
:func:`fl_drake.planning.stabilization.swing_up_feedback`), so this system is a plain LeafSystem that can go into any
number of diagrams. Position errors are wrapped to (−π, π] (revolute joints), so a goal at π is the same as −π.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake._sampling import step_index
from fl_drake.controller._sampled_feedback import (
    SampledFeedback,
    check_schedule_arrays,
    feedback_command,
    wrap_angle,
)

__all__ = ["TrajectoryStabilizer", "wrap_angle"]


class TrajectoryStabilizer(LeafSystem):
    """Time-varying full-state feedback along a sampled plan, switching to a goal regulator at the plan's end.

    For t < times[-1]: u = u_d(t) − K(t) e with e = x − x_d(t); afterwards u = u_goal − K_goal (x − x_goal).
    x_d, u_d and K are interpolated linearly between the samples. Position entries of e are wrapped.

    Parameters
    ----------
    times : numpy.ndarray
        (N,) strictly increasing sample times [s], N >= 2.
    states : numpy.ndarray
        (N, 2n) planned states x_d = (q, q̇) [rad, rad/s].
    commands : numpy.ndarray
        (N, m) planned acceleration commands u_d [rad/s²].
    gains : numpy.ndarray
        (N, m, 2n) feedback gains K(t).
    goal_state : numpy.ndarray
        (2n,) state regulated after the plan.
    goal_gain : numpy.ndarray
        (m, 2n) regulator gain after the plan.
    goal_command : numpy.ndarray, optional
        (m,) feed-forward after the plan (default zeros).
    period_s : float, optional
        Control period Tc [s] (keyword): the plan, command and gain are those of the tick ``t_k`` of the step holding
        the context's time (the reference of step k over the whole step); None = continuous in time.
    velocity_lag_s : float, optional
        δ ≥ 0 [s] (keyword): the estimate's velocity is that of time t − δ (a causal finite difference's lag,
        :attr:`~fl_drake.residual.FiniteDifferenceEstimator.velocity_lag_s`: Tc/2 for the backward difference), so
        along the plan it is compared with q̇_d(t − δ), not q̇_d(t). Without it the feedback sees a false velocity
        error δ·q̈_d(t): measured on the DFKI C.0 swing-up with the exact model, it left the robot 0.074 rad off
        the goal at the plan's end at Tc = 2 ms (0.037 at 1 ms) against 0.005 (0.003) with δ = Tc/2.
        Default 0 (an estimate of the velocity at t).

    Notes
    -----
    Ports: input ``estimated_state`` (2n,); outputs ``acceleration_command`` (m,) [rad/s²] and ``reference_state``
    (2n,) (the reference the estimate is compared with: (q_d(t), q̇_d(t − δ)) along the plan, then the goal). Both
    outputs are direct feedthrough (the command of the estimate at t_k).
    """

    def __init__(
        self,
        times: np.ndarray,
        states: np.ndarray,
        commands: np.ndarray,
        gains: np.ndarray,
        goal_state: np.ndarray,
        goal_gain: np.ndarray,
        goal_command: np.ndarray | None = None,
        *,
        period_s: float | None = None,
        velocity_lag_s: float = 0.0,
    ) -> None:
        super().__init__()
        if period_s is not None and (isinstance(period_s, bool) or not isinstance(period_s, int | float)
                                     or not np.isfinite(period_s) or period_s <= 0.0):
            raise ValueError(f"period_s: expected None or a finite value > 0 [s], received {period_s!r}")
        if (isinstance(velocity_lag_s, bool) or not isinstance(velocity_lag_s, int | float)
                or not np.isfinite(velocity_lag_s) or velocity_lag_s < 0.0):
            raise ValueError(f"velocity_lag_s: expected a finite value >= 0 [s], received {velocity_lag_s!r}")
        self._period = None if period_s is None else float(period_s)
        self._velocity_lag = float(velocity_lag_s)
        times, states, commands, gains = check_schedule_arrays(times, states, commands, gains)
        nx, m = states.shape[1], commands.shape[1]
        goal_state = np.asarray(goal_state, dtype=float).ravel()
        goal_gain = np.asarray(goal_gain, dtype=float)
        if goal_state.shape != (nx,):
            raise ValueError(f"goal_state: expected shape ({nx},), received {goal_state.shape}")
        if goal_gain.shape != (m, nx):
            raise ValueError(f"goal_gain: expected shape {(m, nx)}, received {goal_gain.shape}")
        goal_command = np.zeros(m) if goal_command is None else np.asarray(goal_command, dtype=float).ravel()
        if goal_command.shape != (m,):
            raise ValueError(f"goal_command: expected shape ({m},), received {goal_command.shape}")
        if not np.all(np.isfinite(goal_gain)):
            raise ValueError("goal_gain: expected finite values, received non-finite entries")
        self._plan = SampledFeedback(times, states, commands, gains, velocity_lag_s)
        self._goal_state, self._goal_gain, self._goal_command = goal_state, goal_gain, goal_command
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        # the command depends on the estimate *and* on time (x_d(t), u_d(t), K(t)): without the time ticket the
        # cached output of a fixed input was returned unchanged at every later time
        prereqs = {self.input_port_ticket(self._state_port.get_index()), self.time_ticket()}
        self._command_port = self.DeclareVectorOutputPort(
            "acceleration_command", m, self._calc_command, prerequisites_of_calc=prereqs
        )
        self._reference_port = self.DeclareVectorOutputPort(
            "reference_state", nx, self._calc_reference, prerequisites_of_calc={self.time_ticket()}
        )

    @property
    def end_time(self) -> float:
        """Time at which the goal regulator takes over [s]."""
        return self._plan.end_time

    @property
    def velocity_lag_s(self) -> float:
        """δ [s]: the plan's velocity is taken at t − δ (see the class docstring)."""
        return self._velocity_lag

    def _interpolate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t >= self._plan.end_time:
            return self._goal_state, self._goal_command, self._goal_gain
        return self._plan.interpolate(t)

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """The acceleration command (m,) [rad/s²].

        Parameters
        ----------
        t : float
            Time [s].
        x : numpy.ndarray
            State estimate (2n,).
        """
        return feedback_command(*self._interpolate(float(t)), x)

    def _time(self, context: Context) -> float:
        t = context.get_time()
        return t if self._period is None else step_index(t, self._period) * self._period

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.command(self._time(context), self._state_port.Eval(context)))

    def _calc_reference(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._interpolate(self._time(context))[0])

    def get_estimated_state_input_port(self):
        """Input ``estimated_state`` (2n,)."""
        return self._state_port

    def get_acceleration_command_output_port(self):
        """Output ``acceleration_command`` (m,)."""
        return self._command_port

    def get_reference_state_output_port(self):
        """Output ``reference_state`` (2n,)."""
        return self._reference_port
