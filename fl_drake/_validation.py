"""Private validation helpers shared by the configuration dataclasses (ValueError naming owner.field)."""

from __future__ import annotations

import math

import numpy as np


def _positive(owner: str, name: str, value: object, allow_zero: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{owner}.{name}: expected a finite value {bound}, received {value!r}")
    return float(value)


def _positive_int(owner: str, name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{owner}.{name}: expected an int >= 1, received {value!r}")
    return int(value)
