"""Nominal models from perturbed inertial parameters: bounds, validity, determinism, identity at zero error."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from fl_drake.models import add_iiwa7, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters


def _plant(add) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add(plant)
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def iiwa() -> MultibodyPlant:
    return _plant(add_iiwa7)


def _is_physical(inertia: np.ndarray) -> bool:
    moments = np.linalg.eigvalsh(inertia)
    a, b, c = moments
    return bool(a > 0 and a + b >= c - 1e-15 and np.allclose(inertia, inertia.T))


def test_deterministic_per_seed_and_different_across_seeds(iiwa):
    records = []
    for seed in (3, 3, 4):
        context = iiwa.CreateDefaultContext()
        perturb_inertial_parameters(iiwa, context, 0.2, np.random.default_rng(seed))
        records.append(iiwa.CalcMassMatrix(context))
    np.testing.assert_array_equal(records[0], records[1])
    assert not np.allclose(records[0], records[2])
    context = iiwa.CreateDefaultContext()
    perturb_inertial_parameters(iiwa, context, 0.2, 3)  # an int seed is the same as default_rng(seed)
    np.testing.assert_array_equal(iiwa.CalcMassMatrix(context), records[0])


def test_within_bounds_and_physically_valid_for_1000_seeds(iiwa):
    error = 0.3
    context = iiwa.CreateDefaultContext()
    defaults = context.Clone()
    for seed in range(1000):
        context.SetTimeStateAndParametersFrom(defaults)
        record = perturb_inertial_parameters(iiwa, context, error, seed)
        assert len(record.bodies) == 7 and record.bodies[0].body == "iiwa_link_1"
        for body in record.bodies:
            assert abs(body.nominal_mass / body.true_mass - 1) <= error + 1e-12
            assert np.all(np.abs(body.nominal_com - body.true_com) <= error * np.abs(body.true_com) + 1e-15)
            true_moments = np.linalg.eigvalsh(body.true_inertia)
            nominal_moments = np.linalg.eigvalsh(body.nominal_inertia)
            assert np.all(np.abs(nominal_moments / true_moments - 1) <= error + 1e-9)
            assert _is_physical(body.nominal_inertia)
            spatial = iiwa.GetBodyByName(body.body).CalcSpatialInertiaInBodyFrame(context)
            assert spatial.IsPhysicallyValid()
            assert spatial.get_mass() == pytest.approx(body.nominal_mass)


def test_full_spatial_inertia_is_set_not_only_the_mass():
    plant = _plant(add_pendubot)
    context = plant.CreateDefaultContext()
    record = perturb_inertial_parameters(plant, context, 0.3, 1, distribution="signs")
    for body in record.bodies:
        assert abs(body.mass_ratio - 1) == pytest.approx(0.3)
        nominal_com = np.array(plant.GetBodyByName(body.body).CalcSpatialInertiaInBodyFrame(context).get_com())
        np.testing.assert_allclose(nominal_com, body.nominal_com)
        ratios = np.linalg.eigvalsh(body.nominal_inertia) / np.linalg.eigvalsh(body.true_inertia)
        np.testing.assert_allclose(np.abs(ratios - 1), 0.3, atol=1e-9)  # equal moments scale together here
    rows = record.as_rows()
    assert rows[0]["body"] == "link1" and len(rows[0]["true_com"]) == 3


def test_zero_error_reproduces_true_dynamics_exactly(iiwa):
    true_context = iiwa.CreateDefaultContext()
    nominal_context = iiwa.CreateDefaultContext()
    perturb_inertial_parameters(iiwa, nominal_context, 0.0, 7)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-2, 2, 7)
        for ctx in (true_context, nominal_context):
            iiwa.SetPositions(ctx, q)
        np.testing.assert_allclose(iiwa.CalcMassMatrix(nominal_context), iiwa.CalcMassMatrix(true_context),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(iiwa.CalcGravityGeneralizedForces(nominal_context),
                                   iiwa.CalcGravityGeneralizedForces(true_context), rtol=1e-14, atol=1e-13)


def test_other_contexts_and_unselected_bodies_are_untouched(iiwa):
    untouched = iiwa.CreateDefaultContext()
    context = iiwa.CreateDefaultContext()
    record = perturb_inertial_parameters(iiwa, context, 0.2, 0, bodies=["iiwa_link_2"])
    assert [b.body for b in record.bodies] == ["iiwa_link_2"]
    link3 = iiwa.GetBodyByName("iiwa_link_3")
    assert link3.get_mass(context) == link3.get_mass(untouched)
    assert iiwa.GetBodyByName("iiwa_link_2").get_mass(untouched) == pytest.approx(2.7258)


@pytest.mark.parametrize("error", [-0.1, 1.0, 1.5, float("nan")])
def test_bad_relative_error(iiwa, error):
    with pytest.raises(ValueError, match=r"relative_error: expected a value in \[0, 1\), received"):
        perturb_inertial_parameters(iiwa, iiwa.CreateDefaultContext(), error, 0)


def test_bad_body_and_distribution(iiwa):
    with pytest.raises(ValueError, match="bodies: .*unknown 'elbow_link'"):
        perturb_inertial_parameters(iiwa, iiwa.CreateDefaultContext(), 0.1, 0, bodies=["elbow_link"])
    with pytest.raises(ValueError, match="distribution: expected 'uniform' or 'signs', received 'normal'"):
        perturb_inertial_parameters(iiwa, iiwa.CreateDefaultContext(), 0.1, 0, distribution="normal")
