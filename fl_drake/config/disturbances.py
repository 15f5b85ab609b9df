"""What a real robot adds to the simulation: one frozen :class:`Disturbances`, shared by the iiwa and the Pendubot.

Every condition of the DFKI ``double_pendulum`` robustness benchmark (``leaderboard/pendubot/robustness_v2``) has a
field here; the systems that realise them live in :mod:`fl_drake.world` (noise source, torque response, torque
pulses, joint friction), the true-plant changes in :mod:`fl_drake.world.plant_disturbances`, the wiring in
:mod:`fl_drake.diagrams.disturbances`. ``Disturbances()`` is "no disturbance": the builders add nothing.

Definitions, and where they differ from DFKI's simulator (``double_pendulum.simulation.simulation.Simulator``)
----------------------------------------------------------------------------------------------------------------
* Measurement delay: the positions the estimator receives during step k are those of step ``k − d`` with
  ``d = delay_s / Tc`` (whole periods; the first samples repeat the oldest one, as DFKI repeats ``x0``). DFKI's
  ``"posvel"`` mode delays the measured positions and velocities by ``int(delay / dt)`` steps; our velocity is
  estimated from the delayed positions, so it carries the same delay. ``int()`` truncates, so DFKI's swept
  delays ``linspace(0, 0.04, 21)`` are sometimes one step short of their nominal value (0.014 s / 0.002 s
  gives 6); we require a whole number of periods instead (``ValueError`` otherwise).
* Position / velocity noise: additive white Gaussian noise after the delay, per step (DFKI: ``N(x_meas, σ)``
  on the delayed measurement; its "velocity measurement noise" is noise on the controller's velocity only,
  which is ``velocity_noise_std`` here: noise on the velocity half of the estimated state).
* Torque response and torque noise (DFKI ``u_responsiveness``, ``u_noise_sigmas``): the motor torque is
  ``τ_k = clip(τ_{k−1} + k_r (τ_des,k − τ_{k−1}) + w_k)``, ``τ_{−1} = 0``, where ``τ_{k−1}`` is the previous
  *motor* torque (noise and clipping included, as DFKI's previous applied torque). DFKI's previous torque also
  contains the previous step's pulse; ours does not (pulses are generalized forces on the plant, not motor
  torque). The benchmark varies one condition at a time, where both agree.
* Viscous / Coulomb friction: the project's one law (``docs/friction.md``, :mod:`fl_drake.world._friction_law`),
  the generalized force ``−(b q̇ + f_c s(q̇ / v_s))`` with ``s(x) = (2/π) arctan(x)`` and ``v_s = 0.01 rad/s``, the
  same law as the iiwa's stated ``friction=`` (:class:`~fl_drake.world.FrictionParameters`): the same numbers give
  the same torque. ``coulomb_friction`` is the level f_c the force tends to at speed [N·m]. DFKI subtracts
  ``b q̇ + cf·arctan(100 q̇)``, which is this law with ``f_c = (π/2)·cf``: state DFKI's cf as
  ``coulomb_friction=dfki_coulomb_friction(cf)``. Positive values dissipate, negative ones inject energy (the
  benchmark sweeps ``b ∈ [−0.1, 0.1]``, ``cf ∈ [−0.2, 0.2]``); they are allowed here, not in ``FrictionParameters``
  unless it says ``allow_negative=True``.
* Rotor inertia: Drake's reflected inertia ``gr² Ir`` added to the diagonal of M on every joint (a passive joint
  gets an actuator whose input stays 0). DFKI's plant adds ``Ir [[1 + gr², −gr], [−gr, gr²]]`` (the elbow motor
  riding on link 1); the difference ``Ir [[1, −gr], [−gr, 0]]`` is 1e-4 and −6e-4 kg·m² at their largest
  Ir = 1e-4, gr = 6, against 3.6e-3 on the diagonal.
* Pulses: Gaussian torque pulses ``a exp(−(t − μ)² / (2σ²))`` per joint, as DFKI's
  ``get_random_gauss_perturbation_array``; ours are generalized forces and so also act on the passive elbow, where
  DFKI's pendubot plant multiplies the whole torque, pulses included, by ``B = diag(1, 0)`` (elbow pulses are lost
  there). Restrict :func:`random_torque_pulses` to ``joints=(0,)`` to reproduce that.
* Parameter scaling (DFKI ``m1r1, I1, m2r2, m2, I2``; ``I`` about the joint): ``m1r1`` scales r1 at fixed m1 and
  pivot inertia I1; ``I1`` scales the pivot inertia of link 1; ``m2r2`` scales r2 at fixed m2 and I2; ``m2`` scales
  m2 at fixed r2 and I2; ``I2`` scales the pivot inertia of link 2. Any MultibodyPlant body: ``<body>.mass`` (at
  fixed COM and central inertia), ``<body>.com`` (the COM vector in the body frame), ``<body>.inertia`` (the
  rotational inertia about the COM).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from enum import StrEnum

import numpy as np

from fl_drake import _validation as v
from fl_drake.config._periods import whole_periods
from fl_drake.config._pulses import TorquePulse, random_torque_pulses

__all__ = [
    "PENDUBOT_SCALING_NAMES",
    "BODY_SCALING_ATTRIBUTES",
    "Disturbances",
    "ParameterScaling",
    "TorquePulse",
    "dfki_coulomb_friction",
    "random_torque_pulses",
]

PENDUBOT_SCALING_NAMES: tuple[str, ...] = ("m1r1", "I1", "m2r2", "m2", "I2")
"""DFKI's names of the Pendubot's scalable parameters (I = inertia about the joint)."""
BODY_SCALING_ATTRIBUTES: tuple[str, ...] = ("mass", "com", "inertia")
"""Scalable attributes of a body of any MultibodyPlant, as ``"<body>.<attribute>"``."""


class ParameterScaling(Mapping):
    """An immutable, hashable, picklable ``Mapping[str, float]`` of parameter scale factors (each finite > 0).

    Keys are DFKI's Pendubot names (:data:`PENDUBOT_SCALING_NAMES`) or ``"<body>.<attribute>"`` with an attribute
    of :data:`BODY_SCALING_ATTRIBUTES` (see the module docstring for their meaning).

    Parameters
    ----------
    items : Mapping[str, float], optional
        The factors; empty = no scaling.
    owner : str
        Name used in error messages (``"{owner}: expected ..."``).
    """

    __slots__ = ("_items",)

    def __init__(self, items: Mapping[str, float] | None = None, owner: str = "ParameterScaling"):
        if items is None:
            items = {}
        if not isinstance(items, Mapping):
            raise ValueError(f"{owner}: expected a mapping of parameter names to factors, received {items!r}")
        checked = []
        for key, factor in items.items():
            if not isinstance(key, str) or not _is_scaling_key(key):
                raise ValueError(f"{owner}: expected keys in {PENDUBOT_SCALING_NAMES} or '<body>.<attribute>' with "
                                 f"an attribute in {BODY_SCALING_ATTRIBUTES}, received {key!r}")
            checked.append((key, v.positive(owner, key, factor)))
        object.__setattr__(self, "_items", tuple(sorted(checked)))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("ParameterScaling is immutable")

    def __getitem__(self, key: str) -> float:
        for name, factor in self._items:
            if name == key:
                return factor
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return (name for name, _ in self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(self._items)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return dict(self._items) == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"ParameterScaling({dict(self._items)!r})"

    def __reduce__(self) -> tuple[type, tuple[dict[str, float]]]:
        return (ParameterScaling, (dict(self._items),))

    @property
    def pendubot(self) -> ParameterScaling:
        """The entries with DFKI Pendubot names (for :func:`~fl_drake.world.scaled_pendubot_parameters`)."""
        return ParameterScaling({k: f for k, f in self._items if k in PENDUBOT_SCALING_NAMES})

    @property
    def bodies(self) -> ParameterScaling:
        """The ``"<body>.<attribute>"`` entries (for :func:`fl_drake.world.plant_disturbances.apply_body_scaling`)."""
        return ParameterScaling({k: f for k, f in self._items if k not in PENDUBOT_SCALING_NAMES})


def _is_scaling_key(key: str) -> bool:
    if key in PENDUBOT_SCALING_NAMES:
        return True
    body, dot, attribute = key.rpartition(".")
    return bool(dot) and bool(body) and attribute in BODY_SCALING_ATTRIBUTES


_PER_JOINT = {  # field: (lower bound, open, unit)
    "position_noise_std": (0.0, False, "rad"),
    "velocity_noise_std": (0.0, False, "rad/s"),
    "torque_noise_std": (0.0, False, "N·m"),
    "torque_response": (0.0, True, ""),
    "damping": (-math.inf, False, "N·m·s/rad"),
    "coulomb_friction": (-math.inf, False, "N·m"),
    "rotor_inertia": (0.0, False, "kg·m²"),
    "gear_ratio": (0.0, True, ""),
}


@dataclass(frozen=True)
class Disturbances:
    """The disturbances of a real robot, applied to the *true* plant and the sensing chain (never the nominal model).

    Per-joint fields take a scalar ("every joint") or a tuple, one value per joint in generalized-velocity order
    (or per actuator of the controller, in its order, where said); sizes are checked when a diagram is built. See
    the module docstring for each definition and how it relates to the DFKI benchmark's.

    Attributes
    ----------
    position_noise_std : float or tuple of float
        σ of white Gaussian noise on the measured positions [rad], >= 0, per joint.
    velocity_noise_std : float or tuple of float
        σ of white Gaussian noise on the velocity estimate the controller uses [rad/s], >= 0, per joint (DFKI's
        "velocity measurement noise", swept 0 → 0.5 rad/s).
    delay_s : float
        Measurement delay [s], >= 0; a whole number of control periods (checked at build time, swept 0 → 0.04 s).
    torque_noise_std : float or tuple of float
        σ of white Gaussian noise on the motor torque [N·m], >= 0, per actuator (swept 0 → 1.1 N·m).
    torque_response : float or tuple of float
        Response factor k_r ∈ (0, 2] of ``τ_k = τ_{k−1} + k_r (τ_des − τ_{k−1})``, per actuator; 1 = ideal (swept
        0.1 → 2).
    damping : float or tuple of float
        Extra viscous friction b of the true plant [N·m·s/rad], any sign, per joint (swept −0.1 → 0.1).
    coulomb_friction : float or tuple of float
        Extra Coulomb friction level f_c of the true plant [N·m] (the force at speed), any sign, per joint; DFKI's
        cf (swept −0.2 → 0.2) is ``dfki_coulomb_friction(cf)`` = ``(π/2)·cf``.
    coulomb_smoothing_velocity : float or None
        v_s of ``f_c s(q̇ / v_s)`` [rad/s], > 0; None = the law's default, 0.01 rad/s (DFKI's).
    rotor_inertia : float or tuple of float
        Motor rotor inertia Ir [kg·m²], >= 0, per joint (swept 0 → 1e-4).
    gear_ratio : float or tuple of float
        Gear ratio gr, > 0, per joint: the joint sees the reflected inertia ``gr² Ir`` (DFKI hardware: 6).
    pulses : tuple of TorquePulse
        Gaussian generalized-force pulses (see :func:`random_torque_pulses`).
    plant_scaling : Mapping[str, float]
        Scale factors of true-plant parameters (stored as a :class:`ParameterScaling`), e.g. ``{"m2": 1.25}`` or
        ``{"iiwa_link_7.mass": 1.3}``.
    seed : int
        Seed of the noise sources, in [0, 2**64); the noise of step k is a function of (seed, source, k).
    """

    position_noise_std: float | tuple[float, ...] = 0.0
    velocity_noise_std: float | tuple[float, ...] = 0.0
    delay_s: float = 0.0
    torque_noise_std: float | tuple[float, ...] = 0.0
    torque_response: float | tuple[float, ...] = 1.0
    damping: float | tuple[float, ...] = 0.0
    coulomb_friction: float | tuple[float, ...] = 0.0
    coulomb_smoothing_velocity: float | None = None
    rotor_inertia: float | tuple[float, ...] = 0.0
    gear_ratio: float | tuple[float, ...] = 1.0
    pulses: tuple[TorquePulse, ...] = ()
    plant_scaling: Mapping[str, float] = field(default_factory=ParameterScaling)
    seed: int = 0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, (low, low_open, unit) in _PER_JOINT.items():
            object.__setattr__(self, name, v.per_joint(owner, name, getattr(self, name), low, low_open, unit))
        response = self.torque_response
        if any(k > 2.0 for k in (response if isinstance(response, tuple) else (response,))):
            raise v.fail(owner, "torque_response", "values in (0, 2]", response)
        object.__setattr__(self, "delay_s", v.positive(owner, "delay_s", self.delay_s, allow_zero=True, unit="s"))
        if self.coulomb_smoothing_velocity is not None:
            object.__setattr__(self, "coulomb_smoothing_velocity", v.positive(
                owner, "coulomb_smoothing_velocity", self.coulomb_smoothing_velocity, unit="rad/s"))
        pulses = self.pulses
        if isinstance(pulses, str | bytes) or not isinstance(pulses, tuple | list):
            raise v.fail(owner, "pulses", "a tuple of TorquePulse", pulses)
        if not all(isinstance(p, TorquePulse) for p in pulses):
            raise v.fail(owner, "pulses", "a tuple of TorquePulse", pulses)
        object.__setattr__(self, "pulses", tuple(pulses))
        object.__setattr__(self, "plant_scaling", ParameterScaling(self.plant_scaling, f"{owner}.plant_scaling"))
        object.__setattr__(self, "seed", v.integer(owner, "seed", self.seed, 0, 2**64 - 1))

    # --- sizes and periods, checked when a diagram is built ---------------------------------------------------

    def per_joint(self, name: str, size: int) -> np.ndarray:
        """The ``(size,)`` array of per-joint field ``name`` (a scalar is broadcast).

        Parameters
        ----------
        name : str
            A per-joint field (``"damping"``, ``"torque_noise_std"``, ...).
        size : int
            Number of joints (or actuators) of the diagram being built.

        Raises
        ------
        ValueError
            ``"Disturbances.{name}: expected a scalar or {size} values ..."`` for a tuple of another length.
        """
        if name not in _PER_JOINT:
            raise ValueError(f"Disturbances.per_joint: name: expected one of {tuple(_PER_JOINT)}, received {name!r}")
        return v.broadcast(type(self).__name__, name, getattr(self, name), size)

    def delay_steps(self, period_s: float) -> int:
        """``delay_s`` in control periods.

        Parameters
        ----------
        period_s : float
            Control period Tc [s], > 0.

        Raises
        ------
        ValueError
            ``"Disturbances.delay_s: ..."`` if ``delay_s`` is not a whole number of periods (to 1e-6 Tc).
        """
        return whole_periods("Disturbances", self.delay_s, period_s, 1e-6, relative=True,
                             period_owner="Disturbances.delay_steps", period_label="Tc = ")

    # --- description ----------------------------------------------------------------------------------------

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the fields that differ from ``Disturbances()`` and change the simulation (seed excluded)."""
        neutral = {"position_noise_std": 0.0, "velocity_noise_std": 0.0, "delay_s": 0.0, "torque_noise_std": 0.0,
                   "torque_response": 1.0, "damping": 0.0, "coulomb_friction": 0.0, "rotor_inertia": 0.0}
        names = [name for name, x in neutral.items() if np.any(np.asarray(getattr(self, name)) != x)]
        names += [name for name in ("pulses", "plant_scaling") if len(getattr(self, name))]
        return tuple(sorted(names))

    def as_dict(self) -> dict[str, object]:
        """The configuration as JSON-ready plain values (tuples as lists, pulses as dicts, enums as strings)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out = {k: list(x) if isinstance(x, tuple) else x.value if isinstance(x, StrEnum) else x for k, x in out.items()}
        out["pulses"] = [p.as_dict() for p in self.pulses]
        out["plant_scaling"] = dict(self.plant_scaling)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, object]) -> Disturbances:
        """The inverse of :meth:`as_dict` (unknown keys are a ``ValueError``).

        A dict saved before the one friction law may carry ``"coulomb_profile"``: ``"arctan"`` (the old default,
        ``cf·arctan(q̇ / v_s)``) is converted exactly, ``coulomb_friction`` × π/2; ``"tanh"`` has no equivalent in
        the law and is a ``ValueError``.

        Parameters
        ----------
        data : Mapping[str, object]
            A dict as returned by :meth:`as_dict` (any subset of the fields).
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"Disturbances.from_dict: data: expected a mapping, received {data!r}")
        data = _without_legacy_profile(data)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"Disturbances.from_dict: data: expected keys among {sorted(names)}, received {unknown}")
        kwargs = {k: (tuple(x) if isinstance(x, list) and k != "pulses" else x) for k, x in data.items()}
        if "pulses" in kwargs:
            raw = kwargs["pulses"]
            if not isinstance(raw, list | tuple) or not all(isinstance(p, Mapping | TorquePulse) for p in raw):
                raise v.fail("Disturbances", "pulses", "a list of pulse dicts", raw)
            kwargs["pulses"] = tuple(p if isinstance(p, TorquePulse) else TorquePulse(**p) for p in raw)
        return cls(**kwargs)

    @classmethod
    def dfki_c0_unmodeled(cls) -> Disturbances:
        """What the DFKI C.0 / 3.0 identification has beyond :meth:`fl_drake.models.PendubotParameters.dfki_c0`.

        Viscous b = 0.001 N·m·s/rad and Coulomb cf = (0.093, 0.078) N·m of DFKI's ``cf·arctan(100 q̇)`` on
        (shoulder, elbow), i.e. ``coulomb_friction = (π/2)·cf`` = (0.146, 0.123) N·m in the one law, motor inertia
        Ir = 9.937e-5 kg·m² with gear ratio 6 on both joints (``benchmarks.md`` section 2).
        """
        return cls(damping=0.001, coulomb_friction=dfki_coulomb_friction((0.093, 0.078)), rotor_inertia=9.937e-5,
                   gear_ratio=6.0)


def dfki_coulomb_friction(cf: float | tuple[float, ...]) -> float | tuple[float, ...]:
    """The Coulomb level f_c of the one law that reproduces DFKI's ``cf·arctan(100 q̇)`` exactly: ``(π/2)·cf``.

    With the default smoothing velocity (0.01 rad/s), ``f_c (2/π) arctan(q̇ / 0.01) = cf·arctan(100 q̇)``.

    Parameters
    ----------
    cf : float or tuple of float
        DFKI's Coulomb coefficient [N·m], any sign, a scalar or one per joint.

    Returns
    -------
    float or tuple of float
        ``coulomb_friction`` for :class:`Disturbances` [N·m], the shape of ``cf``.
    """
    from fl_drake.world._friction_law import DFKI_COULOMB_SCALE

    checked = v.per_joint("dfki_coulomb_friction", "cf", cf, unit="N·m")
    if isinstance(checked, tuple):
        return tuple(DFKI_COULOMB_SCALE * c for c in checked)
    return DFKI_COULOMB_SCALE * checked


def _without_legacy_profile(data: Mapping[str, object]) -> Mapping[str, object]:
    """``data`` without a pre-law ``coulomb_profile`` (see :meth:`Disturbances.from_dict`)."""
    if "coulomb_profile" not in data:
        return data
    data = dict(data)
    profile = data.pop("coulomb_profile")
    if profile != "arctan":
        raise v.fail("Disturbances.from_dict", "coulomb_profile",
                     "'arctan' (the only pre-law profile the one friction law reproduces), or no such key", profile)
    cf = data.get("coulomb_friction", 0.0)
    data["coulomb_friction"] = dfki_coulomb_friction(tuple(cf) if isinstance(cf, list) else cf)
    return data
