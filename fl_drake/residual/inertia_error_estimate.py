"""The online estimate of the fully actuated pairing's inertia error ``ΔM̂`` (:class:`InertiaErrorEstimate`).

:class:`~fl_drake.residual.TorqueResidualTarget` keeps its state in the Context and pairs ``Y − ΔM̂ q̈``; the
learner adds ``ΔM̂ u`` to its prediction (:mod:`fl_drake.residual.residual_targets`, "The inertia error", for why
and what was measured).
"""

from __future__ import annotations

import math

import numpy as np

from fl_drake import _validation as v

__all__ = ["InertiaErrorEstimate"]


class InertiaErrorEstimate:
    """Forgetting ridge regression of a symmetric inertia error ``ΔM̂`` from second differences (module docstring).

    Each :meth:`update` with the pair ``(Y_j, a_j)`` of sample step j (consecutive steps; a gap restarts the
    differences, not the sums) forms ``d_y = Δ²Y``, ``d_a = Δ²a`` and the regressor ``A(d_a)`` (n × n(n+1)/2) with
    ``ΔM̂ d_a = A(d_a) θ``, θ the upper triangle of ``ΔM̂`` (row-major, ``i <= j``), and adds
    ``S_AA ← λ S_AA + AᵀA``, ``S_Ay ← λ S_Ay + Aᵀ d_y`` (``λ = exp(−Tc / memory_s)``); every ``solve_every`` updates
    ``θ = (S_AA + ρ 𝟙)⁻¹ S_Ay``, ``ρ = excitation² / (1 − λ)`` (the information of a window of steady excitation at
    that level), and the output ``ΔM̂`` is the symmetric matrix of θ with its negative eigenvalues clipped to 0.

    *Symmetric unknowns.* A transient excites few directions of ``d_a`` (the first correction of the GP at start-up
    excites one); symmetrising an unconstrained fit ``S_ya S_aa⁻¹`` there invents couplings (measured on the iiwa,
    seed 1: 5.1e-3 kg·m² on the wrist's diagonal against a true 1e-4, and the arm diverged 10 ms later); fitting
    the symmetric matrix itself does not.

    *Clipping.* ``M̂(q) + ΔM̂ ⪰ M̂(q)`` stays positive definite at every q; the directions left uncorrected are
    those where the nominal inertia is too large, whose loop gain ``M⁻¹ΔM`` lies in (−1, 0) (stable) while
    ``M̂ < 2M``; the learning loop's dangerous gains are the positive ones near 1 that a payload brings (measured:
    a guard that halved ``ΔM̂`` whenever ``M̂(q) + ΔM̂`` came near singular jumped ε by 8 N·m and the arm rang).

    *Memory.* Long against the excitation it needs (a transient of a few tens of ms): measured on a 2-kg payload, a
    0.2-s memory let ``ΔM̂`` fade back towards 0 within 1.6 s and the wrist rang again; two variants that keep the
    estimate without forgetting the sums (a ridge towards the estimate in use; recursive least squares with an
    information floor) converged to wrong values from the correlated transient.

    The GP's stored targets ``Y − ΔM̂ q̈`` were formed with the ``ΔM̂`` of their time: when ``ΔM̂`` has moved by
    more than :attr:`RESTART_CHANGE` since the last restart, :meth:`update` says so and the pairing flags its pair
    :data:`~fl_drake.residual.residual_targets.RESTART_AND_ADD`.

    *Jumps.* A change of the plant itself (a payload attached) is a step of ``Y`` that no acceleration explains; its
    two second differences would read as ``ΔM̂ ≈ M`` (measured, a 2-kg payload: 2.7 kg·m² on joint 2 against a true
    0.39, and the arm diverged). An innovation ``‖d_y − ΔM̂ d_a‖`` above :attr:`JUMP` times its running RMS (after
    :attr:`REARM` accepted differences) marks such a jump: that difference and the next are left out.

    State (a flat vector, :meth:`initial`): ``[count, last_step, updates, innovation mean square, hold-off,
    accepted since (re)arming, Y_{j-1}, Y_{j-2}, a_{j-1}, a_{j-2}, S_AA (m²), S_Ay (m), ΔM̂ (n²), ΔM̂ at the
    last restart (n²)]``, ``m = n(n+1)/2``.

    Parameters
    ----------
    n : int
        Joints.
    period_s : float
        Tc [s], > 0.
    memory_s : float
        Forgetting time constant [s], > 0.
    excitation : float
        Ridge level [rad/s²], > 0: the RMS second difference of q̈ below which ``ΔM̂`` stays near 0.
    solve_every : int
        Updates between solves, >= 1.
    """

    RESTART_CHANGE = 0.05
    """Relative change of ``ΔM̂`` (Frobenius) that restarts the GP's dataset (:meth:`update`)."""
    RESTART_FLOOR = 0.01
    """... and the change must exceed this fraction of ``‖M̂(q)‖_F`` (measured: without it the near-zero estimate of
    steady tracking moved by 5 % every 80-130 ms and restarted the GP's window before it filled)."""
    JUMP = 30.0
    """A second difference whose innovation ``‖d_y − ΔM̂ d_a‖`` exceeds this many times its running RMS is a jump
    of the regime itself (a payload attached), not a consequence of the acceleration: it and the next one are left
    out, and the detector re-arms after :attr:`REARM` accepted differences."""
    REARM = 50
    """Accepted differences before the detector is armed (at the start and after a jump)."""
    INNOVATION_MEMORY = 20
    """Differences of the running mean square of the innovation."""

    def __init__(self, n: int, period_s: float, memory_s: float, excitation: float, solve_every: int = 10) -> None:
        o = "InertiaErrorEstimate"
        self.n = v.integer(o, "n", n, 1)
        period = v.positive(o, "period_s", period_s, unit="s")
        memory = v.positive(o, "memory_s", memory_s, unit="s")
        excitation = v.positive(o, "excitation", excitation, unit="rad/s²")
        self.solve_every = v.integer(o, "solve_every", solve_every, 1)
        self.forget = math.exp(-period / memory)
        self.ridge = excitation**2 / (1.0 - self.forget)
        n2 = self.n * self.n
        self._rows, self._cols = np.triu_indices(self.n)
        m = self._m = self._rows.size
        self._off = self._rows != self._cols
        self._hist = slice(6, 6 + 4 * self.n)
        self._saa = slice(self._hist.stop, self._hist.stop + m * m)
        self._say = slice(self._saa.stop, self._saa.stop + m)
        self._theta = slice(self._say.stop, self._say.stop + n2)
        self._reference = slice(self._theta.stop, self._theta.stop + n2)
        self.size = self._reference.stop
        self._regressor = np.zeros((self.n, m))  # scratch: A(d_a), overwritten before every read

    def initial(self) -> np.ndarray:
        """The state of no data: no history, zero sums, ``ΔM̂ = 0``."""
        state = np.zeros(self.size)
        state[1] = -10.0
        return state

    def theta(self, state: np.ndarray) -> np.ndarray:
        """``(n, n)`` view of the output ``ΔM̂`` [kg·m² in generalized units]."""
        return state[self._theta].reshape(self.n, self.n)

    def restart(self, state: np.ndarray) -> None:
        """Forget the difference history (an invalid or missing sample); the sums and ``ΔM̂`` stay."""
        state[0] = 0.0

    def regressor(self, d_a: np.ndarray) -> np.ndarray:
        """``A(d_a)`` (n × m): ``ΔM̂ d_a = A(d_a) θ`` for θ the upper triangle of ``ΔM̂`` (a scratch array)."""
        a = self._regressor
        a[:] = 0.0
        index = np.arange(self._m)
        a[self._rows, index] = d_a[self._cols]
        a[self._cols[self._off], index[self._off]] = d_a[self._rows[self._off]]
        return a

    def update(self, state: np.ndarray, step: int, y: np.ndarray, a: np.ndarray,
               mass: np.ndarray | None = None) -> bool:
        """Add the pair ``(Y_j, a_j)`` of sample step ``step`` [N·m, rad/s²] (its own step index).

        ``mass`` (``M̂(q_j)``, optional) scales the unknowns: the regression is of ``Γ = D⁻¹ ΔM̂ D⁻¹``,
        ``D = diag(M̂)^{1/2}``, on ``D⁻¹ d_y = Γ D d_a`` (the ridge then acts on the *relative* inertia error, and
        the output is ``D Γ D`` with the D of the latest pair); None = ``D = 𝟙``.

        Returns
        -------
        bool
            True when ``ΔM̂`` moved by more than :attr:`RESTART_CHANGE` (relative, Frobenius) and more than
            :attr:`RESTART_FLOOR` ``‖M̂‖_F`` from its value at the last such event: the GP's earlier targets
            ``Y − ΔM̂ q̈`` no longer fit, its dataset should restart.
        """
        n, m = self.n, self._m
        moved = False
        hist = state[self._hist].reshape(4, n)  # Y_{j-1}, Y_{j-2}, a_{j-1}, a_{j-2}
        count = int(state[0]) if state[1] == step - 1 else 0
        scale = np.ones(n) if mass is None else np.sqrt(np.diag(mass))
        if count >= 2:
            d_y = (y - 2.0 * hist[0] + hist[1]) / scale
            d_a = (a - 2.0 * hist[2] + hist[3]) * scale
            gamma = self.theta(state) / np.outer(scale, scale)
            innovation = float(np.sum((d_y - gamma @ d_a) ** 2))
            ms, holdoff, accepted = state[3], state[4], state[5]
            jump = accepted >= self.REARM and innovation > self.JUMP**2 * ms
            if holdoff > 0 or jump:  # a regime jump: this difference and the next are not ΔM d_a
                state[4] = 0.0 if holdoff > 0 else 1.0
                state[5] = 0.0
                count = 1 if holdoff > 0 else count  # the difference after the second skip starts afresh
                hist[1], hist[3] = hist[0], hist[2]
                hist[0], hist[2] = y, a
                state[0], state[1] = min(count + 1, 2), step
                return False
            mu = 1.0 / self.INNOVATION_MEMORY
            state[3] = innovation if accepted == 0 else (1.0 - mu) * ms + mu * innovation
            state[5] = accepted + 1.0
            regressor = self.regressor(d_a)
            saa, say = state[self._saa].reshape(m, m), state[self._say]
            saa *= self.forget
            saa += regressor.T @ regressor
            say *= self.forget
            say += regressor.T @ d_y
            state[2] += 1.0
            if int(state[2]) % self.solve_every == 0:
                self.refresh(state, scale)
                theta, reference = state[self._theta], state[self._reference]
                floor = 0.0 if mass is None else self.RESTART_FLOOR * float(np.linalg.norm(mass))
                change = float(np.linalg.norm(theta - reference))
                moved = change > max(self.RESTART_CHANGE * float(np.linalg.norm(theta)), floor)
                if moved:
                    reference[:] = theta
        hist[1], hist[3] = hist[0], hist[2]
        hist[0], hist[2] = y, a
        state[0], state[1] = min(count + 1, 2), step
        return moved

    def refresh(self, state: np.ndarray, scale: np.ndarray | None = None) -> None:
        """``ΔM̂ = D Γ D`` from the sums: the ridge solution Γ as a symmetric matrix, negative eigenvalues clipped to
        0 (``scale`` = the diagonal of D, default ones; the ridge ``ρ ‖ΔM̂‖²_F`` is on ΔM̂ itself)."""
        n, m = self.n, self._m
        scale = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
        saa, say = state[self._saa].reshape(m, m), state[self._say]
        weights = (scale[self._rows] * scale[self._cols]) ** 2  # ρ ‖ΔM̂‖²_F = ρ Σ (D_i D_j Γ_ij)²
        upper = np.linalg.solve(saa + np.diag(self.ridge * weights), say)
        theta = np.zeros((n, n))
        theta[self._rows, self._cols] = upper
        theta[self._cols, self._rows] = upper
        values, vectors = np.linalg.eigh(theta)
        state[self._theta] = (scale[:, None] * ((vectors * np.maximum(values, 0.0)) @ vectors.T)
                              * scale[None, :]).ravel()
