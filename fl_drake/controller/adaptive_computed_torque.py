"""Slotine–Li adaptive computed torque: ``τ = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s`` with ``θ̂̇ = −Γ Yᵀ s`` (robustified).

With ``e = q − q_d``: reference velocity ``q̇_r = q̇_d − Λ e``, reference acceleration ``q̈_r = q̈_d − Λ ė``, sliding
variable ``s = q̇ − q̇_r = ė + Λ e``. ``Y`` is the regressor of :class:`fl_drake.inertial_regressor.InertialRegressor`
(``Y θ = M q̈_r + C(q, q̇) q̇_r + g``, ``C`` from the Christoffel symbols, so ``Ṁ − 2C`` is skew). With the
Lyapunov function ``V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃`` the law gives ``V̇ = −sᵀ K_D s ≤ 0`` (Slotine & Li, IJRR 1987):
``s → 0`` hence ``e → 0`` for any constant true θ, without a correct nominal model and without acceleration
measurements. ``θ̂`` need not converge to the true θ (only along persistently excited directions).

Robust modifications (Ioannou & Sun, *Robust Adaptive Control*, ch. 8; Slotine & Li, *Applied Nonlinear
Control*, 8.5), on by default (except σ) because a measured robot has quantised positions and unmodeled friction,
under which the plain law drifts: a 20-bit encoder with the iiwa's friction drove link 7's ``I_zz`` from 6e-4 to
2.6e3 kg·m² in 0.5 s (final RMS error 2 rad). (a) A dead zone: the adaptation sees ``s_Δ = s − clip(s, −δ, δ)``
per joint, ``δ`` the band the stated sensor's error alone can put ``s`` in (:mod:`fl_drake.controller._adaptive_robust`;
0 for an ideal sensor). (b) σ-modification (optional, ``leakage``): ``− σ (θ̂ − θ̂₀)``. (c) Projection onto a box
around the nominal θ̂₀ in each body's own scale, masses and diagonal inertias >= 0 (``projection_radius``),
intersected with optional explicit bounds. The dead zone stops the adaptation where ``s`` may be sensor error
only, and the projection keeps θ̂ bounded whatever unmodeled forces do (the errors then stay bounded instead of
tending to 0). The velocity in ``s`` is the one the learned controller uses (the tracking builder gives both the
same estimator and tells this law its weights and the stated sensor). Which one does the work (the default gains,
seed 0, 20 s, final-period RMS over joints 1-6): without the box the law still diverges with the 20-bit encoder +
friction (1.9 rad) and after the 2-kg payload (1.9 rad); with the box and no dead zone it tracks the former to
1.2e-4 rad, 1.9e-4 rad with the dead zone (whose band, δ/Λ ≈ 1.5e-4 rad, is the error floor it leaves).

Discrete time (period ``Tc``): ``θ̂_{k+1} = Π(θ̂_k − Tc Γ Y_kᵀ s_Δ,k − Tc σ (θ̂_k − θ̂₀))``, ``Y_k`` and ``s_k``
from the inputs at ``t_k`` (those that produced the torque ``τ_k``), ``Π`` the clip onto the box (a projection:
with a diagonal Γ it does not increase ``V``). ``θ̂`` is discrete state, advanced by a periodic
*unrestricted*-update event: a discrete MultibodyPlant steps in the unrestricted phase, before the discrete updates
of the same tick, so an unrestricted update reads the state ``q_k`` that acted with ``τ_k`` (a discrete update would
pair ``q_{k+1}`` with ``q_d(t_k)``). ``τ`` is a direct-feedthrough function of the inputs and ``θ̂_k``; ``Y`` is
computed once per tick (a cache entry shared by the output and the update), ≈ 0.17 ms for the iiwa 7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

from fl_drake._validation import boolean, broadcast, check_plant, fail, instance, per_joint, positive
from fl_drake.config.sensing import SensingConfig
from fl_drake.controller._adaptive_robust import optional_bounds, outside_dead_zone, projection_box, sliding_dead_zone
from fl_drake.controller.feedback_linearization import actuation_permutation, effort_limits, saturate_into
from fl_drake.inertial_regressor import InertialRegressor
from fl_drake.residual.finite_difference import check_velocity_weights

__all__ = ["AdaptiveComputedTorqueController", "AdaptiveGains"]


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of :class:`AdaptiveComputedTorqueController` (all diagonal).

    Structure of the defaults: with a perfect model the closed loop is ``(d/dt + Λ) e = s`` and
    ``M ṡ + (C + K_D) s = 0``; ``K_D = Λ · diag M̂(q_0)`` (``kd=None``) gives each joint ``K_D,j / M_jj = Λ``, so
    were ``M`` diagonal both poles sit at −Λ (``Λ = 10 1/s`` would be the double pole at −10 rad/s of the FL's
    ``K_P = 100 1/s²``, ``K_D = 20 1/s``). For the iiwa at the task centre ``K_D ≈ Λ · (1.84, 2.38, 0.50, 0.54,
    0.012, 0.0087, 0.0005) kg·m²``; the coupled eigenvalues of ``M⁻¹ K_D`` there are Λ · (0.5-10.7).

    **The one gain set** ``Γ = 3`` (SI, every parameter), ``Λ = 40 1/s`` was chosen on a training scenario by the
    grid of ``benchmarks/bench_adaptive_gains.py`` (``docs/results/bench_adaptive_gains.json``): ideal sensing, the
    default task, mismatch 0.2, seed 0, 20 s at 1 kHz, the robust modifications at their defaults; the score is the
    min over joints 1-6 of nominal / adaptive (final-period RMS). Min (median) of the grid::

        Γ    Λ [1/s]: 5            10           20           40           80
        0.1            7.1 (25)     16 (63)      43 (108)     116 (237)    2.5 (32)
        0.3            9.2 (25)     33 (86)      84 (289)     203 (553)    2.4 (26)
        1              13 (35)      36 (94)      129 (303)    419 (884)    2.3 (24)
        3              11 (32)      34 (72)      161 (252)    491 (819)    2.2 (18)
        10             21 (58)      41 (85)      77 (148)     178 (525)    2.2 (18)

    Λ = 80 saturates the actuators a quarter of the time; Γ = 10 still converges (inside the projection box; the
    earlier, unprojected law with Λ = 10 diverged within a second at Γ = 5 on this task, measured with the plant
    state as estimate: the sampled adaptation loop's gain grows with ``Tc Γ |Y|²``). The set is used
    unchanged in every scenario. Note that Λ = 40 is a 4× stiffer feedback than the FL controllers' (poles at −10):
    part of what this baseline gains over nominal, learned and oracle FL is that bandwidth, not the adaptation (with
    Λ = 10 the best min on the training scenario is 41, at Γ = 10; 36 at Γ = 1).

    Parameters
    ----------
    sliding_gain : float or tuple[float, ...]
        Λ [1/s], > 0, per joint or scalar.
    kd : float or tuple[float, ...] or None
        K_D [N·m·s/rad], > 0, per joint or scalar; None: ``Λ_j · M̂_jj(q_0)`` with ``q_0`` the positions held in
        the controller's nominal context (the FL ``pd`` baseline uses the same ``diag M̂(q_0)``).
    gamma : float or tuple[float, ...]
        Γ, >= 0 (0 freezes θ̂), scalar or one value per parameter (θ order of
        :class:`~fl_drake.inertial_regressor.InertialRegressor`). Units: ``θ̂̇_j = −Γ_j (Yᵀ s)_j`` with
        ``(Yᵀ s)_j`` in [W / unit of θ_j], so ``Γ_j`` is in [(unit of θ_j)² / J]: kg²/J for masses, kg²·m²/J for the
        first moments, kg²·m⁴/J for the inertias; a scalar applies the same SI number to all.
    theta_lower, theta_upper : tuple[float, ...] or None
        Optional box bounds on θ̂ (one value per parameter, ±inf for an open side) [kg, kg·m, kg·m²]; θ̂ is clipped
        onto them after every step (projection), together with the box of ``projection_radius``. None: unbounded.
    dead_zone : float or tuple[float, ...] or None
        Half width δ of the dead zone on ``s`` [rad/s], >= 0, per joint or scalar: the adaptation sees
        ``s − clip(s, −δ, δ)``. None: sized from the sensor the controller is told about (its ``sensing`` and
        ``velocity_weights``; :mod:`fl_drake.controller._adaptive_robust`), 0 for an ideal sensor.
    leakage : float
        σ [1/s], >= 0: the σ-modification ``− σ (θ̂ − θ̂₀)`` of ``θ̂̇`` (leakage toward the nominal θ̂₀, time
        constant 1/σ; 0 turns it off). ``Tc σ`` must be < 1.
    projection_radius : float or None
        r (dimensionless), >= 0: θ̂ is kept in the box ``θ̂₀ ± r · scale`` (each body's own scale: mass, mass ×
        radius of gyration, mass × radius²; masses and diagonal inertias also >= 0). None: no box. The default 1 was
        set a priori (each body's parameters known to within their own scale: 5× the 20 % mismatch of the
        experiments), not tuned; a change beyond it is only partly learned -- the 2-kg payload on the iiwa's
        0.4-kg link 7 lies outside it (final-period RMS of joint 6 0.027 rad with r = 1, 5e-5 rad with r = 5).
    """

    sliding_gain: float | tuple[float, ...] = 40.0
    kd: float | tuple[float, ...] | None = None
    gamma: float | tuple[float, ...] = 3.0
    theta_lower: tuple[float, ...] | None = None
    theta_upper: tuple[float, ...] | None = None
    dead_zone: float | tuple[float, ...] | None = None
    leakage: float = 0.0
    projection_radius: float | None = 1.0

    def __post_init__(self) -> None:
        owner = "AdaptiveGains"
        object.__setattr__(self, "sliding_gain", per_joint(owner, "sliding_gain", self.sliding_gain, 0.0, True, "1/s"))
        if self.kd is not None:
            object.__setattr__(self, "kd", per_joint(owner, "kd", self.kd, 0.0, True, "N·m·s/rad"))
        object.__setattr__(self, "gamma", per_joint(owner, "gamma", self.gamma, 0.0, False))
        lower = optional_bounds("theta_lower", self.theta_lower)
        upper = optional_bounds("theta_upper", self.theta_upper)
        if lower is not None and upper is not None:
            if len(lower) != len(upper):
                raise fail(owner, "theta_upper", f"{len(lower)} values (as many as theta_lower)", self.theta_upper)
            if any(lo > hi for lo, hi in zip(lower, upper, strict=True)):
                raise fail(owner, "theta_upper", "values >= theta_lower", self.theta_upper)
        object.__setattr__(self, "theta_lower", lower)
        object.__setattr__(self, "theta_upper", upper)
        if self.dead_zone is not None:
            object.__setattr__(self, "dead_zone", per_joint(owner, "dead_zone", self.dead_zone, 0.0, False, "rad/s"))
        object.__setattr__(self, "leakage", positive(owner, "leakage", self.leakage, allow_zero=True, unit="1/s"))
        if self.projection_radius is not None:
            object.__setattr__(self, "projection_radius", positive(owner, "projection_radius",
                                                                   self.projection_radius, allow_zero=True))

    def as_arrays(self, num_joints: int, num_parameters: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray,
                                                                        np.ndarray, np.ndarray]:
        """``(Λ (n,), K_D (n,) or None, Γ (P,), lower (P,), upper (P,))``, scalars broadcast, absent bounds ∓inf.

        Parameters
        ----------
        num_joints : int
            n.
        num_parameters : int
            P = 10 b.

        Raises
        ------
        ValueError
            If a tuple has the wrong length.
        """
        owner = "AdaptiveGains"
        sliding = broadcast(owner, "sliding_gain", self.sliding_gain, num_joints)
        kd = None if self.kd is None else broadcast(owner, "kd", self.kd, num_joints)
        if isinstance(self.gamma, tuple) and len(self.gamma) != num_parameters:
            raise fail(owner, "gamma", f"a scalar or {num_parameters} values (one per parameter)", self.gamma)
        gamma = np.broadcast_to(np.asarray(self.gamma, dtype=float), (num_parameters,)).copy()
        bounds = []
        for name, value, default in (("theta_lower", self.theta_lower, -np.inf),
                                     ("theta_upper", self.theta_upper, np.inf)):
            if value is not None and len(value) != num_parameters:
                raise fail(owner, name, f"None or {num_parameters} values (one per parameter)", value)
            bounds.append(np.full(num_parameters, default) if value is None else np.asarray(value, dtype=float))
        return sliding, kd, gamma, bounds[0], bounds[1]


class AdaptiveComputedTorqueController(LeafSystem):
    """Slotine–Li adaptive computed-torque controller of a fully actuated, fixed-base robot (see the module).

    Ports
    -----
    input ``estimated_state`` : (2n,)
        ``(q, q̇)`` [rad, rad/s].
    input ``desired_state`` : (3n,)
        ``(q_d, q̇_d, q̈_d)`` [rad, rad/s, rad/s²].
    output ``actuation`` : (n,)
        ``τ = Y θ̂ − K_D s`` in actuator order, clipped at ``±effort_limit`` [N·m].
    output ``generalized_force`` : (n,)
        The same saturated τ in generalized-velocity order [N·m].
    output ``saturated`` : (1,)
        1.0 if any joint was clipped at this evaluation, else 0.0.
    output ``parameter_estimate`` : (10 b,)
        θ̂ (discrete state) [kg, kg·m, kg·m²], θ order of :class:`~fl_drake.inertial_regressor.InertialRegressor`.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant: fully actuated, actuation matrix a permutation, no floating base.
    plant_context : Context, optional
        Context of ``plant``: the initial θ̂ is its θ, and its positions are ``q_0`` of the default K_D. Not
        kept (nothing else of it is used). Default: the plant's default context.
    gains : AdaptiveGains, optional
        ``AdaptiveGains()`` by default.
    period_s : float
        Adaptation period ``Tc`` [s], > 0 (keyword only; the control period of the loop).
    saturate : bool
        Clip the actuation at the actuators' effort limits (non-positive or infinite limits mean unlimited).
    sensing : SensingConfig, optional
        The stated position sensor (keyword): sizes the dead zone when ``gains.dead_zone`` is None. None: ideal.
    velocity_weights : array_like, optional
        Causal FIR weights [1/s], newest first, of the velocity in ``estimated_state`` (keyword; the estimator's,
        :meth:`fl_drake.config.SensingConfig.controller_velocity_weights`); None: the backward difference.

    Notes
    -----
    Performance cache: the regressor's plant context is scratch space (see
    :class:`~fl_drake.inertial_regressor.InertialRegressor`); all memory of the controller is θ̂ in the Context.
    The adaptation keeps running while the actuation saturates (no anti-windup): ``s`` then also reflects the
    clipped torque, which θ̂ tries to explain; the projection box (default) keeps θ̂ bounded meanwhile.
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None,
                 gains: AdaptiveGains | None = None, *, period_s: float, saturate: bool = True,
                 sensing: SensingConfig | None = None, velocity_weights: np.ndarray | None = None) -> None:
        super().__init__()
        n = check_plant(plant, fully_actuated=True)
        B = actuation_permutation(plant).T  # τ = B @ actuation
        gains = AdaptiveGains() if gains is None else instance("AdaptiveComputedTorqueController", "gains", gains,
                                                                AdaptiveGains)
        self._period = positive("AdaptiveComputedTorqueController", "period_s", period_s, unit="s")
        saturate = boolean("AdaptiveComputedTorqueController", "saturate", saturate)
        sensing = SensingConfig() if sensing is None else instance("AdaptiveComputedTorqueController", "sensing",
                                                                   sensing, SensingConfig)
        velocity_weights = check_velocity_weights("AdaptiveComputedTorqueController", velocity_weights, self._period)
        if plant_context is None:
            plant_context = plant.CreateDefaultContext()
        else:
            try:
                plant.ValidateContext(plant_context)
            except (RuntimeError, TypeError):
                raise ValueError(f"plant_context: expected a Context of plant or None, "
                                 f"received {plant_context!r}") from None
        self._regressor = InertialRegressor(plant)
        theta0 = self._regressor.theta(plant_context)
        p = self._regressor.num_parameters
        self._sliding, kd, self._gamma, self._lower, self._upper = gains.as_arrays(n, p)
        if gains.projection_radius is not None:
            box = projection_box(theta0, gains.projection_radius)
            self._lower, self._upper = np.maximum(self._lower, box[0]), np.minimum(self._upper, box[1])
        if gains.dead_zone is None:
            self._dead_zone = sliding_dead_zone(self._sliding, sensing.quantization_step, sensing.noise_std,
                                                velocity_weights)
        else:
            self._dead_zone = broadcast("AdaptiveGains", "dead_zone", gains.dead_zone, n)
        if gains.leakage * self._period >= 1.0:
            raise fail("AdaptiveGains", "leakage", f"< 1/period_s = {1.0 / self._period:g} 1/s", gains.leakage)
        self._theta0 = theta0.copy()
        if not np.all((self._lower <= theta0) & (theta0 <= self._upper)):
            outside = [name for name, inside in zip(self._regressor.parameter_names,
                                                    (self._lower <= theta0) & (theta0 <= self._upper), strict=True)
                       if not inside]
            raise ValueError(f"gains: expected theta bounds that contain the initial estimate, received bounds that "
                             f"exclude {outside}")
        if kd is None:
            kd = self._sliding * np.diag(plant.CalcMassMatrix(plant_context))
        self._kd = kd
        self._gains, self._n, self._p, self._saturate = gains, n, p, bool(saturate)
        self._dof_of_actuator = np.argmax(B, axis=0)  # actuation[a] = tau[dof_of_actuator[a]]
        self._actuator_of_dof = np.argmax(B, axis=1)  # tau[j] = actuation[actuator_of_dof[j]]
        self._limit = effort_limits(plant)  # actuator order

        self._theta_index = self.DeclareDiscreteState(theta0)
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 3 * n)
        self._regressor_cache = self.DeclareCacheEntry(
            "regressor Y and sliding variable s of the current inputs",
            ValueProducer(allocate=AbstractValue.Make(np.zeros((n, p + 1))).Clone, calc=self._calc_regressor),
            {self._estimated_state.ticket(), self._desired_state.ticket()},
        )
        self._tau_cache = self.DeclareCacheEntry(
            "saturated actuation and saturation flag",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(n + 1)).Clone, calc=self._calc_tau),
            {self._regressor_cache.ticket(), self.discrete_state_ticket(self._theta_index)},
        )
        tau_ticket = {self._tau_cache.ticket()}
        self._actuation = self.DeclareVectorOutputPort("actuation", n, self._calc_actuation,
                                                       prerequisites_of_calc=tau_ticket)
        self._generalized_force = self.DeclareVectorOutputPort("generalized_force", n, self._calc_generalized_force,
                                                               prerequisites_of_calc=tau_ticket)
        self._saturated = self.DeclareVectorOutputPort("saturated", 1, self._calc_saturated,
                                                       prerequisites_of_calc=tau_ticket)
        self._parameter_estimate = self.DeclareStateOutputPort("parameter_estimate", self._theta_index)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._adapt)

    # ------------------------------------------------------------------ properties and ports
    @property
    def gains(self) -> AdaptiveGains:
        """The gains."""
        return self._gains

    @property
    def period_s(self) -> float:
        """Adaptation period ``Tc`` [s]."""
        return self._period

    @property
    def regressor(self) -> InertialRegressor:
        """The parametrisation of θ̂ (names, order)."""
        return self._regressor

    @property
    def dead_zone(self) -> np.ndarray:
        """``(n,)`` half widths δ of the dead zone on ``s`` in use [rad/s] (sized from the sensor when
        ``gains.dead_zone`` is None)."""
        return self._dead_zone.copy()

    @property
    def theta_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``((10 b,), (10 b,))`` the box θ̂ is projected onto (``theta_lower/upper`` ∩ the projection box; ∓inf
        for an open side) [kg, kg·m, kg·m²]."""
        return self._lower.copy(), self._upper.copy()

    @property
    def kd(self) -> np.ndarray:
        """``(n,)`` K_D in use [N·m·s/rad] (resolved from ``diag M̂(q_0)`` when ``gains.kd`` is None)."""
        return self._kd.copy()

    @property
    def effort_limits(self) -> np.ndarray:
        """``(n,)`` effort limits in actuator order [N·m] (inf = unlimited)."""
        return self._limit.copy()

    def get_estimated_state_input_port(self):
        """Input port ``estimated_state`` (2n)."""
        return self._estimated_state

    def get_desired_state_input_port(self):
        """Input port ``desired_state`` (3n)."""
        return self._desired_state

    def get_actuation_output_port(self):
        """Output port ``actuation`` (n), actuator order."""
        return self._actuation

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force`` (n), generalized-velocity order."""
        return self._generalized_force

    def get_saturated_output_port(self):
        """Output port ``saturated`` (1)."""
        return self._saturated

    def get_parameter_estimate_output_port(self):
        """Output port ``parameter_estimate`` (10 b)."""
        return self._parameter_estimate

    # ------------------------------------------------------------------ computation
    def _calc_regressor(self, context: Context, value: AbstractValue) -> None:
        n = self._n
        x = self._estimated_state.Eval(context)
        d = self._desired_state.Eval(context)
        q, v = x[:n], x[n:]
        e, e_dot = q - d[:n], v - d[n:2 * n]
        v_r = d[n:2 * n] - self._sliding * e
        a_r = d[2 * n:] - self._sliding * e_dot
        out = value.get_mutable_value()
        out[:, :self._p] = self._regressor.regressor(q, v, v_r, a_r)
        out[:, self._p] = v - v_r

    def _calc_tau(self, context: Context, value: AbstractValue) -> None:
        ys = self._regressor_cache.Eval(context)
        theta = context.get_discrete_state(self._theta_index).get_value()
        tau = ys[:, :self._p] @ theta - self._kd * ys[:, self._p]
        saturate_into(value.get_mutable_value(), tau[self._dof_of_actuator], self._limit, self._saturate)

    def _calc_actuation(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[: self._n])

    def _calc_generalized_force(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[: self._n][self._actuator_of_dof])

    def _calc_saturated(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[self._n:])

    def _adapt(self, context: Context, state: State) -> None:
        ys = self._regressor_cache.Eval(context)
        theta = context.get_discrete_state(self._theta_index).get_value()
        step = ys[:, :self._p].T @ outside_dead_zone(ys[:, self._p], self._dead_zone)
        step *= self._period * self._gamma
        step += (self._period * self._gains.leakage) * (theta - self._theta0)
        new = np.clip(theta - step, self._lower, self._upper)
        state.get_mutable_discrete_state(self._theta_index).SetFromVector(new)
