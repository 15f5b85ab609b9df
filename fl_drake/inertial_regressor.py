"""Linear parametrisation of rigid-body dynamics: ``Y(q, q̇, q̇_r, q̈_r) θ = M(q) q̈_r + C(q, q̇) q̇_r + g(q)``.

Parameters θ: 10 per moving body (every body that is not welded to the world and has a non-zero default mass),
in body order, each block ``(m, m p_x, m p_y, m p_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz)`` [kg, kg·m, kg·m²]: the
mass, the first mass moment ``m p_com`` and the rotational inertia about the body origin ``Bo``, all expressed in
the body frame B. The dynamics are linear in this θ (the classical Atkeson–An–Hollerbach parametrisation).

``C`` is the Coriolis matrix of the Christoffel symbols, so that ``Ṁ − 2C`` is skew-symmetric (the property the
Slotine–Li adaptive controller needs). Its bilinear form is symmetric, ``C(q, v) w = C(q, w) v``, so with
``c(v) = C(q, v) v`` (the bias term) polarisation gives ``C(q, v) w = ¼ [c(v + w) − c(v − w)]``, and::

    Y θ = ¼ [M (2 q̈_r) + c(q̇ + q̇_r) + 4 g(q)] − ¼ [M (−2 q̈_r) + c(q̇ − q̇_r)],

two inverse-dynamics evaluations. Each one is the Newton–Euler regressor: Drake gives the kinematics of every body B
(pose ``R_WB``, body-frame Jacobian ``J_B`` of the spatial velocity of ``Bo``, and from
``CalcSpatialAccelerationsFromVdot`` the spatial acceleration ``(α, a)`` of ``Bo`` *including* the velocity
product terms); in B the wrench about ``Bo`` is linear in ``θ_B`` (``h = m p_com``)::

    f = m (a − g) + α × h + ω × (ω × h),    n = I_Bo α + ω × (I_Bo ω) + h × (a − g),

and ``τ = Σ_B J_Bᵀ (n, f)``. Measured on the iiwa 7 (70 parameters, shared 2-core machine at load ≈ 2), per
:meth:`InertialRegressor.regressor` call: ≈ 0.17 ms this way; ≈ 0.48 ms with an AutoDiffXd plant whose spatial
inertias carry θ as derivatives (two ``CalcInverseDynamics`` and one ``CalcGravityGeneralizedForces`` on AutoDiff,
their gradients being Y); ≈ 1.7 ms with 71 double-precision contexts (θ and θ + e_k, Y by differences). The three
agree to 4e-15; this one is tested against Drake's double-precision inverse dynamics.

Scope: rigid-body terms only. Joint damping and other force elements than gravity are not in ``Y``; a plant with
reflected rotor inertia (which adds to ``M`` outside θ) is refused.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable, JointActuatorIndex
from pydrake.systems.framework import Context

from fl_drake._validation import check_plant

__all__ = ["PARAMETERS_PER_BODY", "PARAMETER_LABELS", "InertialRegressor"]

PARAMETERS_PER_BODY = 10
"""Number of inertial parameters of one rigid body."""
PARAMETER_LABELS = ("m", "mx", "my", "mz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
"""Labels of one body's parameters, in θ order (``mx`` = m·p_com,x, inertias about the body origin)."""


def _vector(name: str, value: object, n: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} finite numbers, received {value!r}") from None
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected {n} finite numbers, received {value!r}")
    return array


def _skew(w: np.ndarray) -> np.ndarray:
    """``(b, 3)`` vectors → ``(b, 3, 3)`` cross-product matrices ``[w]×``."""
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return out


def _inertia_map(w: np.ndarray) -> np.ndarray:
    """``(b, 3)`` → ``(b, 3, 6)`` with ``I w = L(w) (I_xx, I_yy, I_zz, I_xy, I_xz, I_yz)``."""
    out = np.zeros(w.shape[:-1] + (3, 6))
    out[:, 0, 0], out[:, 1, 1], out[:, 2, 2] = w[:, 0], w[:, 1], w[:, 2]
    out[:, 0, 3], out[:, 1, 3] = w[:, 1], w[:, 0]
    out[:, 0, 4], out[:, 2, 4] = w[:, 2], w[:, 0]
    out[:, 1, 5], out[:, 2, 5] = w[:, 2], w[:, 1]
    return out


def _body_regressors(omega: np.ndarray, alpha: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """``(b, 6, 10)``: the wrench ``(n, f)`` about ``Bo`` in B of each body is ``A θ_B`` (``accel`` includes −g)."""
    out = np.zeros((omega.shape[0], 6, 10))
    cross = _skew(omega)
    out[:, :3, 1:4] = -_skew(accel)
    out[:, :3, 4:] = _inertia_map(alpha) + cross @ _inertia_map(omega)
    out[:, 3:, 0] = accel
    out[:, 3:, 1:4] = _skew(alpha) + cross @ cross
    return out


class InertialRegressor:
    """Regressor ``Y`` of a fully actuated, fixed-base MultibodyPlant in its inertial parameters θ.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized, ``nq = nv = n``, one actuator per dof, no floating base, no reflected rotor inertia. Continuous
        or discrete (only its multibody model is used). The plant is not modified.

    Notes
    -----
    Performance cache: a context of ``plant`` is scratch space; every :meth:`regressor` call overwrites its
    positions and velocities (its parameters are never read: only kinematics). The object is therefore not safe to
    share between threads. Gravity is the plant's uniform field (switched off for model instances where the plant
    disables it).
    """

    def __init__(self, plant: MultibodyPlant) -> None:
        n = check_plant(plant, fully_actuated=True)
        if plant.GetFloatingBaseBodies():
            raise ValueError(f"plant: expected no floating base, received floating bodies "
                             f"{sorted(plant.get_body(b).name() for b in plant.GetFloatingBaseBodies())}")
        reflected = [plant.get_joint_actuator(JointActuatorIndex(i)).default_reflected_inertia()
                     for i in range(plant.num_actuators())]
        if any(r != 0.0 for r in reflected):
            raise ValueError(f"plant: expected actuators without reflected rotor inertia (not part of θ), "
                             f"received reflected inertias {reflected}")
        self._plant, self._n = plant, n
        self._bodies = tuple(plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())
                             if not plant.IsAnchored(plant.get_body(BodyIndex(i)))
                             and plant.get_body(BodyIndex(i)).default_mass() > 0.0)
        body_set = {body.index() for body in self._bodies}
        self._massless = tuple(plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())
                               if not plant.IsAnchored(plant.get_body(BodyIndex(i))) and BodyIndex(i) not in body_set)
        if not self._bodies:
            raise ValueError("plant: expected at least one moving body with mass, received none")
        self._num_parameters = PARAMETERS_PER_BODY * len(self._bodies)

        self._context = plant.CreateDefaultContext()
        self._frames = tuple(body.body_frame() for body in self._bodies)
        self._indices = tuple(int(body.index()) for body in self._bodies)
        field = plant.gravity_field()
        self._gravity = np.array([field.gravity_vector() if field.is_enabled(body.model_instance()) else np.zeros(3)
                                  for body in self._bodies])[:, :, None]  # (b, 3, 1) in W
        self._zero = np.zeros(3)

    # ------------------------------------------------------------------ description
    @property
    def plant(self) -> MultibodyPlant:
        """The plant of the parametrisation."""
        return self._plant

    @property
    def num_velocities(self) -> int:
        """n."""
        return self._n

    @property
    def num_parameters(self) -> int:
        """``10 b``: the length of θ."""
        return self._num_parameters

    @property
    def body_names(self) -> tuple[str, ...]:
        """Names of the ``b`` parametrised bodies, in θ order."""
        return tuple(body.name() for body in self._bodies)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """``"{body}.{label}"`` for every entry of θ (labels of :data:`PARAMETER_LABELS`)."""
        return tuple(f"{body.name()}.{label}" for body in self._bodies for label in PARAMETER_LABELS)

    # ------------------------------------------------------------------ parameters and regressor
    def theta(self, context: Context) -> np.ndarray:
        """θ of a context of :attr:`plant`: the inertial parameters the context holds (true or nominal).

        Parameters
        ----------
        context : Context
            A context of :attr:`plant` (read only).

        Returns
        -------
        numpy.ndarray
            ``(10 b,)`` θ [kg, kg·m, kg·m²].

        Raises
        ------
        ValueError
            If ``context`` is not a context of the plant, or gives mass to a body outside θ (a body whose default
            mass is zero).
        """
        if not isinstance(context, Context):
            raise ValueError(f"context: expected a Context of the plant, received {context!r}")
        try:
            self._plant.ValidateContext(context)
        except RuntimeError as err:
            raise ValueError(f"context: expected a Context of the plant, received another system's ({err})") from None
        for body in self._massless:
            if body.get_mass(context) != 0.0:
                raise ValueError(f"context: expected zero mass for {body.name()!r} (massless by default, not in θ), "
                                 f"received {body.get_mass(context)!r}")
        theta = np.empty(self._num_parameters)
        for k, body in enumerate(self._bodies):
            spatial = body.CalcSpatialInertiaInBodyFrame(context)
            mass = spatial.get_mass()
            inertia = spatial.CalcRotationalInertia().CopyToFullMatrix3()
            theta[10 * k] = mass
            theta[10 * k + 1:10 * k + 4] = mass * np.asarray(spatial.get_com())
            theta[10 * k + 4:10 * k + 10] = (inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                             inertia[0, 1], inertia[0, 2], inertia[1, 2])
        return theta

    def regressor(self, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray) -> np.ndarray:
        """``Y`` with ``Y θ = M(q) a_r + C(q, v) v_r + g(q)`` (``g`` = torque that holds gravity, ``−τ_g``).

        Parameters
        ----------
        q : array_like
            ``(n,)`` positions [rad].
        v : array_like
            ``(n,)`` velocities q̇ [rad/s] (the first argument of ``C``).
        v_r : array_like
            ``(n,)`` reference velocity [rad/s] (the vector ``C`` acts on).
        a_r : array_like
            ``(n,)`` reference acceleration [rad/s²].

        Returns
        -------
        numpy.ndarray
            ``(n, 10 b)`` regressor [N·m per unit of each parameter]. With ``v_r = v`` and ``a_r = q̈``,
            ``Y θ`` is the inverse dynamics (gravity included).

        Raises
        ------
        ValueError
            If an argument is not ``n`` finite numbers.
        """
        n = self._n
        q = _vector("q", q, n)
        v = _vector("v", v, n)
        v_r = _vector("v_r", v_r, n)
        a_r = _vector("a_r", a_r, n)
        plant, context, world = self._plant, self._context, self._plant.world_frame()
        plant.SetPositions(context, q)
        rotation_t = np.array([plant.EvalBodyPoseInWorld(context, body).rotation().matrix().T
                               for body in self._bodies])  # (b, 3, 3): R_BW
        jacobian = np.array([plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, self._zero,
                                                               world, frame)
                             for frame in self._frames])  # (b, 6, n): rows (ω, v_Bo), expressed in B
        gravity = (rotation_t @ self._gravity)[:, :, 0]  # (b, 3) in B
        wrench = np.zeros((len(self._bodies), 6, 10))
        for velocity, vdot, gravity_scale, sign in ((v + v_r, 2.0 * a_r, 4.0, 1.0), (v - v_r, -2.0 * a_r, 0.0, -1.0)):
            plant.SetVelocities(context, velocity)
            accelerations = plant.CalcSpatialAccelerationsFromVdot(context, vdot)
            spatial = np.array([accelerations[i].get_coeffs() for i in self._indices])[:, :, None]  # (b, 6, 1) in W
            alpha = (rotation_t @ spatial[:, :3])[:, :, 0]
            accel = (rotation_t @ spatial[:, 3:])[:, :, 0] - gravity_scale * gravity
            omega = jacobian[:, :3] @ velocity
            wrench += sign * _body_regressors(omega, alpha, accel)
        out = np.transpose(jacobian, (0, 2, 1)) @ wrench  # (b, n, 10)
        out = np.transpose(out, (1, 0, 2)).reshape(n, self._num_parameters)
        out *= 0.25
        return out
