"""Unmodeled joint friction of the *true* plant: viscous damping plus smooth Coulomb friction.

:class:`JointFriction` outputs the generalized force ``tau_f = -(b ⊙ q̇ + f_c ⊙ tanh(q̇ / v_s))`` per velocity, to be
connected to ``plant.get_applied_generalized_force_input_port()`` of the simulated (true) plant only. The nominal
model a controller believes in does not contain it, so it acts as unmodeled dynamics.

The tanh smoothing replaces the discontinuous ``f_c·sign(q̇)`` by a function that reaches 76 % of ``f_c`` at
``|q̇| = v_s`` and 99.5 % at ``3 v_s``; it keeps the simulation free of chattering with a fixed-step discrete plant.
The friction force is a direct-feedthrough function of the plant state; for a discrete plant the state output does
not depend on the applied force, so this closes no algebraic loop. Friction is evaluated explicitly at the step's
state ``(q_k, v_k)`` by the discrete plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

__all__ = ["FrictionParameters", "JointFriction"]

# Stürz, Affolter, Smith (2017), identified on a KUKA LBR iiwa 14 R820 (third-party transcription, see
# shared/reference/robot-parameters.md section 1.5): viscous Fv [N·m·s/rad] and static/Coulomb Fs [N·m], joints 1-7.
_STURZ_2017_VISCOUS = (0.24150, 0.37328, 0.11025, 0.10000, 0.10000, 0.12484, 0.10000)
_STURZ_2017_COULOMB = (0.31909, 0.18130, 0.07302, 0.17671, 0.03463, 0.13391, 0.08710)


@dataclass(frozen=True)
class FrictionParameters:
    """Viscous and smooth Coulomb friction per joint velocity.

    ``tau_f = -(viscous ⊙ q̇ + coulomb ⊙ tanh(q̇ / smoothing_velocity))``.

    Parameters
    ----------
    viscous : tuple of float
        Viscous coefficients b [N·m·s/rad], one per velocity, each finite and >= 0.
    coulomb : tuple of float
        Coulomb friction levels f_c [N·m], one per velocity, each finite and >= 0.
    smoothing_velocity : float
        v_s [rad/s], finite and > 0: the velocity scale of the tanh that smooths sign(q̇).
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    smoothing_velocity: float = 0.01

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb"):
            values = getattr(self, name)
            try:
                array = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(
                    f"FrictionParameters.{name}: expected a sequence of finite values >= 0, received {values!r}"
                ) from None
            if array.ndim != 1 or array.size == 0 or not np.all(np.isfinite(array)) or np.any(array < 0):
                raise ValueError(
                    f"FrictionParameters.{name}: expected a non-empty sequence of finite values >= 0, "
                    f"received {values!r}"
                )
            object.__setattr__(self, name, tuple(float(v) for v in array))
        if len(self.viscous) != len(self.coulomb):
            raise ValueError(
                f"FrictionParameters.coulomb: expected {len(self.viscous)} values (as many as viscous), "
                f"received {len(self.coulomb)}"
            )
        v_s = self.smoothing_velocity
        if not (isinstance(v_s, int | float) and math.isfinite(v_s) and v_s > 0):
            raise ValueError(
                f"FrictionParameters.smoothing_velocity: expected a finite value > 0 [rad/s], received {v_s!r}"
            )

    @property
    def num_velocities(self) -> int:
        """Number of joint velocities the parameters describe."""
        return len(self.viscous)

    @classmethod
    def iiwa_default(cls) -> FrictionParameters:
        """Realistic joint friction for the iiwa 7, joints 1-7.

        The values are the viscous (Fv) and static/Coulomb (Fs) coefficients identified by Stürz, Affolter and
        Smith (2017), "Parameter identification of the KUKA LBR iiwa robot including constraints on physical
        feasibility", IFAC-PapersOnLine 50(1), as transcribed in public code (``robot-parameters.md`` section 1.5;
        no copy of the paper was available to check them). They were identified on an **iiwa 14 R820**, not the
        iiwa 7; the drives and gears of the two are of the same family, so they serve as an order of magnitude for
        the iiwa 7, not as its identified friction: viscous 0.10-0.37 N·m·s/rad and Coulomb 0.03-0.32 N·m.
        Smoothing velocity 0.01 rad/s (about 0.6 deg/s).
        """
        return cls(viscous=_STURZ_2017_VISCOUS, coulomb=_STURZ_2017_COULOMB, smoothing_velocity=0.01)

    def generalized_force(self, qdot: np.ndarray) -> np.ndarray:
        """The friction generalized force ``-(b ⊙ q̇ + f_c ⊙ tanh(q̇ / v_s))``.

        Parameters
        ----------
        qdot : (nv,) array
            Joint velocities [rad/s].

        Returns
        -------
        (nv,) array
            Generalized friction force [N·m].
        """
        qdot = np.asarray(qdot, dtype=float)
        return -(np.asarray(self.viscous) * qdot + np.asarray(self.coulomb) * np.tanh(qdot / self.smoothing_velocity))


class JointFriction(LeafSystem):
    """Generalized friction force of viscous + smooth Coulomb friction, from a plant's state.

    Ports
    -----
    input ``plant_state`` : (nq + nv,)
        The plant's state ``(q, v)``; only ``v`` is used.
    output ``generalized_force`` : (nv,)
        ``-(b ⊙ v + f_c ⊙ tanh(v / v_s))`` [N·m]; connect to ``plant.get_applied_generalized_force_input_port()``.

    Parameters
    ----------
    num_positions : int
        nq, >= 0.
    params : FrictionParameters
        Friction coefficients; their length must equal nv.
    num_velocities : int or None
        nv, >= 1; None = ``num_positions``.
    """

    def __init__(self, num_positions: int, params: FrictionParameters, num_velocities: int | None = None):
        super().__init__()
        if not (
            isinstance(num_positions, int | np.integer) and not isinstance(num_positions, bool) and num_positions >= 0
        ):
            raise ValueError(f"JointFriction: num_positions: expected an int >= 0, received {num_positions!r}")
        if num_velocities is None:
            num_velocities = num_positions
        if not (
            isinstance(num_velocities, int | np.integer)
            and not isinstance(num_velocities, bool)
            and num_velocities >= 1
        ):
            raise ValueError(
                f"JointFriction: num_velocities: expected None or an int >= 1, received {num_velocities!r}"
            )
        if not isinstance(params, FrictionParameters):
            raise ValueError(f"JointFriction: params: expected FrictionParameters, received {params!r}")
        if params.num_velocities != num_velocities:
            raise ValueError(
                f"JointFriction: params: expected {num_velocities} coefficients (num_velocities), "
                f"received {params.num_velocities}"
            )
        self._nq = int(num_positions)
        self._nv = int(num_velocities)
        self._params = params
        self._viscous = np.asarray(params.viscous)
        self._coulomb = np.asarray(params.coulomb)
        self._plant_state_port = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
        self._generalized_force_port = self.DeclareVectorOutputPort(
            "generalized_force",
            self._nv,
            self._calc_generalized_force,
            prerequisites_of_calc={self.input_port_ticket(self._plant_state_port.get_index())},
        )

    @property
    def params(self) -> FrictionParameters:
        """The friction coefficients."""
        return self._params

    def get_plant_state_input_port(self):
        """Input port ``plant_state`` (nq + nv)."""
        return self._plant_state_port

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force`` (nv) [N·m]."""
        return self._generalized_force_port

    def _calc_generalized_force(self, context: Context, output: BasicVector) -> None:
        v = self._plant_state_port.Eval(context)[self._nq :]
        output.SetFromVector(-(self._viscous * v + self._coulomb * np.tanh(v / self._params.smoothing_velocity)))
