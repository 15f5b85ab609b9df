"""The one friction law (docs/friction.md): closed forms, its three statements, bad inputs, the page's examples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import DiagramBuilder

from fl_drake.config.disturbances import Disturbances, dfki_coulomb_friction
from fl_drake.diagrams import build_tracking_diagram
from fl_drake.diagrams.disturbances import add_generalized_force_disturbances, friction_parameters
from fl_drake.experiments import IiwaTrackingConfig
from fl_drake.models import PendubotParameters, add_iiwa7, add_pendubot
from fl_drake.world import FrictionParameters, JointFriction
from fl_drake.world._friction_law import (
    DEFAULT_SMOOTHING_VELOCITY,
    DFKI_COULOMB_SCALE,
    friction_torque,
    smooth_sign,
)

B7 = (0.2, 0.3, 0.1, 0.15, 0.05, 0.12, 0.08)
FC7 = (0.3, 0.2, 0.07, 0.18, 0.03, 0.13, 0.09)


def test_smooth_sign_at_closed_form_points():
    """arctan(1/√3) = π/6, arctan(1) = π/4, arctan(√3) = π/3: s = 1/3, 1/2, 2/3 (odd, 0 at 0, → 1)."""
    x = np.array([0.0, 1.0 / math.sqrt(3.0), 1.0, math.sqrt(3.0), -1.0, 1e17])
    np.testing.assert_allclose(smooth_sign(x), [0.0, 1.0 / 3.0, 0.5, 2.0 / 3.0, -0.5, 1.0], rtol=1e-14, atol=1e-15)
    assert DEFAULT_SMOOTHING_VELOCITY == 0.01
    assert 1.0 - smooth_sign(1e4) == pytest.approx(2.0 / (math.pi * 1e4), rel=1e-6)  # the slow tail: 1 − 2/(πx)


def test_law_against_hand_values_and_dfki_parametrisation():
    """τ = −(b q̇ + f_c s(q̇/v_s)) at q̇ = v_s/√3, v_s, √3 v_s per joint; DFKI's cf·arctan(100 q̇) with f_c = (π/2) cf."""
    v_s = DEFAULT_SMOOTHING_VELOCITY
    qdot = np.array([v_s / math.sqrt(3.0), -v_s, math.sqrt(3.0) * v_s])
    b, f_c = (0.4, 0.1, 0.0), (0.3, 0.6, 0.9)
    by_hand = -np.array([0.4 * qdot[0] + 0.3 / 3.0, 0.1 * qdot[1] - 0.6 / 2.0, 0.9 * 2.0 / 3.0])
    np.testing.assert_allclose(friction_torque(qdot, b, f_c), by_hand, rtol=1e-14)
    np.testing.assert_allclose(FrictionParameters(b, f_c).generalized_force(qdot), by_hand, rtol=1e-14)
    # Scalars broadcast per joint; rows of samples.
    rows = np.array([[0.5, -0.5], [0.02, 3.0]])
    np.testing.assert_allclose(friction_torque(rows, 0.1, 0.2), friction_torque(rows, (0.1, 0.1), (0.2, 0.2)))
    # The DFKI benchmark's law, written independently: b q̇ + cf arctan(100 q̇), cf of either sign.
    cf = (0.093, -0.078)
    for speed in (0.0, 0.003, 0.01, 0.2, 5.0, -1.7):
        v = np.array([speed, -0.5 * speed])
        dfki = -(0.001 * v + np.array(cf) * np.arctan(100.0 * v))
        ours = friction_torque(v, 0.001, dfki_coulomb_friction(cf), allow_negative=True)
        np.testing.assert_allclose(ours, dfki, rtol=1e-13, atol=1e-17)
    assert DFKI_COULOMB_SCALE == pytest.approx(math.pi / 2)
    assert dfki_coulomb_friction(0.2) == pytest.approx(math.pi / 10)


def _eval(system, state: np.ndarray) -> np.ndarray:
    context = system.CreateDefaultContext()
    system.get_plant_state_input_port().FixValue(context, state)
    return system.get_generalized_force_output_port().Eval(context).copy()


def test_iiwa_friction_and_disturbances_give_the_same_torque_in_one_diagram():
    """``friction=FrictionParameters(b, f_c)`` and ``Disturbances(damping=b, coulomb_friction=f_c)`` on the same
    tracking diagram: their two JointFriction systems output the same force from the same plant state."""
    config = IiwaTrackingConfig(controller="nominal", duration_s=0.1, friction=FrictionParameters(B7, FC7),
                                disturbances=Disturbances(damping=B7, coulomb_friction=FC7))
    tracking = build_tracking_diagram(config)
    stated = tracking.diagram.GetSubsystemByName("friction")
    extra = tracking.diagram.GetSubsystemByName("disturbance_friction")
    context = tracking.diagram.CreateDefaultContext()
    plant_context = tracking.plant.GetMyMutableContextFromRoot(context)
    qdot = np.array([0.5, -0.01, 0.004, -2.0, 0.0, 0.01, 1.0])
    tracking.plant.SetVelocities(plant_context, qdot)
    one = stated.get_generalized_force_output_port().Eval(stated.GetMyContextFromRoot(context))
    two = extra.get_generalized_force_output_port().Eval(extra.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(one, two)
    np.testing.assert_allclose(one, friction_torque(qdot, B7, FC7), rtol=1e-15)
    force = tracking.plant.get_applied_generalized_force_input_port().Eval(plant_context)
    np.testing.assert_allclose(force, 2.0 * one, rtol=1e-14)


@pytest.mark.parametrize("b1, b2", [(5e-3, 5e-3), (0.02, 0.07)])
def test_pendubot_b1_b2_is_the_same_law_as_the_other_two(b1, b2):
    """The Pendubot's b1, b2 (Drake joint damping of the model) give the force of the law's viscous term, as
    ``FrictionParameters.of_pendubot`` and ``Disturbances(damping=(b1, b2))`` through JointFriction do."""
    params = PendubotParameters(b1=b1, b2=b2, gravity=0.0)  # joint damping is then the only force element
    plant = MultibodyPlant(1e-3)
    add_pendubot(plant, params)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    state = np.array([0.3, -0.4, 1.3, -0.6])
    plant.SetPositionsAndVelocities(context, state)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    joint_damping = forces.generalized_forces()
    from_model = _eval(JointFriction(2, FrictionParameters.of_pendubot(params)), state)
    from_disturbances = _eval(JointFriction(2, friction_parameters(Disturbances(damping=(b1, b2)), 2)), state)
    np.testing.assert_allclose(joint_damping, -np.array([b1, b2]) * state[2:], rtol=1e-12)
    np.testing.assert_allclose(from_model, joint_damping, rtol=1e-12)
    np.testing.assert_array_equal(from_disturbances, from_model)


def test_disturbance_stage_is_the_law_with_signed_values():
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(1e-3))
    add_iiwa7(plant)
    plant.Finalize()
    d = Disturbances(damping=-0.05, coulomb_friction=(0.2, -0.2, 0.0, 0.1, 0.1, 0.1, 0.1))
    port = add_generalized_force_disturbances(builder, plant, d)
    friction = port.get_system()
    state = np.r_[np.zeros(7), np.linspace(-1.0, 1.0, 7)]
    expected = friction_torque(state[7:], -0.05, d.coulomb_friction, allow_negative=True)
    np.testing.assert_allclose(_eval(friction, state), expected, rtol=1e-15)
    assert friction_parameters(Disturbances(), 7) is None


@pytest.mark.parametrize(("call", "match"), [
    (lambda: FrictionParameters(viscous=(0.1, -0.2), coulomb=(0.1, 0.1)),
     r"FrictionParameters\.viscous: expected .*>= 0 \[N·m·s/rad\].*, received \(0\.1, -0\.2\)"),
    (lambda: FrictionParameters(viscous=(0.1, 0.2), coulomb=-0.3),
     r"FrictionParameters\.coulomb: expected a finite scalar >= 0 \[N·m\].*, received -0\.3"),
    (lambda: FrictionParameters(viscous=(0.1, 0.2), coulomb=(0.1, 0.1, 0.1)),
     r"FrictionParameters\.coulomb: expected 2 values \(as many as viscous\), received \(0\.1, 0\.1, 0\.1\)"),
    (lambda: FrictionParameters(viscous=(0.1, float("nan")), coulomb=(0.1, 0.1)),
     r"FrictionParameters\.viscous: expected .*finite.*, received \(0\.1, nan\)"),
    (lambda: FrictionParameters(viscous=0.1, coulomb=0.2),
     r"FrictionParameters\.viscous: expected a sequence \(one value per joint\).*, received 0\.1"),
    (lambda: FrictionParameters(viscous=(0.1,), coulomb=(0.1,), smoothing_velocity=float("inf")),
     r"FrictionParameters\.smoothing_velocity: expected .*, received inf"),
    (lambda: FrictionParameters(viscous=(0.1,), coulomb=(0.1,), allow_negative="yes"),
     r"FrictionParameters\.allow_negative: expected .*, received 'yes'"),
    (lambda: friction_torque([0.1, 0.2], (0.1, 0.2, 0.3), 0.0),
     r"friction_torque\.viscous: expected 2 finite values >= 0 \[N·m·s/rad\], one per joint, "
     r"received \(0\.1, 0\.2, 0\.3\)"),
    (lambda: friction_torque([0.1, float("inf")], 0.1, 0.1), r"friction_torque\.qdot: expected a finite .*, received"),
    (lambda: friction_torque([0.1], -0.1, 0.1), r"friction_torque\.viscous: expected .*>= 0.*, received -0\.1"),
    (lambda: friction_torque([0.1], 0.1, 0.1, 0.0), r"friction_torque\.smoothing_velocity: expected .*, received 0"),
    (lambda: FrictionParameters((0.1, 0.2), (0.1, 0.1)).generalized_force(np.zeros(3)),
     r"FrictionParameters\.generalized_force\.qdot: expected an array of 2 velocities"),
    (lambda: FrictionParameters.of_pendubot({"b1": 0.1}), r"FrictionParameters\.of_pendubot\.params: expected"),
    (lambda: Disturbances(damping=float("inf")), r"Disturbances\.damping: expected .*, received inf"),
    (lambda: Disturbances(coulomb_smoothing_velocity=-0.01),
     r"Disturbances\.coulomb_smoothing_velocity: expected .*, received -0\.01"),
    (lambda: friction_parameters(Disturbances(damping=(0.1, 0.2, 0.3)), 2),
     r"Disturbances\.damping: expected a scalar or 2 values \(one per joint\), received \(0\.1, 0\.2, 0\.3\)"),
    (lambda: dfki_coulomb_friction(float("nan")), r"dfki_coulomb_friction\.cf: expected .*, received nan"),
    (lambda: Disturbances.from_dict({"coulomb_profile": "tanh", "coulomb_friction": 0.1}),
     r"Disturbances\.from_dict\.coulomb_profile: expected 'arctan'.*, received 'tanh'"),
])
def test_bad_inputs_name_the_parameter_the_expected_and_the_received_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_negative_coefficients_only_when_stated():
    signed = FrictionParameters(viscous=(-0.1, 0.1), coulomb=(0.2, -0.2), allow_negative=True)
    np.testing.assert_allclose(signed.generalized_force(np.array([1.0, 1.0])),
                               friction_torque([1.0, 1.0], (-0.1, 0.1), (0.2, -0.2), allow_negative=True))
    assert Disturbances(damping=-0.1).damping == -0.1  # the DFKI sweep's energy-injecting values
    assert friction_parameters(Disturbances(damping=-0.1), 2).allow_negative


def test_legacy_arctan_dict_is_converted_exactly():
    old = {"damping": 0.001, "coulomb_friction": [0.093, 0.078], "coulomb_profile": "arctan",
           "coulomb_smoothing_velocity": 0.01}
    new = Disturbances.from_dict(old)
    assert new.coulomb_friction == dfki_coulomb_friction((0.093, 0.078)) and new.coulomb_smoothing_velocity == 0.01
    v = np.array([0.05, -0.3])
    np.testing.assert_allclose(friction_parameters(new, 2).generalized_force(v),
                               -(0.001 * v + np.array([0.093, 0.078]) * np.arctan(v / 0.01)), rtol=1e-13)


def test_the_friction_page_examples_run():
    """docs/friction.md: its three code examples (one per way to state friction) run as written."""
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "friction.md").read_text()
    examples = [b for b in re.findall(r"```python\n(.*?)```", page, flags=re.DOTALL) if "# friction example" in b]
    assert len(examples) == 3
    for i, example in enumerate(examples):
        exec(compile(example, f"friction-example-{i + 1}", "exec"), {})  # noqa: S102 - the point is to run it
    assert "(2/π) · arctan(x)" in page and "0.01" in page and "re-learned online" in page
