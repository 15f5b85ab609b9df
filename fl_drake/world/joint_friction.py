"""Unmodeled joint friction of the *true* plant: viscous damping plus smooth Coulomb friction.

:class:`JointFriction` outputs the generalized force ``tau_f = -(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s))`` per velocity, with
``s = tanh`` (default) or ``s = arctan`` (the DFKI ``double_pendulum`` plant's ``cf·arctan(100 q̇)``, i.e.
``v_s = 0.01 rad/s``), to be connected to ``plant.get_applied_generalized_force_input_port()`` of the simulated
(true) plant only. The nominal model a controller believes in does not contain it, so it acts as unmodeled dynamics.

Sign convention: positive ``b`` and ``f_c`` dissipate (the force opposes q̇); negative values are allowed and inject
energy (the DFKI robustness benchmark sweeps ``b ∈ [−0.1, 0.1]`` and ``cf ∈ [−0.2, 0.2]``). The force is 0 at
``q̇ = 0`` and odd in q̇.

The smoothing replaces the discontinuous ``f_c·sign(q̇)``: tanh reaches 76 % of ``f_c`` at ``|q̇| = v_s`` and 99.5 %
at ``3 v_s``; arctan reaches ``(π/4) f_c`` at ``v_s`` and tends to ``(π/2) f_c``. It keeps the simulation free of
chattering with a fixed-step discrete plant. The friction force is a direct-feedthrough function of the plant state;
for a discrete plant the state output does not depend on the applied force, so this closes no algebraic loop.
Friction is evaluated explicitly at the step's state ``(q_k, v_k)`` by the discrete plant (unlike a joint's own
damping, which Drake's discrete solver treats implicitly and requires to be >= 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake import _validation as v
from fl_drake.choices import CoulombProfile

__all__ = ["FrictionParameters", "JointFriction"]

# Stürz, Affolter, Smith (2017), identified on a KUKA LBR iiwa 14 R820 (third-party transcription, see
# shared/reference/robot-parameters.md section 1.5): viscous Fv [N·m·s/rad] and static/Coulomb Fs [N·m], joints 1-7.
_STURZ_2017_VISCOUS = (0.24150, 0.37328, 0.11025, 0.10000, 0.10000, 0.12484, 0.10000)
_STURZ_2017_COULOMB = (0.31909, 0.18130, 0.07302, 0.17671, 0.03463, 0.13391, 0.08710)


@dataclass(frozen=True)
class FrictionParameters:
    """Viscous and smooth Coulomb friction per joint velocity.

    ``tau_f = -(viscous ⊙ q̇ + coulomb ⊙ s(q̇ / smoothing_velocity))`` with ``s`` = tanh or arctan (``profile``).
    Positive coefficients dissipate; negative ones inject energy (see the module docstring).

    Parameters
    ----------
    viscous : tuple of float
        Viscous coefficients b [N·m·s/rad], one per velocity, each finite (either sign).
    coulomb : tuple of float
        Coulomb friction levels f_c [N·m], one per velocity, each finite (either sign).
    smoothing_velocity : float
        v_s [rad/s], finite and > 0: the velocity scale of the function that smooths sign(q̇).
    profile : CoulombProfile
        ``"tanh"`` (default: the force tends to ``f_c``) or ``"arctan"`` (DFKI's law: tends to ``(π/2) f_c``).
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    smoothing_velocity: float = 0.01
    profile: CoulombProfile = CoulombProfile.TANH

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("viscous", "coulomb"):
            object.__setattr__(self, name, v.real_tuple(owner, name, getattr(self, name)))
        if len(self.viscous) != len(self.coulomb):
            raise v.fail(owner, "coulomb", f"{len(self.viscous)} values (as many as viscous)", self.coulomb)
        object.__setattr__(self, "smoothing_velocity",
                           v.positive(owner, "smoothing_velocity", self.smoothing_velocity, unit="rad/s"))
        object.__setattr__(self, "profile", v.choice(owner, "profile", self.profile, CoulombProfile))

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
        """The friction generalized force ``-(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s))``.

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
        smooth = np.tanh if self.profile == CoulombProfile.TANH else np.arctan
        return -(np.asarray(self.viscous) * qdot + np.asarray(self.coulomb) * smooth(qdot / self.smoothing_velocity))


class JointFriction(LeafSystem):
    """Generalized friction force of viscous + smooth Coulomb friction (either sign), from a plant's state.

    Ports
    -----
    input ``plant_state`` : (nq + nv,)
        The plant's state ``(q, v)``; only ``v`` is used.
    output ``generalized_force`` : (nv,)
        ``-(b ⊙ v + f_c ⊙ s(v / v_s))`` [N·m]; connect to ``plant.get_applied_generalized_force_input_port()``.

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
        velocity = self._plant_state_port.Eval(context)[self._nq :]
        output.SetFromVector(self._params.generalized_force(velocity))
