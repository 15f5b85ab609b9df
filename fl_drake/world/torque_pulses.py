"""Gaussian torque pulses ("hits") on the joints of the true plant, as a generalized force of time.

:class:`TorquePulses` outputs ``f_j(t) = Σ_{p: joint_p = j} a_p exp(−(t − μ_p)² / (2 σ_p²))`` per generalized
velocity j, for the pulses of :class:`~fl_drake.config.disturbances.TorquePulse` (DFKI robustness v2: 3 pulses per
joint, σ ∈ [0.05, 0.1] s, |a| ∈ [0.5, 5] N·m, see :func:`~fl_drake.config.disturbances.random_torque_pulses`).
Connect it to ``plant.get_applied_generalized_force_input_port()`` (summed with any other generalized force). A
discrete plant reads it at ``t_k`` and applies it over ``k → k+1``, as DFKI samples its pulse array at ``k·dt``.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake import _validation as v
from fl_drake.config.disturbances import TorquePulse

__all__ = ["TorquePulses"]


class TorquePulses(LeafSystem):
    """Sum of Gaussian generalized-force pulses per joint, a function of time only.

    Ports
    -----
    output ``generalized_force`` : (nv,)
        ``f(t)`` [N·m] (see the module docstring).

    Parameters
    ----------
    num_velocities : int
        nv, >= 1.
    pulses : tuple of TorquePulse
        The pulses; each ``joint`` < nv.
    """

    def __init__(self, num_velocities: int, pulses: tuple[TorquePulse, ...]):
        super().__init__()
        owner = type(self).__name__
        nv = v.integer(owner, "num_velocities", num_velocities, 1)
        if isinstance(pulses, str | bytes) or not isinstance(pulses, tuple | list) or not all(
                isinstance(p, TorquePulse) for p in pulses):
            raise ValueError(f"{owner}: pulses: expected a tuple of TorquePulse, received {pulses!r}")
        for p in pulses:
            if p.joint >= nv:
                raise ValueError(f"{owner}: pulses: expected joints < {nv} (num_velocities), received {p!r}")
        self._pulses = tuple(pulses)
        self._joint = np.array([p.joint for p in pulses], dtype=int)
        self._centre = np.array([p.time_s for p in pulses])
        self._width = np.array([p.width_s for p in pulses])
        self._amplitude = np.array([p.amplitude for p in pulses])
        self._nv = nv
        self._force_port = self.DeclareVectorOutputPort("generalized_force", nv, self._calc_force,
                                                        prerequisites_of_calc={self.time_ticket()})

    @property
    def pulses(self) -> tuple[TorquePulse, ...]:
        """The pulses."""
        return self._pulses

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force`` (nv) [N·m]."""
        return self._force_port

    def generalized_force(self, time: float) -> np.ndarray:
        """``f(t)``, ``(nv,)`` [N·m].

        Parameters
        ----------
        time : float
            Time [s].
        """
        force = np.zeros(self._nv)
        values = self._amplitude * np.exp(-((time - self._centre) ** 2) / (2.0 * self._width**2))
        np.add.at(force, self._joint, values)
        return force

    def _calc_force(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.generalized_force(context.get_time()))
