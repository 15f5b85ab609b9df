"""The desired motion of the fully actuated task: :class:`SinusoidalTrajectoryConfig` (numpy only).

Joint ``i`` follows ``q_d,i(t) = c_i - A_i cos(m_i ω0 t)`` with ``ω0 = 2π / base_period_s`` and integer harmonics
``m_i >= 1``. Every joint therefore repeats after ``base_period_s`` (the *common period*, so "the last period" of a
run is well defined) and starts at rest (``q̇_d(0) = 0``) at ``c - A``: a plant started at the trajectory's initial
point needs no transient. A joint with ``A_i = 0`` stays at ``c_i``. The controller's source of it is
:class:`~fl_drake.controller.SinusoidalTrajectory`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SinusoidalTrajectoryConfig", "checked_trajectory"]


def _float_tuple(name: str, values: object) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in np.asarray(values, dtype=float).reshape(-1))
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"SinusoidalTrajectoryConfig.{name}: expected a sequence of floats, received {values!r}"
        ) from err
    if not out or not all(math.isfinite(v) for v in out):
        raise ValueError(f"SinusoidalTrajectoryConfig.{name}: expected non-empty finite values, received {values!r}")
    return out


@dataclass(frozen=True)
class SinusoidalTrajectoryConfig:
    """Centre, amplitude and harmonic of each joint's sinusoid, and the common period.

    Parameters
    ----------
    center : tuple[float, ...]
        ``(n,)`` centre posture ``c`` [rad].
    amplitude : tuple[float, ...]
        ``(n,)`` amplitudes ``A >= 0`` [rad].
    harmonic : tuple[int, ...]
        ``(n,)`` integer multiples ``m >= 1`` of the base frequency.
    base_period_s : float
        Common period ``T = 2π / ω0`` [s], > 0.
    """

    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    harmonic: tuple[int, ...]
    base_period_s: float = 4.0

    def __post_init__(self) -> None:
        center = _float_tuple("center", self.center)
        amplitude = _float_tuple("amplitude", self.amplitude)
        harmonic_f = _float_tuple("harmonic", self.harmonic)
        n = len(center)
        for name, values in (("amplitude", amplitude), ("harmonic", harmonic_f)):
            if len(values) != n:
                raise ValueError(
                    f"SinusoidalTrajectoryConfig.{name}: expected {n} values (as many as center), "
                    f"received {len(values)}"
                )
        if any(a < 0.0 for a in amplitude):
            raise ValueError(f"SinusoidalTrajectoryConfig.amplitude: expected values >= 0, received {amplitude}")
        if any(m < 1.0 or m != round(m) for m in harmonic_f):
            raise ValueError(f"SinusoidalTrajectoryConfig.harmonic: expected integers >= 1, received {self.harmonic}")
        period = self.base_period_s
        if isinstance(period, bool) or not isinstance(period, int | float) or not math.isfinite(period) or period <= 0:
            raise ValueError(
                f"SinusoidalTrajectoryConfig.base_period_s: expected a finite value > 0 [s], received {period!r}"
            )
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "harmonic", tuple(int(m) for m in harmonic_f))
        object.__setattr__(self, "base_period_s", float(period))

    @classmethod
    def iiwa_default(cls) -> SinusoidalTrajectoryConfig:
        """The iiwa 7 tracking task of the experiments: joints 1-6 move, joint 7 rests.

        Centre ``c = (0, 0.7, 0, -1.2, 0, 0.6, 0)`` rad: shoulder pitched forward and elbow bent, so gravity loads
        joints 2 and 4 (nominal gravity torques there ≈ 38 and -14 N·m, against ≈ 0 in the upright pose).
        Amplitudes ``A = (0.6, 0.4, 0.3, 0.5, 0.5, 0.4, 0)`` rad, harmonics ``m = (1, 1, 2, 1, 2, 2, 1)`` of a 4 s
        base period (ω0 = π/2 rad/s). Peak speeds ``A m ω0`` = (0.94, 0.63, 0.94, 0.79, 1.57, 1.26, 0) rad/s stay
        below 60 % of the velocity limits (1.71, 1.71, 1.75, 2.27, 2.44, 3.14, 3.14); positions stay at least 0.39 rad
        inside the limits (±2.97 / ±2.09 rad); peak accelerations ``A (m ω0)²`` reach 4.9 rad/s² (joint 5).
        """
        return cls(
            center=(0.0, 0.7, 0.0, -1.2, 0.0, 0.6, 0.0),
            amplitude=(0.6, 0.4, 0.3, 0.5, 0.5, 0.4, 0.0),
            harmonic=(1, 1, 2, 1, 2, 2, 1),
            base_period_s=4.0,
        )

    @property
    def num_joints(self) -> int:
        """n."""
        return len(self.center)

    @property
    def angular_frequencies(self) -> np.ndarray:
        """``(n,)`` angular frequencies ``m ω0`` [rad/s]."""
        return 2.0 * math.pi / self.base_period_s * np.asarray(self.harmonic, dtype=float)

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position, velocity and acceleration at time(s) ``t`` [s].

        Parameters
        ----------
        t : float or numpy.ndarray
            Scalar or ``(m,)`` times [s].

        Returns
        -------
        tuple of numpy.ndarray
            ``(q_d, q̇_d, q̈_d)``, each ``(n,)`` for a scalar ``t`` or ``(m, n)`` [rad, rad/s, rad/s²].
        """
        c, a, w = np.asarray(self.center), np.asarray(self.amplitude), self.angular_frequencies
        phase = np.multiply.outer(np.asarray(t, dtype=float), w)
        cos, sin = np.cos(phase), np.sin(phase)
        return c - a * cos, a * w * sin, a * w * w * cos

    def ranges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Peak-to-peak range of ``q_d``, ``q̇_d`` and ``q̈_d`` per joint: ``2A``, ``2Amω0``, ``2A(mω0)²``."""
        a, w = np.asarray(self.amplitude), self.angular_frequencies
        return 2.0 * a, 2.0 * a * w, 2.0 * a * w * w


def checked_trajectory(config: object) -> SinusoidalTrajectoryConfig:
    """``config`` itself if it is a :class:`SinusoidalTrajectoryConfig`, else a ValueError naming it."""
    if not isinstance(config, SinusoidalTrajectoryConfig):
        raise ValueError(f"config: expected a SinusoidalTrajectoryConfig, received {type(config).__name__}")
    return config
