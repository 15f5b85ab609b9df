"""Closed-form Pendubot / acrobot dynamics (nominal model + learned passive residual ε_u), for float and AutoDiffXd.

The double pendulum of :func:`fl_drake.models.add_pendubot`: q = (q1, q2) = (shoulder, elbow), q = 0 hanging down,
q2 relative to link 1, both joints about the world y axis, viscous damping b in each joint. With joint-referred link
inertias J1 = I1 + m1 lc1², J2 = I2 + m2 lc2², h = m2 l1 lc2 and c2 = cos q2, s2 = sin q2 ::

    M(q) = [[J1 + J2 + m2 l1² + 2 h c2,  J2 + h c2],
            [J2 + h c2,                 J2       ]]
    n(q, v) = C(q, v) v + g(q) + b ∘ v,  with
    C(q, v) v = [-h s2 (2 v1 v2 + v2²),  h s2 v1²]
    g(q) = [(m1 lc1 + m2 l1) g sin q1 + m2 lc2 g sin(q1 + q2),  m2 lc2 g sin(q1 + q2)]

One joint is actuated (``actuated_joint`` a: 0 = shoulder, the Pendubot; 1 = elbow, the acrobot), the other,
u = 1 − a, is passive: M q̈ + n = τ e_a. The planner's model eliminates q̈_u from the passive row (the collocated
form): q̈_a = M̄⁻¹(τ − n̄) with M̄ = M_aa − M_au M_uu⁻¹ M_ua, n̄ = n_a − M_au M_uu⁻¹ n_u, and
q̈_u = −M_uu⁻¹(n_u + M_ua q̈_a) + ε_u(q, q̇, q̈_a), where ε_u is the mean of a GP on X_u = (q1, q2, q̇1, q̇2, q̈_a)
(5 inputs, 1 output; q̈_a the *actuated* joint's acceleration), entering AutoDiff evaluations with its analytic
gradient (``gp.mean_gradient``). For the Pendubot M_uu = M22 = J2 is constant; for the acrobot
M_uu = M11 = J1 + J2 + m2 l1² + 2 h c2 depends on q2.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.models import PendubotParameters
from fl_drake.planning._plant_parameters import actuated_joint_of_plant, pendubot_parameters_from_plant

__all__ = [
    "ACROBOT",
    "PENDUBOT",
    "PendubotDynamics",
    "PendubotResidualDynamics",
    "PendubotResidualDynamics_",
    "actuated_joint_of_plant",
    "pendubot_parameters_from_plant",
]

PENDUBOT = 0
"""``actuated_joint`` of the Pendubot: the shoulder (q1) is actuated, the elbow passive."""
ACROBOT = 1
"""``actuated_joint`` of the acrobot: the elbow (q2) is actuated, the shoulder passive."""


def _as_autodiff(value) -> AutoDiffXd:
    """``value`` as an AutoDiffXd (a float becomes a constant)."""
    return value if isinstance(value, AutoDiffXd) else AutoDiffXd(float(value))


def _gp_mean(gp: OnlineGaussianProcess, z: np.ndarray):
    """ε_u(z) for a (5,) input of floats or AutoDiffXd (value and chain-ruled gradient)."""
    if not isinstance(z[0], AutoDiffXd):
        return float(gp.predict(np.asarray(z, dtype=float))[0])
    values = np.array([zi.value() for zi in z])
    size = max(zi.derivatives().size for zi in z)
    dz = np.zeros((len(z), size))
    for i, zi in enumerate(z):
        d = zi.derivatives()
        if d.size:
            dz[i] = d
    mean = float(gp.predict(values)[0])
    grad = gp.mean_gradient(values)[0]
    return AutoDiffXd(mean, grad @ dz)


class PendubotDynamics:
    """Nominal closed-form Pendubot / acrobot dynamics plus an optional learned passive-acceleration residual ε_u.

    Every method accepts scalars/arrays of ``float`` or ``AutoDiffXd`` (the arrays are ``(2,)`` per argument;
    the float methods also broadcast over leading sample axes when ``residual`` is None, see
    :meth:`passive_acceleration_prediction`).

    Parameters
    ----------
    params : PendubotParameters
        The model's parameters (e.g. the nominal ones from :func:`pendubot_parameters_from_plant`);
        ``torque_limit`` is the actuated joint's.
    residual : OnlineGaussianProcess, optional
        ε_u: GP with input (q1, q2, q̇1, q̇2, q̈_a) [rad, rad/s, rad/s²] and output the passive-acceleration
        residual [rad/s²]. None = nominal model only.
    actuated_residual : OnlineGaussianProcess, optional
        ε_a: GP with the same input and output the actuated-row torque the nominal collocated model misses
        [N·m] (τ = M̄ q̈_a + n̄ + ε_a); it enters :meth:`pfl_torque` only. None = no actuated residual.
    actuated_joint : int
        Which joint carries the torque: 0 = the shoulder (the Pendubot, default), 1 = the elbow (the acrobot).
        q̈_a, τ, ε_a refer to this joint, q̈_u and ε_u to the other one.

    Raises
    ------
    ValueError
        On a wrong type of ``params`` or of a GP, a GP of the wrong dimensions, or ``actuated_joint`` not 0 or 1.
    """

    def __init__(
        self,
        params: PendubotParameters,
        residual: OnlineGaussianProcess | None = None,
        actuated_residual: OnlineGaussianProcess | None = None,
        actuated_joint: int = PENDUBOT,
    ) -> None:
        if not isinstance(params, PendubotParameters):
            raise ValueError(f"params: expected PendubotParameters, received {type(params).__name__}")
        if (isinstance(actuated_joint, bool) or not isinstance(actuated_joint, int | np.integer)
                or actuated_joint not in (0, 1)):
            raise ValueError(f"PendubotDynamics.actuated_joint: expected 0 (shoulder actuated, the Pendubot) or 1 "
                             f"(elbow actuated, the acrobot), received {actuated_joint!r}")
        for name, gp in (("residual", residual), ("actuated_residual", actuated_residual)):
            if gp is None:
                continue
            if not isinstance(gp, OnlineGaussianProcess):
                raise ValueError(f"{name}: expected an OnlineGaussianProcess or None, received {type(gp).__name__}")
            if gp.input_dim != 5 or gp.output_dim != 1:
                raise ValueError(
                    f"{name}: expected a GP with input_dim 5 (q, qdot, qddot_a) and output_dim 1, received "
                    f"input_dim {gp.input_dim}, output_dim {gp.output_dim}"
                )
        self.params = params
        self.residual = residual
        self.actuated_residual = actuated_residual
        self._actuated = int(actuated_joint)
        p = params
        self._j1 = p.I1 + p.m1 * p.lc1**2
        self._j2 = p.I2 + p.m2 * p.lc2**2
        self._h = p.m2 * p.l1 * p.lc2
        self._g1 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.gravity
        self._g2 = p.m2 * p.lc2 * p.gravity

    @property
    def actuated_joint(self) -> int:
        """Index of the actuated joint: 0 = shoulder (Pendubot), 1 = elbow (acrobot)."""
        return self._actuated

    @property
    def passive_joint(self) -> int:
        """Index of the passive joint, 1 − :attr:`actuated_joint`."""
        return 1 - self._actuated

    def with_residuals(self, residual: OnlineGaussianProcess | None = None,
                       actuated_residual: OnlineGaussianProcess | None = None) -> PendubotDynamics:
        """The same robot (parameters, actuated joint) with other residual GPs.

        Parameters
        ----------
        residual, actuated_residual : OnlineGaussianProcess, optional
            ε_u and ε_a of the new model (None = none).
        """
        return PendubotDynamics(self.params, residual, actuated_residual, self._actuated)

    def mass_matrix_entries(self, q2):
        """(M_aa, M_au, M_uu) at elbow angle ``q2`` [rad] (M_ua = M_au) [kg·m²], a = the actuated joint.

        Parameters
        ----------
        q2 : float, AutoDiffXd or numpy.ndarray
            Elbow angle(s) [rad].
        """
        c2 = np.cos(q2)
        m_12 = self._j2 + self._h * c2
        m_11 = self._j1 + self._j2 + self.params.m2 * self.params.l1**2 + 2.0 * self._h * c2
        if self._actuated == ACROBOT:
            return self._j2, m_12, m_11
        return m_11, m_12, self._j2

    def bias(self, q1, q2, v1, v2):
        """(n_a, n_u) = C(q, v) v + g(q) + b ∘ v of the actuated and the passive joint [N·m].

        Parameters
        ----------
        q1, q2 : float, AutoDiffXd or numpy.ndarray
            Joint angles [rad].
        v1, v2 : float, AutoDiffXd or numpy.ndarray
            Joint velocities [rad/s].
        """
        s2 = np.sin(q2)
        s12 = np.sin(q1 + q2)
        n_1 = -self._h * s2 * (2.0 * v1 * v2 + v2 * v2) + self._g1 * np.sin(q1) + self._g2 * s12 + self.params.b1 * v1
        n_2 = self._h * s2 * v1 * v1 + self._g2 * s12 + self.params.b2 * v2
        return (n_2, n_1) if self._actuated == ACROBOT else (n_1, n_2)

    def joint_accelerations(self, qdd_a, qdd_u) -> tuple:
        """(q̈1, q̈2) from the actuated and the passive acceleration (swapped for the acrobot) [rad/s²].

        Parameters
        ----------
        qdd_a, qdd_u : float, AutoDiffXd or numpy.ndarray
            Actuated and passive joint accelerations [rad/s²].
        """
        return (qdd_u, qdd_a) if self._actuated == ACROBOT else (qdd_a, qdd_u)

    def actuated_acceleration(self, x, tau):
        """q̈_a = M̄⁻¹(τ − n̄) of the nominal model [rad/s²].

        Parameters
        ----------
        x : array-like
            State (q1, q2, q̇1, q̇2), (4,) or (4, N).
        tau : float, AutoDiffXd or numpy.ndarray
            Torque on the actuated joint [N·m].
        """
        m_bar, n_bar = self.reduced_actuated_terms(x)
        return (tau - n_bar) / m_bar

    def reduced_actuated_terms(self, x):
        """(M̄, n̄) of the collocated PFL [kg·m², N·m].

        Parameters
        ----------
        x : array-like
            State (q1, q2, q̇1, q̇2), (4,) or (4, N).
        """
        m_aa, m_au, m_uu = self.mass_matrix_entries(x[1])
        n_a, n_u = self.bias(x[0], x[1], x[2], x[3])
        return m_aa - m_au * m_au / m_uu, n_a - m_au * n_u / m_uu

    def passive_acceleration_prediction(self, x, qdd_a):
        """Nominal q̈_u^pred = −M_uu⁻¹(n_u + M_ua q̈_a) (no residual) [rad/s²].

        Parameters
        ----------
        x : array-like
            State, ``(4,)`` or ``(4, N)`` (columns = samples).
        qdd_a : float, AutoDiffXd or numpy.ndarray
            Actuated acceleration [rad/s²], scalar or ``(N,)``.
        """
        _, m_au, m_uu = self.mass_matrix_entries(x[1])
        _, n_u = self.bias(x[0], x[1], x[2], x[3])
        return -(n_u + m_au * qdd_a) / m_uu

    def passive_acceleration(self, x, qdd_a):
        """q̈_u = q̈_u^pred + ε_u(q, q̇, q̈_a) for one state (floats or AutoDiffXd) [rad/s²].

        Parameters
        ----------
        x : array-like
            State (4,).
        qdd_a : float or AutoDiffXd
            Actuated acceleration [rad/s²].
        """
        pred = self.passive_acceleration_prediction(x, qdd_a)
        if self.residual is None:
            return pred
        z = np.array([x[0], x[1], x[2], x[3], qdd_a], dtype=object if isinstance(x[0], AutoDiffXd) else float)
        return pred + _gp_mean(self.residual, z)

    def state_derivative(self, x, tau):
        """ẋ = (q̇1, q̇2, q̈1, q̈2) under torque ``tau`` on the actuated joint (the planner's model), ``(4,)``.

        Parameters
        ----------
        x : array-like
            State (4,).
        tau : float or AutoDiffXd
            Torque on the actuated joint [N·m].
        """
        qdd_a = self.actuated_acceleration(x, tau)
        qdd_u = self.passive_acceleration(x, qdd_a)
        return np.array([x[2], x[3], *self.joint_accelerations(qdd_a, qdd_u)],
                        dtype=object if isinstance(x[0], AutoDiffXd) else float)

    def pfl_state_derivative(self, x, u):
        """ẋ under an exact collocated PFL: q̈_a = u [rad/s²], q̈_u = q̈_u^pred(u) + ε_u; (q̇1, q̇2, q̈1, q̈2), ``(4,)``.

        Parameters
        ----------
        x : array-like
            State (4,).
        u : float or AutoDiffXd
            Actuated acceleration command [rad/s²].
        """
        qdd_u = self.passive_acceleration(x, u)
        dtype = object if isinstance(qdd_u, AutoDiffXd) or isinstance(u, AutoDiffXd) else float
        return np.array([x[2], x[3], *self.joint_accelerations(u, qdd_u)], dtype=dtype)

    def pfl_torque(self, x, u):
        """Collocated PFL torque M̄ u + n̄ + ε_a(q, q̇, u) on the actuated joint [N·m] (ε_a = 0 without
        ``actuated_residual``).

        Parameters
        ----------
        x : array-like
            State (4,) of floats or AutoDiffXd (or symbolic, without ``actuated_residual``).
        u : float or AutoDiffXd
            Actuated acceleration command [rad/s²].
        """
        m_bar, n_bar = self.reduced_actuated_terms(x)
        tau = m_bar * u + n_bar
        if self.actuated_residual is None:
            return tau
        autodiff = isinstance(x[0], AutoDiffXd) or isinstance(u, AutoDiffXd)
        if autodiff:
            z = np.array([_as_autodiff(e) for e in (x[0], x[1], x[2], x[3], u)], dtype=object)
        else:
            z = np.array([x[0], x[1], x[2], x[3], u], dtype=float)
        return tau + _gp_mean(self.actuated_residual, z)

    def pfl_linearization(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) = ∂/∂(x, u) of :meth:`pfl_state_derivative` at (x, u); shapes (4, 4) and (4, 1).

        Parameters
        ----------
        x : numpy.ndarray
            State (4,).
        u : float
            Actuated acceleration command [rad/s²].
        """
        z = InitializeAutoDiff(np.r_[np.asarray(x, dtype=float), float(u)]).ravel()
        xdot = self.pfl_state_derivative(z[:4], z[4])
        jac = ExtractGradient(np.array([e if isinstance(e, AutoDiffXd) else AutoDiffXd(float(e)) for e in xdot]))
        if jac.shape[1] == 0:
            jac = np.zeros((4, 5))
        return jac[:, :4], jac[:, 4:5]


@TemplateSystem.define("PendubotResidualDynamics_")
def PendubotResidualDynamics_(T):
    """Template (float, AutoDiffXd) continuous system ẋ = f(x, τ) of :class:`PendubotDynamics`."""

    class Impl(LeafSystem_[T]):
        """Continuous Pendubot model for DirectCollocation.

        Ports: input ``torque`` (1,) on the actuated joint [N·m] (or ``acceleration`` (1,) [rad/s²] with
        ``input_kind="acceleration"``: the exact-PFL model q̈_a = u); output ``state`` (4,) = (q1, q2, q̇1, q̇2).
        Construct with ``PendubotResidualDynamics(dynamics, input_kind="torque")``, ``dynamics`` a
        :class:`PendubotDynamics` (Pendubot or acrobot: its ``actuated_joint``).
        """

        def _construct(self, dynamics: PendubotDynamics, input_kind: str = "torque", converter=None) -> None:
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(dynamics, PendubotDynamics):
                raise ValueError(f"dynamics: expected PendubotDynamics, received {type(dynamics).__name__}")
            if input_kind not in ("torque", "acceleration"):
                raise ValueError(f"input_kind: expected 'torque' or 'acceleration', received {input_kind!r}")
            self._dynamics = dynamics
            self._input_kind = input_kind
            state_index = self.DeclareContinuousState(4)
            self._torque_port = self.DeclareVectorInputPort(input_kind, 1)
            self._state_port = self.DeclareStateOutputPort("state", state_index)

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, other.dynamics, other.input_kind, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives) -> None:
            """ẋ of :class:`PendubotDynamics` at the context's state and input.

            Parameters
            ----------
            context : Context
                This system's context.
            derivatives : ContinuousState
                Output.
            """
            x = context.get_continuous_state_vector().CopyToVector()
            w = self._torque_port.Eval(context)[0]
            if self._input_kind == "torque":
                xdot = self._dynamics.state_derivative(x, w)
            else:
                xdot = self._dynamics.pfl_state_derivative(x, w)
            derivatives.get_mutable_vector().SetFromVector(xdot)

        def get_input_port_of_model(self):
            """The model's input: ``torque`` (1,) [N·m] or, with ``input_kind="acceleration"``, ``acceleration``
            (1,) = q̈_a under an exact PFL [rad/s²]."""
            return self._torque_port

        def get_torque_input_port(self):
            """Input ``torque`` (1,) [N·m] (same port as :meth:`get_input_port_of_model`)."""
            return self._torque_port

        def get_state_output_port(self):
            """Output ``state`` (4,)."""
            return self._state_port

        @property
        def input_kind(self) -> str:
            """``"torque"`` or ``"acceleration"``: what the input port carries."""
            return self._input_kind

        @property
        def dynamics(self) -> PendubotDynamics:
            """The closed-form model this system integrates."""
            return self._dynamics

    return Impl


PendubotResidualDynamics = PendubotResidualDynamics_[None]
"""Default (float) instantiation of :func:`PendubotResidualDynamics_`."""
