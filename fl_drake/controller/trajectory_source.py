"""The controller's reference: :class:`SinusoidalTrajectory`, the desired ``(q_d, q̇_d, q̈_d)`` of a
:class:`~fl_drake.config.SinusoidalTrajectoryConfig`, sampled at the control ticks."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake._sampling import step_index
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig, checked_trajectory

__all__ = ["SinusoidalTrajectory", "SinusoidalTrajectoryConfig"]


class SinusoidalTrajectory(LeafSystem):
    """Stateless source of the desired trajectory of :class:`SinusoidalTrajectoryConfig`, sampled at the ticks.

    Ports
    -----
    output ``desired_state`` : (3n,)
        ``(q_d, q̇_d, q̈_d)`` [rad, rad/s, rad/s²] at the tick ``t_k = k Tc`` of the step holding the context's
        time (the reference of step k over the whole step), or at the context's time itself when ``period_s`` is
        None; depends on time only.

    Parameters
    ----------
    config : SinusoidalTrajectoryConfig
        The sinusoids.
    period_s : float, optional
        Control period Tc [s], > 0: sample the reference at the ticks (what a controller holding its torque over a
        period uses). None = continuous in time.
    """

    def __init__(self, config: SinusoidalTrajectoryConfig, period_s: float | None = None) -> None:
        super().__init__()
        self._config = checked_trajectory(config)
        if period_s is not None and (isinstance(period_s, bool) or not isinstance(period_s, int | float)
                                     or not math.isfinite(period_s) or period_s <= 0.0):
            raise ValueError(f"SinusoidalTrajectory.period_s: expected None or a finite value > 0 [s], "
                             f"received {period_s!r}")
        self._period = None if period_s is None else float(period_s)
        n = config.num_joints
        self._c, self._a, self._w = np.asarray(config.center), np.asarray(config.amplitude), config.angular_frequencies
        self._aw = self._a * self._w
        self._aww = self._aw * self._w
        self._desired_state = self.DeclareVectorOutputPort(
            "desired_state", 3 * n, self._calc_desired_state, prerequisites_of_calc={self.time_ticket()}
        )

    @property
    def config(self) -> SinusoidalTrajectoryConfig:
        """The trajectory configuration."""
        return self._config

    @property
    def period_s(self) -> float | None:
        """The sampling period Tc [s] (None: continuous)."""
        return self._period

    def get_desired_state_output_port(self):
        """Output port ``desired_state`` (3n): ``(q_d, q̇_d, q̈_d)``."""
        return self._desired_state

    def _calc_desired_state(self, context: Context, output: BasicVector) -> None:
        n = self._c.size
        t = context.get_time()
        if self._period is not None:
            t = step_index(t, self._period) * self._period
        out = output.get_mutable_value()
        position, velocity, acceleration = out[:n], out[n:2 * n], out[2 * n:]
        np.multiply(self._w, t, out=velocity)  # the phase, overwritten below
        np.cos(velocity, out=acceleration)
        np.sin(velocity, out=velocity)
        velocity *= self._aw
        np.multiply(self._a, acceleration, out=position)
        np.subtract(self._c, position, out=position)
        acceleration *= self._aww
