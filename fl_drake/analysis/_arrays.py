"""Validation of the float arrays the metrics take (shared by :mod:`.leaderboard` and :mod:`.tracking`)."""

from __future__ import annotations

import numpy as np


def fail_array(owner: str, name: str, expected: str, received: str) -> ValueError:
    """``ValueError("{owner}.{name}: expected {expected}, received {received}")``, ``received`` as given."""
    return ValueError(f"{owner}.{name}: expected {expected}, received {received}")


def float_array(owner: str, name: str, value: object, what: str, ndim: int | None = None) -> np.ndarray:
    """``value`` as a finite float array (of ``ndim`` dimensions unless None), else a ValueError naming ``name``."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        array = raw.astype(float)
    except (TypeError, ValueError):
        raise fail_array(owner, name, what, repr(value)) from None
    if ndim is not None and array.ndim != ndim:
        raise fail_array(owner, name, what, f"an array of shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise fail_array(owner, name, what, "an array with non-finite values")
    return array
