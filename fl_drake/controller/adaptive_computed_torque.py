"""Slotine–Li adaptive computed torque: ``τ = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s`` with ``θ̂̇ = −Γ Yᵀ s``.

With ``e = q − q_d``: reference velocity ``q̇_r = q̇_d − Λ e``, reference acceleration ``q̈_r = q̈_d − Λ ė``, sliding
variable ``s = q̇ − q̇_r = ė + Λ e``. ``Y`` is the regressor of :class:`fl_drake.inertial_regressor.InertialRegressor`
(``Y θ = M q̈_r + C(q, q̇) q̇_r + g``, ``C`` from the Christoffel symbols, so ``Ṁ − 2C`` is skew). With the
Lyapunov function ``V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃`` the law gives ``V̇ = −sᵀ K_D s ≤ 0`` (Slotine & Li, IJRR 1987):
``s → 0`` hence ``e → 0`` for any constant true θ, without a correct nominal model and without acceleration
measurements. ``θ̂`` need not converge to the true θ (only along persistently excited directions).

Discrete time (period ``Tc``): ``θ̂_{k+1} = Π(θ̂_k − Tc Γ Y_kᵀ s_k)``, ``Y_k`` and ``s_k`` from the inputs at
``t_k`` (those that produced the torque ``τ_k``), ``Π`` the clip onto optional box bounds (a projection: with a
diagonal Γ it keeps ``V̇ ≤ 0``). ``θ̂`` is discrete state, advanced by a periodic *unrestricted*-update event:
a discrete MultibodyPlant steps in the unrestricted phase, before the discrete updates of the same tick, so an
unrestricted update reads the state ``q_k`` that acted with ``τ_k`` (a discrete update would pair ``q_{k+1}`` with
``q_d(t_k)``). ``τ`` is a direct-feedthrough function of the inputs and ``θ̂_k``; ``Y`` is computed once per tick
(a cache entry shared by the output and the update), ≈ 0.17 ms for the iiwa 7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

from fl_drake._validation import boolean, broadcast, check_plant, fail, instance, is_real, per_joint, positive
from fl_drake.controller.feedback_linearization import actuation_permutation, effort_limits, saturate_into
from fl_drake.inertial_regressor import InertialRegressor

__all__ = ["AdaptiveComputedTorqueController", "AdaptiveGains"]


def _optional_bounds(name: str, value: object) -> tuple[float, ...] | None:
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


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of :class:`AdaptiveComputedTorqueController` (all diagonal).

    Defaults, chosen to match :class:`~fl_drake.controller.FLGains` (``K_P = 100 1/s²``, ``K_D = 20 1/s``: a critically
    damped double pole at −10 rad/s): with a perfect model the closed loop is ``(d/dt + Λ) e = s`` and
    ``M ṡ + (C + K_D) s = 0``. ``Λ = 10 1/s`` puts the sliding surface's pole at −10 rad/s; ``K_D = Λ · diag M̂(q_0)``
    (``kd=None``) gives each joint ``K_D,j / M_jj = Λ``: were ``M`` diagonal, the same double pole, i.e. the FL's
    ``ë + 20 ė + 100 e = 0``. For the iiwa at the task centre this is ``K_D ≈ (18.4, 23.8, 5.0, 5.4, 0.12, 0.087,
    0.005) N·m·s/rad``; the coupled eigenvalues of ``M⁻¹ K_D`` there are 5-107 rad/s (discrete-stable at 1 kHz).
    The adaptation-gain default ``Γ = 1`` (SI, every parameter) comes from closed-loop runs at 1 kHz (iiwa, discrete
    plant, the 4 s task of ``SinusoidalTrajectoryConfig.iiwa_default()``, plant state as estimate, nominal model
    off by ±20 %, 8 s, RMS error of the second period): Γ = 0.1 (seed 0), 1 and 3 (seeds 0-2) converged (0.6-3.1,
    0.1-1.1 and 0.07-0.45 mrad per joint, against 1.3-123 mrad with Γ = 0 and 2-117 mrad for the nominal FL; the
    true-model FL's floor is 0.1-0.3 mrad); Γ = 5 (seed 0) diverged within the first second. Continuous-time
    Slotine–Li is stable for every Γ > 0; the limit comes from the sampling, so Γ = 1 keeps a factor 3-5 of margin
    (lower it for slower sampling or larger regressors: the adaptation loop gain grows with ``Tc Γ |Y|²``).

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
        onto them after every step (projection). None: unbounded.
    """

    sliding_gain: float | tuple[float, ...] = 10.0
    kd: float | tuple[float, ...] | None = None
    gamma: float | tuple[float, ...] = 1.0
    theta_lower: tuple[float, ...] | None = None
    theta_upper: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        owner = "AdaptiveGains"
        object.__setattr__(self, "sliding_gain", per_joint(owner, "sliding_gain", self.sliding_gain, 0.0, True, "1/s"))
        if self.kd is not None:
            object.__setattr__(self, "kd", per_joint(owner, "kd", self.kd, 0.0, True, "N·m·s/rad"))
        object.__setattr__(self, "gamma", per_joint(owner, "gamma", self.gamma, 0.0, False))
        lower = _optional_bounds("theta_lower", self.theta_lower)
        upper = _optional_bounds("theta_upper", self.theta_upper)
        if lower is not None and upper is not None:
            if len(lower) != len(upper):
                raise fail(owner, "theta_upper", f"{len(lower)} values (as many as theta_lower)", self.theta_upper)
            if any(lo > hi for lo, hi in zip(lower, upper, strict=True)):
                raise fail(owner, "theta_upper", "values >= theta_lower", self.theta_upper)
        object.__setattr__(self, "theta_lower", lower)
        object.__setattr__(self, "theta_upper", upper)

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

    Notes
    -----
    Performance cache: the regressor's plant context is scratch space (see
    :class:`~fl_drake.inertial_regressor.InertialRegressor`); all memory of the controller is θ̂ in the Context.
    The adaptation keeps running while the actuation saturates (no anti-windup): ``s`` then also reflects the
    clipped torque, which θ̂ tries to explain; bound θ̂ if a task saturates for long.
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None,
                 gains: AdaptiveGains | None = None, *, period_s: float, saturate: bool = True) -> None:
        super().__init__()
        n = check_plant(plant, fully_actuated=True)
        B = actuation_permutation(plant).T  # τ = B @ actuation
        gains = AdaptiveGains() if gains is None else instance("AdaptiveComputedTorqueController", "gains", gains,
                                                                AdaptiveGains)
        self._period = positive("AdaptiveComputedTorqueController", "period_s", period_s, unit="s")
        saturate = boolean("AdaptiveComputedTorqueController", "saturate", saturate)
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
        step = ys[:, :self._p].T @ ys[:, self._p]
        step *= self._period * self._gamma
        new = np.clip(theta - step, self._lower, self._upper)
        state.get_mutable_discrete_state(self._theta_index).SetFromVector(new)
