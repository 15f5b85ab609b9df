"""Gaussian torque pulses of :class:`~fl_drake.config.Disturbances` (internal module of :mod:`fl_drake.config`).

:class:`TorquePulse` and :func:`random_torque_pulses` are public as ``fl_drake.config.disturbances.TorquePulse`` /
``random_torque_pulses`` (and ``fl_drake.config``); see :mod:`fl_drake.config.disturbances` for how the pulses relate
to the DFKI robustness benchmark's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from fl_drake import _validation as v

__all__ = ["TorquePulse", "random_torque_pulses"]


@dataclass(frozen=True)
class TorquePulse:
    """One Gaussian torque pulse ``a exp(−(t − μ)² / (2σ²))`` on one joint.

    Attributes
    ----------
    joint : int
        Generalized-velocity index of the joint (>= 0).
    time_s : float
        Centre μ [s], finite.
    width_s : float
        Standard deviation σ of the Gaussian [s], > 0 (DFKI's "sigma"; the benchmark draws it in [0.05, 0.1] s).
    amplitude : float
        Peak generalized force a [N·m], finite, either sign.
    """

    joint: int
    time_s: float
    width_s: float
    amplitude: float

    def __post_init__(self) -> None:
        owner = type(self).__name__
        object.__setattr__(self, "joint", v.integer(owner, "joint", self.joint, 0))
        object.__setattr__(self, "time_s", v.real(owner, "time_s", self.time_s, unit="s"))
        object.__setattr__(self, "width_s", v.positive(owner, "width_s", self.width_s, unit="s"))
        object.__setattr__(self, "amplitude", v.real(owner, "amplitude", self.amplitude, unit="N·m"))

    def value(self, time: float | np.ndarray) -> float | np.ndarray:
        """The pulse's generalized force at ``time`` [s] (scalar or array) [N·m].

        Parameters
        ----------
        time : float or numpy.ndarray
            Time(s) [s].
        """
        return self.amplitude * np.exp(-((np.asarray(time, dtype=float) - self.time_s) ** 2)
                                       / (2.0 * self.width_s**2))

    def as_dict(self) -> dict[str, float | int]:
        """The pulse as a plain dict (JSON)."""
        return asdict(self)


def random_torque_pulses(seed: int | np.random.Generator, num_joints: int = 2, per_joint: int = 3,
                         duration_s: float = 10.0, min_separation_s: float = 1.0,
                         width_range_s: tuple[float, float] = (0.05, 0.1),
                         amplitude_range: tuple[float, float] = (0.5, 5.0),
                         joints: tuple[int, ...] | None = None) -> tuple[TorquePulse, ...]:
    """Random pulses drawn as the DFKI robustness-v2 benchmark draws them (its defaults are the defaults here).

    ``N = num_joints · per_joint`` centres: the first at ``d + U·w``, each next one ``d + U·w`` after the previous,
    with ``d = min_separation_s`` and ``w = (duration_s − (N + 1) d) / N``; they are shuffled and dealt ``per_joint``
    to each joint. Widths σ are uniform in ``width_range_s``; amplitudes have a uniform magnitude in
    ``amplitude_range`` and a random sign.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        Seed (>= 0) or generator of the draw.
    num_joints : int
        Joints that receive pulses (>= 1), indices ``0 .. num_joints − 1`` unless ``joints`` is given.
    per_joint : int
        Pulses per joint (>= 1).
    duration_s : float
        Length of the run [s] (> (N + 1) · min_separation_s).
    min_separation_s : float
        Smallest distance between consecutive centres [s] (>= 0).
    width_range_s : tuple of float
        (low, high) of σ [s], 0 < low <= high.
    amplitude_range : tuple of float
        (low, high) of |a| [N·m], 0 <= low <= high.
    joints : tuple of int, optional
        Keep only the pulses of these joints (e.g. ``(0,)``: DFKI's pendubot, whose elbow pulses have no effect).

    Returns
    -------
    tuple of TorquePulse
        Sorted by time.
    """
    owner = "random_torque_pulses"
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(v.integer(owner, "seed", seed, 0))
    num_joints = v.integer(owner, "num_joints", num_joints, 1)
    per_joint = v.integer(owner, "per_joint", per_joint, 1)
    separation = v.positive(owner, "min_separation_s", min_separation_s, allow_zero=True, unit="s")
    count = num_joints * per_joint
    duration = v.real(owner, "duration_s", duration_s, (count + 1) * separation, low_open=True, unit="s")
    widths = v.real_tuple(owner, "width_range_s", width_range_s, size=2, low=0.0, low_open=True)
    amplitudes = v.real_tuple(owner, "amplitude_range", amplitude_range, size=2, low=0.0)
    for name, pair in (("width_range_s", widths), ("amplitude_range", amplitudes)):
        if pair[0] > pair[1]:
            raise v.fail(owner, name, "a pair (low, high) with low <= high", pair)
    wiggle = (duration - (count + 1) * separation) / count
    centres = np.cumsum(separation + rng.random(count) * wiggle)
    rng.shuffle(centres)
    sigma = widths[0] + rng.random(count) * (widths[1] - widths[0])
    magnitude = amplitudes[0] + rng.random(count) * (amplitudes[1] - amplitudes[0])
    sign = np.where(rng.random(count) < 0.5, -1.0, 1.0)
    pulses = [TorquePulse(i // per_joint, float(centres[i]), float(sigma[i]), float(sign[i] * magnitude[i]))
              for i in range(count)]
    if joints is not None:
        keep = {v.integer(owner, "joints", j, 0) for j in v.instance(owner, "joints", joints, (tuple, list))}
        pulses = [p for p in pulses if p.joint in keep]
    return tuple(sorted(pulses, key=lambda p: p.time_s))
