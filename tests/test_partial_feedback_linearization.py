"""CollocatedPFLController and ReducedActuatedModel: one evaluation vs the plant's dynamics, saturation, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from fl_drake.controller.partial_feedback_linearization import CollocatedPFLController
from fl_drake.models import PendubotParameters, add_iiwa7, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.planning.residual_dynamics import PendubotDynamics, pendubot_parameters_from_plant
from fl_drake.residual.reduced_model import ReducedActuatedModel, actuated_and_passive_indices


def _pendubot(time_step: float = 0.0) -> MultibodyPlant:
    plant = MultibodyPlant(time_step)
    add_pendubot(plant)
    plant.Finalize()
    return plant


def _evaluate(controller, x, u, eps):
    context = controller.CreateDefaultContext()
    controller.get_estimated_state_input_port().FixValue(context, x)
    controller.get_acceleration_command_input_port().FixValue(context, [u])
    controller.get_residual_input_port().FixValue(context, [eps])
    actuation = controller.get_actuation_output_port().Eval(context)
    return actuation, controller.get_saturated_output_port().Eval(context)[0]


def _plant_acceleration(plant, x, actuation):
    """q̈ = M⁻¹(B τ + τ_g − C v − b v) written independently of the controller's inverse-dynamics path."""
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    M = plant.CalcMassMatrix(context)
    Cv = plant.CalcBiasTerm(context)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    damping = np.array([plant.GetJointByName(n).GetDampingVector(context)[0] for n in ("shoulder", "elbow")])
    rhs = plant.MakeActuationMatrix() @ actuation + tau_g - Cv - damping * x[2:]
    return np.linalg.solve(M, rhs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pfl_with_true_model_gives_commanded_actuated_acceleration(seed):
    plant = _pendubot()
    controller = CollocatedPFLController(plant, torque_limit=[100.0])  # no clipping in this check
    rng = np.random.default_rng(seed)
    x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.uniform(-2, 2, 2)]
    u = rng.uniform(-3, 3)
    actuation, saturated = _evaluate(controller, x, u, 0.0)
    assert saturated == 0.0
    qdd = _plant_acceleration(plant, x, actuation)
    assert abs(qdd[0] - u) < 1e-9


def test_residual_adds_to_the_torque_and_saturation_clips():
    plant = _pendubot()
    controller = CollocatedPFLController(plant)
    x = np.array([0.3, -0.2, 0.1, 0.4])
    base, _ = _evaluate(controller, x, 1.0, 0.0)
    shifted, _ = _evaluate(controller, x, 1.0, 0.25)
    assert shifted[0] - base[0] == pytest.approx(0.25, abs=1e-12)
    clipped, flag = _evaluate(controller, x, 1e4, 0.0)
    assert clipped[0] == pytest.approx(PendubotParameters().torque_limit)
    assert flag == 1.0


def test_reduced_terms_match_the_closed_form_of_a_perturbed_model():
    plant = _pendubot()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.3, 3, distribution="signs")
    model = ReducedActuatedModel(plant, context)
    closed_form = PendubotDynamics(pendubot_parameters_from_plant(plant, context))
    for x in ([0.1, 0.2, 0.3, -0.4], [2.5, -1.0, 3.0, 1.0]):
        M_bar, n_bar = model.terms(np.array(x))
        m_ref, n_ref = closed_form.reduced_actuated_terms(np.array(x))
        assert M_bar[0, 0] == pytest.approx(m_ref, rel=1e-12)
        assert n_bar[0] == pytest.approx(n_ref, rel=1e-10, abs=1e-12)


def test_reduced_terms_memo_changes_no_result():
    # more states than the memo holds, each asked twice and out of order: always the closed form's terms, read-only
    plant = _pendubot()
    model = ReducedActuatedModel(plant)
    closed_form = PendubotDynamics(pendubot_parameters_from_plant(plant, plant.CreateDefaultContext()))
    rng = np.random.default_rng(4)
    states = rng.uniform(-3.0, 3.0, (ReducedActuatedModel.MEMO_SIZE + 3, 4))
    for x in [*states, *states[::-1], *states]:
        M_bar, n_bar = model.terms(x)
        m_ref, n_ref = closed_form.reduced_actuated_terms(x)
        assert M_bar[0, 0] == pytest.approx(m_ref, rel=1e-12)
        assert n_bar[0] == pytest.approx(n_ref, rel=1e-10, abs=1e-12)
        assert not M_bar.flags.writeable and not n_bar.flags.writeable
    model.clear_memo()
    assert model.terms(states[0])[0][0, 0] == pytest.approx(closed_form.reduced_actuated_terms(states[0])[0])


def test_ports_are_direct_feedthrough():
    controller = CollocatedPFLController(_pendubot())
    for port in (controller.get_estimated_state_input_port(), controller.get_acceleration_command_input_port(),
                 controller.get_residual_input_port()):
        assert controller.HasDirectFeedthrough(port.get_index(), controller.get_actuation_output_port().get_index())
    actuated, passive = actuated_and_passive_indices(_pendubot())
    assert actuated.tolist() == [0] and passive.tolist() == [1]


def test_fully_actuated_plant_is_rejected():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="underactuated"):
        CollocatedPFLController(plant)


def test_bad_torque_limit_is_rejected():
    with pytest.raises(ValueError, match="torque_limit"):
        CollocatedPFLController(_pendubot(), torque_limit=[-1.0])


def _acrobot(params: PendubotParameters) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, params, actuated_joint=1)
    plant.Finalize()
    return plant


@pytest.mark.parametrize("seed", [0, 1])
def test_the_acrobot_pfl_gives_the_commanded_elbow_acceleration(seed):
    # the same controller on the plant with the elbow actuated: the layout comes from the actuation matrix
    params = PendubotParameters.dfki_c0()
    plant = _acrobot(params)
    controller = CollocatedPFLController(plant, torque_limit=[100.0])
    assert controller.actuated_indices.tolist() == [1] and controller.passive_indices.tolist() == [0]
    rng = np.random.default_rng(seed)
    x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.uniform(-2, 2, 2)]
    u = rng.uniform(-3, 3)
    actuation, saturated = _evaluate(controller, x, u, 0.0)
    assert saturated == 0.0
    closed_form = PendubotDynamics(params, actuated_joint=1)
    assert actuation[0] == pytest.approx(closed_form.pfl_torque(x, u), rel=1e-10, abs=1e-12)
    qdd = _plant_acceleration(plant, x, actuation)
    assert abs(qdd[1] - u) < 1e-9
    assert qdd[0] == pytest.approx(closed_form.passive_acceleration_prediction(x, u), abs=1e-9)


def test_acrobot_reduced_terms_match_the_closed_form_of_a_perturbed_model():
    plant = _acrobot(PendubotParameters(b1=0.02, b2=0.03))
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.3, 4, distribution="signs")
    model = ReducedActuatedModel(plant, context)
    closed_form = PendubotDynamics(pendubot_parameters_from_plant(plant, context), actuated_joint=1)
    for x in ([0.1, 0.2, 0.3, -0.4], [2.5, -1.0, 3.0, 1.0]):
        M_bar, n_bar = model.terms(np.array(x))
        m_ref, n_ref = closed_form.reduced_actuated_terms(np.array(x))
        assert M_bar[0, 0] == pytest.approx(m_ref, rel=1e-12)
        assert n_bar[0] == pytest.approx(n_ref, rel=1e-10, abs=1e-12)
