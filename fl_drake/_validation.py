"""Validation shared by every configuration dataclass of fl_drake (internal module, public names inside).

Every check raises ``ValueError("{owner}.{name}: expected {what}, received {value!r}")`` -- the config, the field,
the expected and the received value -- for a wrong *type* as well as a wrong value (a string where a number is
expected is a ``ValueError``, not a ``TypeError``). Each returns the normalised value (float, int, enum member,
tuple), which ``__post_init__`` stores with ``object.__setattr__`` on the frozen dataclass.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from enum import StrEnum
from typing import TypeVar

import numpy as np

E = TypeVar("E", bound=StrEnum)


def fail(owner: str, name: str, expected: str, value: object) -> ValueError:
    """The ``ValueError`` of every check: ``"{owner}.{name}: expected {expected}, received {value!r}"``."""
    return ValueError(f"{owner}.{name}: expected {expected}, received {value!r}")


def is_real(value: object) -> bool:
    """A real number (int, float, numpy scalar), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def is_int(value: object) -> bool:
    """An integer (int or numpy integer), not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def real(owner: str, name: str, value: object, low: float = -math.inf, high: float = math.inf, *,
         low_open: bool = False, high_open: bool = False, unit: str = "") -> float:
    """A finite real in [low, high] (bounds open if asked); returns it as float."""
    ok = is_real(value) and math.isfinite(float(value))
    if ok:
        v = float(value)
        ok = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    if not ok:
        parts = []
        if low > -math.inf:
            parts.append(f"{'>' if low_open else '>='} {low:g}")
        if high < math.inf:
            parts.append(f"{'<' if high_open else '<='} {high:g}")
        bound = (" " + " and ".join(parts)) if parts else ""
        raise fail(owner, name, f"a finite number{bound}{f' [{unit}]' if unit else ''}", value)
    return float(value)


def positive(owner: str, name: str, value: object, allow_zero: bool = False, unit: str = "") -> float:
    """A finite real > 0 (or >= 0 with ``allow_zero``); returns it as float."""
    return real(owner, name, value, 0.0, low_open=not allow_zero, unit=unit)


def integer(owner: str, name: str, value: object, low: int = 1, high: int | None = None) -> int:
    """An int in [low, high]; returns it as int."""
    if not is_int(value) or value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise fail(owner, name, f"an int {bound}", value)
    return int(value)


def optional_integer(owner: str, name: str, value: object, low: int = 1, high: int | None = None) -> int | None:
    """None or an int in [low, high]."""
    if value is None:
        return None
    if not is_int(value) or value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise fail(owner, name, f"None or an int {bound}", value)
    return int(value)


def boolean(owner: str, name: str, value: object) -> bool:
    """A bool (numpy bools accepted)."""
    if not isinstance(value, bool | np.bool_):
        raise fail(owner, name, "a bool", value)
    return bool(value)


def choice(owner: str, name: str, value: object, enum: type[E]) -> E:
    """The member of ``enum`` equal to ``value`` (a member or its string value)."""
    try:
        return enum(value)
    except ValueError:
        raise fail(owner, name, f"one of {tuple(m.value for m in enum)}", value) from None


def instance(owner: str, name: str, value: object, cls: type | tuple[type, ...], optional: bool = False) -> object:
    """``value`` itself if it is an instance of ``cls`` (or None when ``optional``)."""
    if value is None and optional:
        return None
    if not isinstance(value, cls):
        names = cls.__name__ if isinstance(cls, type) else " or ".join(c.__name__ for c in cls)
        raise fail(owner, name, f"a {names}{' or None' if optional else ''}", value)
    return value


def real_tuple(owner: str, name: str, value: object, size: int | None = None, low: float = -math.inf,
               low_open: bool = False) -> tuple[float, ...]:
    """A non-empty sequence of finite reals (each >= / > ``low``), of length ``size`` if given; returns a tuple."""
    what = f"{'a sequence' if size is None else f'{size} values'} of finite numbers"
    if low > -math.inf:
        what += f" {'>' if low_open else '>='} {low:g}"
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise fail(owner, name, what, value)
    items = list(np.asarray(value, dtype=object).reshape(-1)) if isinstance(value, np.ndarray) else list(value)
    if not items or (size is not None and len(items) != size):
        raise fail(owner, name, what, value)
    out = []
    for item in items:
        if not is_real(item) or not math.isfinite(float(item)):
            raise fail(owner, name, what, value)
        v = float(item)
        if (v <= low) if low_open else (v < low):
            raise fail(owner, name, what, value)
        out.append(v)
    return tuple(out)


def per_joint(owner: str, name: str, value: object, low: float = -math.inf, low_open: bool = False,
              unit: str = "") -> float | tuple[float, ...]:
    """A scalar ("every joint") or a tuple of per-joint finite reals, each >= / > ``low``."""
    if is_real(value):
        return real(owner, name, value, low, low_open=low_open, unit=unit)
    return real_tuple(owner, name, value, low=low, low_open=low_open)


def broadcast(owner: str, name: str, value: float | tuple[float, ...], size: int) -> np.ndarray:
    """``(size,)`` array of a :func:`per_joint` value; a tuple of the wrong length is a ``ValueError``."""
    if isinstance(value, tuple):
        if len(value) != size:
            raise fail(owner, name, f"a scalar or {size} values (one per joint)", value)
        return np.asarray(value, dtype=float)
    return np.full(size, float(value))


def check_plant(plant: object, fully_actuated: bool = False) -> int:
    """Validate a finalized MultibodyPlant with nq == nv >= 1 (and one actuator per dof); return n."""
    from pydrake.multibody.plant import MultibodyPlant

    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ValueError(f"plant: expected a finalized MultibodyPlant, received {plant!r}")
    n = plant.num_velocities()
    if plant.num_positions() != n or n == 0:
        raise ValueError(f"plant: expected nq == nv >= 1, received nq={plant.num_positions()}, nv={n}")
    if fully_actuated and plant.num_actuated_dofs() != n:
        raise ValueError(f"plant: expected a fully actuated plant ({n} actuators), received "
                         f"{plant.num_actuated_dofs()} actuators")
    return n


def plant_time_step(owner: str, name: str, value: object, period_s: float) -> float | None:
    """A true plant's time step [s]: None (the period), 0 (continuous) or a whole divisor of ``period_s``."""
    if value is None:
        return None
    step = real(owner, name, value, 0.0, unit="s")
    ratio = period_s / step if step > 0.0 else 1.0
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise fail(owner, name, f"None, 0 or a whole divisor of period_s = {period_s:g} s", value)
    return step
