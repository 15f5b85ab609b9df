"""Named explicit basis functions h(x) for :class:`~fl_drake.learning.basis_gp.BasisGaussianProcess` (private).

A basis is named (the name is what a saved GP stores) and maps ``(m, d)`` inputs to features ``(m, k)`` and their
Jacobian ``(m, k, d)``, both in original input units.

``"pendubot_passive"`` (d = 5, inputs z = (q1, q2, q̇1, q̇2, q̈_a) of ε_u, angles from hanging, q2 relative to
link 1, the shoulder actuated): the passive (elbow) row of a double pendulum with a constant elbow inertia ::

    a q̈_a + j2 q̈_u + h (cos q2 q̈_a + sin q2 q̇1²) + g2 sin(q1 + q2) + b2 q̇2 = 0

(a = j2 for a rigid double pendulum, j2 + a rotor term with a geared elbow motor). Any two such models -- the true
one and the nominal one -- predict q̈_u's that differ by a linear combination of the four features ::

    h(z) = (q̈_a, cos q2 q̈_a + sin q2 q̇1², sin(q1 + q2), q̇2)

so ε_u = q̈_u − q̈_u^pred is exactly h(z)ᵀβ for some β whatever the parameter error, and linear in h wherever the
trajectory goes. What the features do not hold (Coulomb friction, an unmodelled effect) is left to the GP part.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BASES", "basis_features"]


def _pendubot_passive(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Features (m, 4) and Jacobian (m, 4, 5) of the Pendubot's passive row (module docstring)."""
    q1, q2, v1, v2, a = X.T
    c2, s2, c12 = np.cos(q2), np.sin(q2), np.cos(q1 + q2)
    H = np.column_stack([a, c2 * a + s2 * v1 * v1, np.sin(q1 + q2), v2])
    J = np.zeros((X.shape[0], 4, 5))
    J[:, 0, 4] = 1.0
    J[:, 1, 1] = -s2 * a + c2 * v1 * v1
    J[:, 1, 2] = 2.0 * s2 * v1
    J[:, 1, 4] = c2
    J[:, 2, 0] = c12
    J[:, 2, 1] = c12
    J[:, 3, 3] = 1.0
    return H, J


BASES = {"pendubot_passive": (5, 4, _pendubot_passive)}
"""name → (input dimension, number of features, function X (m, d) → (features (m, k), Jacobian (m, k, d)))."""


def basis_features(name: str, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Features and Jacobian of the named basis at ``(m, d)`` inputs (the name checked by the caller)."""
    return BASES[name][2](X)
