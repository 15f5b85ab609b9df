"""Model setup and independent reference dynamics shared by the controller and regressor tests.

Imported as ``from _helpers import ...``: pytest puts this folder (no ``__init__.py``) on ``sys.path``.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia

from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import add_iiwa7, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters

# Two revolute joints about y with viscous damping (a force element of the nominal model n̂).
_DAMPED_TWO_LINK_BODY = """\
  <link name="l1"><inertial><origin xyz="0 0 -0.2"/><mass value="1.3"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.05 0 -0.15"/><mass value="0.7"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="30" velocity="10"/><dynamics damping="0.4"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="12" velocity="10"/><dynamics damping="0.15"/></joint>
"""


def two_link_urdf(body: str, actuator_order: tuple[int, ...] = (1, 2)) -> str:
    """URDF robot ``two_link``: link ``base``, then ``body`` (links l1, l2, joints j1, j2), then one
    SimpleTransmission ``t<i>`` / actuator ``a<i>`` on joint ``j<i>`` per entry of ``actuator_order``."""
    transmissions = "".join(
        f'  <transmission name="t{i}"><type>transmission_interface/SimpleTransmission</type>\n'
        f'    <joint name="j{i}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>\n'
        f'    <actuator name="a{i}"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>\n'
        for i in actuator_order)
    return f'<?xml version="1.0"?>\n<robot name="two_link">\n  <link name="base"/>\n{body}{transmissions}</robot>\n'


def damped_two_link_urdf(actuator_order: tuple[int, ...] = (1, 2)) -> str:
    """Two links, both joints about y with damping 0.4 and 0.15 N·m·s/rad, effort limits 30 and 12 N·m."""
    return two_link_urdf(_DAMPED_TWO_LINK_BODY, actuator_order)


def two_link_plant(urdf: str) -> MultibodyPlant:
    """Continuous plant of ``urdf`` with ``base`` welded to the world, finalized."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(urdf, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant


def iiwa_plant(time_step: float = 0.0) -> MultibodyPlant:
    """The iiwa 7 alone, finalized."""
    plant = MultibodyPlant(time_step)
    add_iiwa7(plant)
    plant.Finalize()
    return plant


def pendubot_plant() -> MultibodyPlant:
    """The (under-actuated) Pendubot alone, finalized: a plant the fully actuated controllers refuse."""
    plant = MultibodyPlant(0.0)
    add_pendubot(plant)
    plant.Finalize()
    return plant


def signs_perturbed_context(plant: MultibodyPlant, seed: int):
    """Default context of ``plant`` with every inertial parameter scaled by 1 ± 0.2 (random signs)."""
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.2, seed, distribution="signs")
    return context


def polarised_torque(plant, context, q, v, v_r, a_r):
    """M(q) a_r + C(q, v) v_r + g(q): M from CalcMassMatrix, C v_r = ¼ [c(v + v_r) − c(v − v_r)] by polarisation
    of CalcBiasTerm, g = −τ_g from the gravity forces (force elements left out)."""
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v + v_r)))
    bias_plus = plant.CalcBiasTerm(context)
    plant.SetVelocities(context, v - v_r)
    bias_minus = plant.CalcBiasTerm(context)
    return (plant.CalcMassMatrix(context) @ a_r + 0.25 * (bias_plus - bias_minus)
            - plant.CalcGravityGeneralizedForces(context))


def regressor_by_parameter_steps(plant, body_names, q, v, v_r, a_r):
    """Y with Y[:, k] = τ(θ + e_k) − τ(θ), exact by linearity; τ = ``polarised_torque`` on double contexts whose
    spatial inertia of one body is changed. θ per body in ``body_names``: m, m·com (3), I about the body origin
    (xx, yy, zz, xy, xz, yz)."""
    base = polarised_torque(plant, plant.CreateDefaultContext(), q, v, v_r, a_r)
    columns = []
    for name in body_names:
        body = plant.GetBodyByName(name)
        spatial = body.default_spatial_inertia()
        m, com = spatial.get_mass(), np.asarray(spatial.get_com())
        inertia = spatial.CalcRotationalInertia().CopyToFullMatrix3()
        for k in range(10):
            m_k, h_k, i_k = m, m * com, inertia.copy()
            if k == 0:
                m_k += 1.0
            elif k < 4:
                h_k[k - 1] += 1.0
            else:
                a, b = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))[k - 4]
                i_k[a, b] += 1.0
                i_k[b, a] = i_k[a, b]
            unit = UnitInertia(i_k[0, 0] / m_k, i_k[1, 1] / m_k, i_k[2, 2] / m_k, i_k[0, 1] / m_k, i_k[0, 2] / m_k,
                               i_k[1, 2] / m_k)
            context = plant.CreateDefaultContext()
            body.SetSpatialInertiaInBodyFrame(context, SpatialInertia(m_k, h_k / m_k, unit, True))
            columns.append(polarised_torque(plant, context, q, v, v_r, a_r) - base)
    return np.column_stack(columns)


def random_pendubot_gp(seed: int, output_scale: float, num_points: int) -> OnlineGaussianProcess:
    """A Pendubot residual GP (input (q, q̇, q̈_a), one output) on ``num_points`` random samples with scaled inputs,
    so that its gradient is of the same order as the nominal terms (planner-derivative tests)."""
    rng = np.random.default_rng(seed)
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0, 1.5, 1.0, 2.0, 1.0), 0.8),
                               GPConfig(capacity=num_points), input_scale=np.array([1.0, 1.0, 5.0, 5.0, 20.0]),
                               output_scale=np.array([output_scale]))
    X = rng.uniform(-1.0, 1.0, size=(num_points, 5)) * np.array([np.pi, np.pi, 6.0, 6.0, 20.0])
    gp.add_batch(X, output_scale * rng.normal(size=(num_points, 1)))
    return gp
