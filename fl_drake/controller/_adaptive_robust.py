"""The robust modifications of the Slotine–Li law (private helpers of
:mod:`fl_drake.controller.adaptive_computed_torque`): the dead zone on ``s`` sized from the stated sensor, the
parameter box around the nominal θ̂₀, and the validation of optional bounds.

**Dead zone.** The controller's ``s_j = q̂̇_j − q̇_d,j + Λ_j (q̂_j − q_d,j)`` is a causal FIR of the measured
positions: with the velocity estimate ``q̂̇_k = Σ_i c_i q̂_{k−i}`` (newest first; the backward difference
``c = (1, −1)/Tc``) and ``q̂_k`` the newest sample, a position error ``n_{k−i}`` per sample reaches ``s_j`` through
the weights ``w_j = c + Λ_j e₀``. The encoder's rounding error is bounded, ``|n| ≤ Δ/2`` with
``Δ = 2π / 2**encoder_bits``, so it moves ``s_j`` by at most ``(Δ/2) ‖w_j‖₁`` (whatever its correlation); white
Gaussian noise of standard deviation σ (``noise_std``) moves it with the standard deviation ``σ ‖w_j‖₂``. The half
width of the dead zone is their worst case plus :data:`DEAD_ZONE_NOISE_SIGMAS` standard deviations::

    δ_j = (Δ/2) ‖c + Λ_j e₀‖₁ + 3 σ ‖c + Λ_j e₀‖₂        [rad/s]

(0 for an ideal sensor). On the iiwa at 1 ms with Λ = 10 1/s and the backward difference (‖w‖₁ = 2010 1/s,
‖w‖₂ = 1421 1/s): a 20-bit encoder gives δ = 6.0e-3 rad/s; a 16-bit one 9.6e-2 rad/s, and 7.6e-2 rad/s with the
7-sample slope the sensing rule picks there (‖c‖₁ = 1571 1/s).

**Box.** Each body's parameters are bounded around their nominal value in units of that body's own scale: mass
``m₀``, first moments ``m₀ ρ``, inertias ``m₀ ρ²``, with ``ρ² = tr(I_Bo) / (2 m₀)`` the body's radius of gyration
about its origin (a point mass at distance d has ρ = d); ``θ̂_j ∈ θ̂₀_j ± r · scale_j``, the mass and the three
diagonal inertias also ``≥ 0`` (a necessary condition of physical consistency).
"""

from __future__ import annotations

import math

import numpy as np

from fl_drake._validation import fail, is_real

DEAD_ZONE_NOISE_SIGMAS = 3.0
"""Standard deviations of the Gaussian position noise's effect on ``s`` inside the dead zone."""
_MASS, _INERTIA_DIAGONAL = 0, (4, 5, 6)


def optional_bounds(name: str, value: object) -> tuple[float, ...] | None:
    """None or a non-empty sequence of reals, NaN excluded (±inf allowed: an open side)."""
    what = "None or a sequence of numbers (not NaN; ±inf for no bound)"
    if value is None:
        return None
    if isinstance(value, str | bytes) or not isinstance(value, tuple | list | np.ndarray):
        raise fail("AdaptiveGains", name, what, value)
    items = list(np.asarray(value, dtype=object).reshape(-1))
    if not items or not all(is_real(v) and not math.isnan(float(v)) for v in items):
        raise fail("AdaptiveGains", name, what, value)
    return tuple(float(v) for v in items)


def sliding_dead_zone(sliding_gain: np.ndarray, quantization_step: float, noise_std: float,
                      velocity_weights: np.ndarray) -> np.ndarray:
    """``(n,)`` half widths δ_j [rad/s] of the dead zone on ``s`` (module docstring).

    Parameters
    ----------
    sliding_gain : numpy.ndarray
        ``(n,)`` Λ [1/s].
    quantization_step : float
        Δ [rad] (0: no quantisation).
    noise_std : float
        σ [rad] of the additive Gaussian position noise.
    velocity_weights : numpy.ndarray
        ``(H,)`` causal FIR weights of the velocity estimate [1/s], newest first.
    """
    weights = np.tile(np.asarray(velocity_weights, dtype=float), (len(sliding_gain), 1))
    weights[:, 0] += sliding_gain
    return (0.5 * quantization_step * np.abs(weights).sum(axis=1)
            + DEAD_ZONE_NOISE_SIGMAS * noise_std * np.linalg.norm(weights, axis=1))


def outside_dead_zone(s: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """``s_Δ = s − clip(s, −δ, δ)``: 0 inside the band, the excess outside (continuous in s)."""
    return s - np.clip(s, -half_width, half_width)


def body_scales(theta0: np.ndarray) -> np.ndarray:
    """``(10 b,)`` the scale of every parameter: ``m₀``, ``m₀ ρ`` (first moments), ``m₀ ρ²`` (inertias).

    Parameters
    ----------
    theta0 : numpy.ndarray
        ``(10 b,)`` nominal θ in :class:`~fl_drake.inertial_regressor.InertialRegressor` order (a body whose
        nominal mass is 0 gets the scale 0: its box is the point θ̂₀).
    """
    blocks = np.asarray(theta0, dtype=float).reshape(-1, 10)
    mass = blocks[:, _MASS]
    trace = np.maximum(blocks[:, 4:7].sum(axis=1), 0.0)
    rho = np.sqrt(np.divide(trace, 2.0 * mass, out=np.zeros_like(mass), where=mass > 0.0))  # massless: scale 0
    scale = np.empty_like(blocks)
    scale[:, 0] = mass
    scale[:, 1:4] = (mass * rho)[:, None]
    scale[:, 4:10] = (mass * rho**2)[:, None]
    return scale.reshape(-1)


def projection_box(theta0: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of the box ``θ̂₀ ± r · scale`` with masses and diagonal inertias ``≥ 0`` (module docstring).

    Parameters
    ----------
    theta0 : numpy.ndarray
        ``(10 b,)`` nominal θ [kg, kg·m, kg·m²].
    radius : float
        r (dimensionless), >= 0.
    """
    theta0 = np.asarray(theta0, dtype=float)
    half = radius * body_scales(theta0)
    lower, upper = theta0 - half, theta0 + half
    nonnegative = np.zeros((theta0.size // 10, 10), dtype=bool)
    nonnegative[:, [_MASS, *_INERTIA_DIAGONAL]] = True
    lower = np.where(nonnegative.reshape(-1), np.maximum(lower, 0.0), lower)
    return lower, upper
