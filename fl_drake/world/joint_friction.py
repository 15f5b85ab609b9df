"""Unmodeled joint friction of the *true* plant: viscous damping plus smooth Coulomb friction, per joint.

:class:`JointFriction` outputs the generalized force of the project's one friction law
(:mod:`fl_drake.world._friction_law`, the page ``docs/friction.md``)::

    τ_f = −(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s)),    s(x) = (2/π) arctan(x),    v_s = 0.01 rad/s by default,

to be connected to ``plant.get_applied_generalized_force_input_port()`` of the simulated (true) plant only. The
nominal model a controller believes in does not contain it, so it acts as unmodeled dynamics. f_c is the level the
force tends to at speed [N·m]; DFKI's ``cf·arctan(100 q̇)`` is ``f_c = (π/2)·cf`` with the default v_s.

Sign convention: positive ``b`` and ``f_c`` dissipate (the force opposes q̇). :class:`FrictionParameters` refuses
negative values unless ``allow_negative=True`` (energy-injecting friction, which the DFKI robustness benchmark sweeps,
``b ∈ [−0.1, 0.1]``; :class:`~fl_drake.Disturbances` sets it). The force is 0 at ``q̇ = 0`` and odd in q̇.

The friction force is a direct-feedthrough function of the plant state; for a discrete plant the state output does
not depend on the applied force, so this closes no algebraic loop. Friction is evaluated explicitly at the step's
state ``(q_k, v_k)`` by the discrete plant (unlike a joint's own damping, e.g. the Pendubot's ``b1, b2``, which
Drake's discrete solver treats implicitly and requires to be >= 0; :meth:`FrictionParameters.of_pendubot` states
that damping in this law's terms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake import _validation as v
from fl_drake.world._friction_law import DEFAULT_SMOOTHING_VELOCITY, _torque, coefficients

__all__ = ["FrictionParameters", "JointFriction"]

# Stürz, Affolter, Smith (2017), identified on a KUKA LBR iiwa 14 R820 (third-party transcription, see
# shared/reference/robot-parameters.md section 1.5): viscous Fv [N·m·s/rad] and static/Coulomb Fs [N·m], joints 1-7.
_STURZ_2017_VISCOUS = (0.24150, 0.37328, 0.11025, 0.10000, 0.10000, 0.12484, 0.10000)
_STURZ_2017_COULOMB = (0.31909, 0.18130, 0.07302, 0.17671, 0.03463, 0.13391, 0.08710)


@dataclass(frozen=True)
class FrictionParameters:
    """Viscous and smooth Coulomb friction per joint velocity, in the one law of ``docs/friction.md``.

    ``tau_f = -(viscous ⊙ q̇ + coulomb ⊙ s(q̇ / smoothing_velocity))`` with ``s(x) = (2/π) arctan(x)``.

    Parameters
    ----------
    viscous : float or tuple of float
        Viscous coefficients b [N·m·s/rad], one per velocity, each finite and >= 0 (any sign with
        ``allow_negative``); a scalar is broadcast to the length of ``coulomb``.
    coulomb : float or tuple of float
        Coulomb levels f_c [N·m] (the force at speed), one per velocity, each finite and >= 0 (any sign with
        ``allow_negative``); a scalar is broadcast to the length of ``viscous``.
    smoothing_velocity : float
        v_s [rad/s], finite and > 0: the velocity scale of the smooth sign (default 0.01, DFKI's).
    allow_negative : bool
        Accept negative coefficients (they inject energy; the DFKI benchmark sweeps them).
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    smoothing_velocity: float = DEFAULT_SMOOTHING_VELOCITY
    allow_negative: bool = False

    def __post_init__(self) -> None:
        owner = type(self).__name__
        signed = v.boolean(owner, "allow_negative", self.allow_negative)
        object.__setattr__(self, "allow_negative", signed)
        b = coefficients(owner, "viscous", self.viscous, unit="N·m·s/rad", allow_negative=signed)
        f_c = coefficients(owner, "coulomb", self.coulomb, unit="N·m", allow_negative=signed)
        if isinstance(b, float) and isinstance(f_c, float):
            raise v.fail(owner, "viscous", "a sequence (one value per joint) for viscous or coulomb, or both",
                         self.viscous)
        b = (b,) * len(f_c) if isinstance(b, float) else b
        f_c = (f_c,) * len(b) if isinstance(f_c, float) else f_c
        if len(b) != len(f_c):
            raise v.fail(owner, "coulomb", f"{len(b)} values (as many as viscous)", self.coulomb)
        object.__setattr__(self, "viscous", b)
        object.__setattr__(self, "coulomb", f_c)
        object.__setattr__(self, "smoothing_velocity",
                           v.positive(owner, "smoothing_velocity", self.smoothing_velocity, unit="rad/s"))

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
        Smoothing velocity 0.01 rad/s (about 0.6 deg/s), the law's default.
        """
        return cls(viscous=_STURZ_2017_VISCOUS, coulomb=_STURZ_2017_COULOMB)

    @classmethod
    def of_pendubot(cls, params: object) -> FrictionParameters:
        """The Pendubot's own joint damping ``b1, b2`` in this law's terms: viscous ``(b1, b2)``, Coulomb 0.

        The true plant applies ``b1, b2`` as Drake joint damping (from the model file, treated implicitly by the
        discrete solver), not through :class:`JointFriction`; the force is the same, ``−(b1 q̇1, b2 q̇2)``.

        Parameters
        ----------
        params : PendubotParameters
            The Pendubot (its ``b1, b2`` [N·m·s/rad], >= 0).
        """
        from fl_drake.models import PendubotParameters

        v.instance(cls.__name__ + ".of_pendubot", "params", params, PendubotParameters)
        return cls(viscous=(params.b1, params.b2), coulomb=(0.0, 0.0))

    def generalized_force(self, qdot: np.ndarray) -> np.ndarray:
        """The friction generalized force ``-(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s))``.

        Parameters
        ----------
        qdot : (nv,) or (N, nv) array
            Joint velocities [rad/s].

        Returns
        -------
        numpy.ndarray
            Generalized friction force [N·m], the shape of ``qdot``.
        """
        qdot = np.asarray(qdot, dtype=float)
        if qdot.shape[-1:] != (self.num_velocities,):
            raise v.fail(type(self).__name__ + ".generalized_force", "qdot",
                         f"an array of {self.num_velocities} velocities (last axis) [rad/s]", qdot)
        return _torque(qdot, np.asarray(self.viscous), np.asarray(self.coulomb), self.smoothing_velocity)


class JointFriction(LeafSystem):
    """Generalized friction force of viscous + smooth Coulomb friction (either sign), from a plant's state.

    Ports
    -----
    input ``plant_state`` : (nq + nv,)
        The plant's state ``(q, v)``; only ``v`` is used.
    output ``generalized_force`` : (nv,)
        ``-(b ⊙ v + f_c ⊙ s(v / v_s))`` [N·m], ``s = (2/π) arctan``; connect to
        ``plant.get_applied_generalized_force_input_port()``.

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
        self._law = (np.asarray(params.viscous), np.asarray(params.coulomb), params.smoothing_velocity)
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
        output.SetFromVector(_torque(velocity, *self._law))
