"""The one joint-friction law of fl_drake (internal module; the page is ``docs/friction.md``).

Every place that applies friction to a true plant goes through :func:`friction_torque`::

    τ_f(q̇) = −(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s)),    s(x) = (2/π) arctan(x),

per joint, with b the viscous coefficients [N·m·s/rad], f_c the Coulomb levels [N·m] (the force tends to ``∓f_c``
as ``|q̇| → ∞``) and v_s the smoothing velocity [rad/s]. Scalars are broadcast to every joint.

Why ``(2/π) arctan`` and ``v_s = 0.01 rad/s``: the DFKI ``double_pendulum`` benchmark, the one external protocol
the Pendubot is scored on, subtracts ``cf·arctan(100 q̇)``; that is exactly this law with ``v_s = 0.01`` and
``f_c = (π/2)·cf`` (:data:`DFKI_COULOMB_SCALE`), so its numbers are reproduced exactly while ``f_c`` keeps the
meaning of the iiwa preset's identified Coulomb level (the force at speed). tanh, the other common choice, cannot
represent DFKI's law for any ``(f_c, v_s)``. The price is arctan's slow approach to ±1: ``s`` is 0.5 at ``v_s``,
0.94 at ``10 v_s`` (0.1 rad/s) and 0.99 at ``64 v_s``. The slope at rest, ``(2/π) f_c / v_s``, is the stiffness the
discrete plant integrates explicitly (Drake's own joint damping, the Pendubot's ``b1, b2``, is implicit instead).
"""

from __future__ import annotations

import math

import numpy as np

from fl_drake import _validation as v

__all__ = ["DEFAULT_SMOOTHING_VELOCITY", "DFKI_COULOMB_SCALE", "coefficients", "friction_torque", "smooth_sign"]

DEFAULT_SMOOTHING_VELOCITY = 0.01
"""v_s [rad/s] of every friction statement unless stated otherwise (DFKI's ``arctan(100 q̇)``; about 0.6 deg/s)."""

DFKI_COULOMB_SCALE = math.pi / 2.0
"""``f_c / cf``: DFKI's ``cf·arctan(100 q̇)`` is this law with ``f_c = (π/2)·cf`` and ``v_s = 0.01 rad/s``."""


def smooth_sign(x: np.ndarray | float) -> np.ndarray:
    """The smooth sign ``s(x) = (2/π) arctan(x)`` of the law: odd, ``s(0) = 0``, ``s(±1) = ±0.5``, ``s → ±1``.

    Parameters
    ----------
    x : array_like
        ``q̇ / v_s`` (dimensionless).

    Returns
    -------
    numpy.ndarray
        ``s(x)``, same shape, in (−1, 1).
    """
    return (2.0 / math.pi) * np.arctan(np.asarray(x, dtype=float))


def coefficients(owner: str, name: str, value: object, size: int | None = None, *, unit: str,
                 allow_negative: bool = False) -> tuple[float, ...] | float:
    """A checked per-joint coefficient: a finite scalar (every joint) or a non-empty sequence of finite values.

    Parameters
    ----------
    owner : str
        Name used in the error message (``"{owner}.{name}: expected ..., received ..."``).
    name : str
        The parameter's name.
    value : float or sequence of float
        The coefficient(s).
    size : int or None
        Required length of a sequence (None = any).
    unit : str
        Unit shown in the message (``"N·m·s/rad"``, ``"N·m"``).
    allow_negative : bool
        Accept negative values (energy-injecting friction, as the DFKI benchmark sweeps); False = each >= 0.

    Returns
    -------
    float or tuple of float
        The scalar as a float, or the sequence as a tuple.

    Raises
    ------
    ValueError
        Naming ``owner.name``, what was expected (sign, length, unit) and what was received.
    """
    sign = "" if allow_negative else " >= 0"
    scalar = f"a finite scalar{sign} [{unit}]"
    many = f"{'a sequence of' if size is None else size} finite values{sign} [{unit}], one per joint"
    expected = f"{scalar} or {many}"
    if v.is_real(value):
        x = float(value)
        if not math.isfinite(x) or (x < 0.0 and not allow_negative):
            raise v.fail(owner, name, expected, value)
        return x
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise v.fail(owner, name, expected, value)
    items = list(np.asarray(value, dtype=object).reshape(-1)) if isinstance(value, np.ndarray) else list(value)
    if not items or (size is not None and len(items) != size):
        raise v.fail(owner, name, many, value)
    out = []
    for item in items:
        if not v.is_real(item) or not math.isfinite(float(item)) or (float(item) < 0.0 and not allow_negative):
            raise v.fail(owner, name, expected, value)
        out.append(float(item))
    return tuple(out)


def _torque(qdot: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray, smoothing_velocity: float) -> np.ndarray:
    """The law on checked arrays (the hot path of :class:`~fl_drake.world.JointFriction`)."""
    return -(viscous * qdot + coulomb * ((2.0 / math.pi) * np.arctan(qdot / smoothing_velocity)))


def friction_torque(qdot: np.ndarray, viscous: float | tuple[float, ...], coulomb: float | tuple[float, ...],
                    smoothing_velocity: float = DEFAULT_SMOOTHING_VELOCITY, *,
                    allow_negative: bool = False) -> np.ndarray:
    """The friction generalized force ``−(b ⊙ q̇ + f_c ⊙ s(q̇ / v_s))`` of the module docstring.

    Parameters
    ----------
    qdot : array_like
        Joint velocities [rad/s], shape ``(n,)`` or ``(N, n)`` (rows of samples); finite.
    viscous : float or sequence of float
        b [N·m·s/rad], a scalar (every joint) or n values.
    coulomb : float or sequence of float
        f_c [N·m], the level the force tends to at speed; a scalar or n values.
    smoothing_velocity : float
        v_s [rad/s], finite and > 0.
    allow_negative : bool
        Accept negative b or f_c (they inject energy).

    Returns
    -------
    numpy.ndarray
        τ_f [N·m], the shape of ``qdot``.

    Raises
    ------
    ValueError
        A coefficient negative (without ``allow_negative``), non-finite or of another length than n; ``qdot``
        non-finite or not 1-D / 2-D; ``smoothing_velocity`` not > 0.
    """
    o = "friction_torque"
    q = np.asarray(qdot, dtype=float)
    if q.ndim not in (1, 2) or q.shape[-1] < 1 or not np.all(np.isfinite(q)):
        raise v.fail(o, "qdot", "a finite (n,) or (N, n) array of joint velocities [rad/s]", qdot)
    n = q.shape[-1]
    b = coefficients(o, "viscous", viscous, n, unit="N·m·s/rad", allow_negative=allow_negative)
    f_c = coefficients(o, "coulomb", coulomb, n, unit="N·m", allow_negative=allow_negative)
    v_s = v.positive(o, "smoothing_velocity", smoothing_velocity, unit="rad/s")
    return _torque(q, np.broadcast_to(np.asarray(b, dtype=float), (n,)),
                   np.broadcast_to(np.asarray(f_c, dtype=float), (n,)), v_s)
