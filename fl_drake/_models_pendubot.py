"""The Pendubot of fl_drake: its physical parameters and the URDF text generated from them (internal module).

:class:`PendubotParameters` and :func:`pendubot_urdf` are public as ``fl_drake.models.PendubotParameters`` /
``fl_drake.models.pendubot_urdf``; :func:`fl_drake.models.add_pendubot` adds the model to a plant.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

__all__ = ["PendubotParameters", "pendubot_urdf"]


@dataclass(frozen=True)
class PendubotParameters:
    """Physical parameters of a Pendubot (two links in a vertical plane, shoulder actuated, elbow passive).

    Conventions: q = 0 hangs straight down, q2 is measured relative to link 1, both joints rotate about the
    same horizontal axis (the world y axis).

    The defaults are the uniform-rod Pendubot of PILCO (Deisenroth & Rasmussen, ``scenarios/pendubot`` of
    ``pilco-matlab``; Deisenroth, *Efficient RL using Gaussian Processes*, KIT 2010, App. C), tabulated in the
    project's ``robot-parameters.md`` section 2.c: two 0.5 kg, 0.5 m uniform rods, a 3.5 N·m shoulder limit.
    Holding link 1 horizontal needs (m1·lc1 + m2·l1)·g = 3.68 N·m, so the swing-up must pump energy: it is feasible
    but not a plain lift. A small viscous damping (5e-3 N·m·s/rad) stands for bearing losses (PILCO uses 0).

    Attributes
    ----------
    m1, m2 : float
        Link masses [kg].
    l1, l2 : float
        Link lengths [m] (l1 = shoulder-to-elbow distance; l2 = elbow to the tip).
    lc1, lc2 : float
        Joint-to-centre-of-mass distances along each link [m].
    I1, I2 : float
        Rotational inertia of each link about its centre of mass, around the joint axis [kg·m²], >= 0 (0 = a point
        mass).
    b1, b2 : float
        Viscous joint damping [N·m·s/rad] (in the model file, so it belongs to the nominal model).
    torque_limit : float
        Torque limit of the actuated joint [N·m]: the shoulder's for the Pendubot, the elbow's for the acrobot
        (the same parameters describe both robots; which joint is actuated is said where the model is used).
    gravity : float
        Gravitational acceleration [m/s²], acting along -z.
    """

    m1: float = 0.5
    m2: float = 0.5
    l1: float = 0.5
    l2: float = 0.5
    lc1: float = 0.25
    lc2: float = 0.25
    I1: float = 0.5 * 0.5**2 / 12.0
    I2: float = 0.5 * 0.5**2 / 12.0
    b1: float = 5e-3
    b2: float = 5e-3
    torque_limit: float = 3.5
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ValueError(f"PendubotParameters.{field.name}: expected a real number, received {value!r}")
            object.__setattr__(self, field.name, float(value))
        for name in ("m1", "m2", "l1", "l2", "lc1", "lc2", "torque_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PendubotParameters.{name}: expected a finite value > 0, received {value!r}")
        for name in ("I1", "I2", "b1", "b2", "gravity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"PendubotParameters.{name}: expected a finite value >= 0, received {value!r}")

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain dict (for reports and JSON)."""
        return asdict(self)

    @property
    def pivot_inertias(self) -> tuple[float, float]:
        """(I1 + m1 lc1², I2 + m2 lc2²): each link's inertia about its own joint axis [kg·m²]."""
        return self.I1 + self.m1 * self.lc1**2, self.I2 + self.m2 * self.lc2**2

    @classmethod
    def from_pivot_inertias(cls, m1: float, m2: float, l1: float, l2: float, r1: float, r2: float, I1_pivot: float,
                            I2_pivot: float, **others: float) -> PendubotParameters:
        """A physical Pendubot with the planar dynamics of DFKI-convention parameters (COM distance r, pivot inertia).

        The planar dynamics depend on link 2 only through m2 (as a mass at the elbow), m2 r2 and I2_pivot. When the
        identified values violate the parallel-axis theorem (I2_pivot < m2 r2², a negative COM inertia, as the
        DFKI C.0 identification does), link 2 is given the smallest mass that makes it a point mass with the same
        m2 r2 and I2_pivot, m2' = (m2 r2)² / I2_pivot, and the surplus Δm = m2' − m2 is taken off link 1 *at the
        elbow* (m1 r1 − Δm l1, I1_pivot − Δm l1²). M(q) and g(q) are unchanged exactly (tested); the returned
        fields then differ from the inputs, which :meth:`pivot_inertias` and the products m r make visible.

        Parameters
        ----------
        m1, m2 : float
            Link masses [kg].
        l1, l2 : float
            Link lengths [m].
        r1, r2 : float
            Joint-to-COM distances [m].
        I1_pivot, I2_pivot : float
            Link inertias about their joint axes [kg·m²].
        **others : float
            Any other field (``b1``, ``b2``, ``torque_limit``, ``gravity``).

        Raises
        ------
        ValueError
            If no physical Pendubot has these planar dynamics (link 1 would need a negative COM inertia or mass).
        """
        mr1, mr2 = m1 * r1, m2 * r2
        if I2_pivot < m2 * r2**2:
            surplus = mr2**2 / I2_pivot - m2
            m2, m1, mr1, I1_pivot = m2 + surplus, m1 - surplus, mr1 - surplus * l1, I1_pivot - surplus * l1**2
            r2 = mr2 / m2
            if m1 <= 0.0 or I1_pivot - mr1**2 / m1 < 0.0:
                raise ValueError(f"PendubotParameters.from_pivot_inertias: expected parameters of a physical "
                                 f"Pendubot (I_pivot >= m r² per link after moving mass to the elbow), received "
                                 f"m1={m1 + surplus!r}, I1_pivot={I1_pivot + surplus * l1**2!r}, I2_pivot={I2_pivot!r}")
            r1 = mr1 / m1
        return cls(m1=m1, m2=m2, l1=l1, l2=l2, lc1=r1, lc2=r2, I1=max(I1_pivot - m1 * r1**2, 0.0),
                   I2=max(I2_pivot - m2 * r2**2, 0.0), **others)

    @classmethod
    def named(cls, model: str) -> PendubotParameters:
        """The parameters of a named Pendubot (:class:`fl_drake.choices.PendubotModel`).

        Parameters
        ----------
        model : PendubotModel or str
            ``"default"`` (:class:`PendubotParameters`'s defaults) or ``"dfki_c0"`` (:meth:`dfki_c0`).
        """
        from fl_drake._validation import choice
        from fl_drake.choices import PendubotModel

        model = choice("PendubotParameters", "named.model", model, PendubotModel)
        return cls.dfki_c0() if model is PendubotModel.DFKI_C0 else cls()

    @classmethod
    def dfki_c0(cls) -> PendubotParameters:
        """The DFKI hardware pendubot design C.0 / model 3.0 in the *simulation leaderboard* setting.

        Identified masses, lengths, COM distances and pivot inertias of ``benchmarks.md`` section 2 (source:
        ``dfki-ric-underactuated-lab/double_pendulum``, ``data/system_identification/identified_parameters/
        design_C.0/model_3.0``); torque limit 6 N·m on the shoulder (on the elbow for the acrobot, the same hardware
        with ``actuated_joint=1``); damping 0 and no rotor inertia or Coulomb
        friction (the simulation leaderboard sets them to 0; the identified b = 0.001 N·m·s/rad,
        cf = (0.093, 0.078) N·m and Ir = 9.937e-5 kg·m² with gear ratio 6 enter as :class:`~fl_drake.Disturbances`).
        The identified I2_pivot = 0.053878 is below m2 r2² = 0.058207 (no rigid body has it), so
        :meth:`from_pivot_inertias` returns the physical equivalent: link 2 a point mass of 0.6093 kg at 0.2974 m,
        link 1 0.5963 kg at 0.2 m with I1_pivot = 0.024895 (same M(q), g(q)).
        """
        return cls.from_pivot_inertias(m1=0.64169, m2=0.56394, l1=0.2, l2=0.3, r1=0.2, r2=0.32127,
                                       I1_pivot=0.026711, I2_pivot=0.053878, b1=0.0, b2=0.0, torque_limit=6.0,
                                       gravity=9.81)


def pendubot_urdf(params: PendubotParameters | None = None, actuated_joint: int = 0) -> str:
    """Return the URDF text of a Pendubot (or, with ``actuated_joint=1``, an acrobot) with the given parameters.

    Links hang along -z at q = 0; both revolute joints turn about +y; the actuated joint (the shoulder by default)
    has a transmission (effort limit ``torque_limit``), the other none (passive). Out-of-plane inertias equal the
    in-plane one, which keeps every perturbed tensor physically valid. A frame ``tip`` sits at the end of link 2.

    Parameters
    ----------
    params : PendubotParameters, optional
        Defaults to ``PendubotParameters()``.
    actuated_joint : int
        0 = the shoulder is actuated (the Pendubot, robot name ``pendubot``); 1 = the elbow (the acrobot, robot name
        ``acrobot``).

    Returns
    -------
    str
        The URDF document.

    Raises
    ------
    ValueError
        If ``actuated_joint`` is not 0 or 1.
    """
    p = PendubotParameters() if params is None else params
    if (isinstance(actuated_joint, bool) or not isinstance(actuated_joint, int | np.integer)
            or actuated_joint not in (0, 1)):
        raise ValueError(f"pendubot_urdf.actuated_joint: expected 0 (shoulder actuated, the Pendubot) or 1 (elbow "
                         f"actuated, the acrobot), received {actuated_joint!r}")
    motor = ("shoulder", "elbow")[actuated_joint]
    robot = ("pendubot", "acrobot")[actuated_joint]
    limits = [f'\n    <limit effort="{p.torque_limit!r}"/>' if i == actuated_joint else "" for i in (0, 1)]

    def link(name: str, mass: float, lc: float, inertia: float, length: float, rgba: str) -> str:
        return f"""  <link name="{name}">
    <inertial>
      <origin xyz="0 0 {-lc!r}" rpy="0 0 0"/>
      <mass value="{mass!r}"/>
      <inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" izz="{inertia!r}"/>
    </inertial>
    <visual>
      <origin xyz="0 0 {-length / 2!r}" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="{length!r}"/></geometry>
      <material name="{name}_color"><color rgba="{rgba}"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.04"/></geometry>
      <material name="{name}_axis_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
"""

    return f"""<?xml version="1.0"?>
<!-- {robot.capitalize()} for fl_drake, generated by fl_drake.models.pendubot_urdf from {p!r} -->
<robot name="{robot}">
  <link name="base">
    <visual>
      <origin xyz="0 -0.05 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.04 0.08"/></geometry>
      <material name="base_color"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
{link("link1", p.m1, p.lc1, p.I1, p.l1, "1.0 0.45 0.0 1")}\
{link("link2", p.m2, p.lc2, p.I2, p.l2, "0.1 0.4 0.9 1")}  <link name="tip"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>{limits[0]}
    <dynamics damping="{p.b1!r}"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 {-p.l1!r}" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>{limits[1]}
    <dynamics damping="{p.b2!r}"/>
  </joint>
  <joint name="tip_weld" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0 0 {-p.l2!r}" rpy="0 0 0"/>
  </joint>
  <transmission name="{motor}_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="{motor}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="{motor}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"""
