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


def _check_plant(plant: object, fully_actuated: bool = False) -> int:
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


def _check_choice(owner: str, name: str, value: object, choices: tuple[str, ...]) -> None:
    """Raise ``ValueError("{owner}.{name}: expected one of {choices}, received {value!r}")`` unless value in choices."""
    if value not in choices:
        raise ValueError(f"{owner}.{name}: expected one of {choices}, received {value!r}")
