"""Tests of fl_drake.config.disturbances: defaults, validation, per-joint sizes, delay periods, pulses, JSON/pickle."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from fl_drake.config.disturbances import (
    Disturbances,
    ParameterScaling,
    TorquePulse,
    random_torque_pulses,
)


def test_default_is_no_disturbance_and_cheap():
    d = Disturbances()
    assert d.active == ()
    assert d.torque_response == 1.0 and d.delay_s == 0.0 and d.pulses == () and len(d.plant_scaling) == 0
    blob = pickle.dumps(d)
    assert len(blob) < 1000 and pickle.loads(blob) == d
    assert json.loads(json.dumps(d.as_dict()))["coulomb_smoothing_velocity"] is None  # the law's 0.01 rad/s
    assert "coulomb_profile" not in d.as_dict()  # one friction law (docs/friction.md)


def test_round_trip_pickle_json_hash_and_immutability():
    d = Disturbances(position_noise_std=(1e-3, 2e-3), velocity_noise_std=0.3, delay_s=0.004, torque_noise_std=0.5,
                     torque_response=1.5, damping=(-0.1, 0.05), coulomb_friction=(0.2, -0.2),
                     coulomb_smoothing_velocity=0.02, rotor_inertia=1e-4, gear_ratio=6,
                     pulses=(TorquePulse(1, 2.0, 0.05, -3.0),),
                     plant_scaling={"m2": 1.25, "iiwa_link_7.mass": 1.3}, seed=7)
    assert d.coulomb_smoothing_velocity == 0.02 and d.gear_ratio == 6.0 and isinstance(d.gear_ratio, float)
    assert isinstance(d.plant_scaling, ParameterScaling) and d.plant_scaling["m2"] == 1.25
    assert pickle.loads(pickle.dumps(d)) == d and hash(pickle.loads(pickle.dumps(d))) == hash(d)
    assert Disturbances.from_dict(json.loads(json.dumps(d.as_dict()))) == d
    assert set(d.active) == {"position_noise_std", "velocity_noise_std", "delay_s", "torque_noise_std",
                             "torque_response", "damping", "coulomb_friction", "rotor_inertia", "pulses",
                             "plant_scaling"}
    with pytest.raises(AttributeError):
        d.plant_scaling._items = ()
    with pytest.raises(TypeError):
        d.plant_scaling["m2"] = 2.0
    source = {"m2": 1.25}
    e = Disturbances(plant_scaling=source)
    source["m2"] = 9.0
    assert e.plant_scaling["m2"] == 1.25  # a copy, not a view of the caller's dict
    assert dict(e.plant_scaling.pendubot) == {"m2": 1.25} and len(e.plant_scaling.bodies) == 0


def test_per_joint_broadcast_and_size_check():
    d = Disturbances(damping=0.1, coulomb_friction=(0.1, 0.2))
    np.testing.assert_array_equal(d.per_joint("damping", 3), [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(d.per_joint("coulomb_friction", 2), [0.1, 0.2])
    with pytest.raises(ValueError, match=r"Disturbances\.coulomb_friction: expected a scalar or 7 values"):
        d.per_joint("coulomb_friction", 7)
    with pytest.raises(ValueError, match="name"):
        d.per_joint("seed", 2)


def test_delay_steps_whole_periods():
    assert Disturbances(delay_s=0.04).delay_steps(0.002) == 20
    assert Disturbances(delay_s=0.014).delay_steps(0.002) == 7  # DFKI's int() would give 6
    assert Disturbances(delay_s=0.0).delay_steps(1e-3) == 0
    with pytest.raises(ValueError, match=r"Disturbances\.delay_s: expected a whole number of control periods"):
        Disturbances(delay_s=0.0015).delay_steps(1e-3)
    with pytest.raises(ValueError, match="period_s"):
        Disturbances(delay_s=0.001).delay_steps(0.0)


def test_torque_pulse_value_closed_form():
    pulse = TorquePulse(joint=1, time_s=2.0, width_s=0.1, amplitude=-3.0)
    assert pulse.value(2.0) == -3.0
    assert pulse.value(2.1) == pytest.approx(-3.0 * math.exp(-0.5))
    np.testing.assert_allclose(pulse.value(np.array([1.8, 2.2])), -3.0 * math.exp(-2.0) * np.ones(2), rtol=1e-14)


def test_random_pulses_follow_the_benchmark_draw():
    pulses = random_torque_pulses(3)
    assert pulses == random_torque_pulses(3) and pulses != random_torque_pulses(4)
    assert len(pulses) == 6 and sorted(p.joint for p in pulses) == [0, 0, 0, 1, 1, 1]
    times = np.array([p.time_s for p in pulses])
    assert np.all(np.diff(times) >= 1.0) and times[0] >= 1.0
    # Last centre: at most N·(d + w) with w = (10 − 7·1)/6 = 0.5, i.e. 9 s.
    assert times[-1] <= 6 * 1.5 + 1e-12
    many = [p for seed in range(200) for p in random_torque_pulses(seed)]
    widths = np.array([p.width_s for p in many])
    magnitudes = np.array([abs(p.amplitude) for p in many])
    signs = np.sign([p.amplitude for p in many])
    assert widths.min() >= 0.05 and widths.max() <= 0.1 and magnitudes.min() >= 0.5 and magnitudes.max() <= 5.0
    # Uniform draws: mean within 4 standard errors of the interval's middle; both signs about equally often.
    n = len(many)
    assert abs(widths.mean() - 0.075) < 4 * 0.05 / math.sqrt(12 * n)
    assert abs(magnitudes.mean() - 2.75) < 4 * 4.5 / math.sqrt(12 * n)
    assert abs(signs.mean()) < 4 / math.sqrt(n)
    shoulder_only = random_torque_pulses(3, joints=(0,))
    assert shoulder_only == tuple(p for p in pulses if p.joint == 0)
    rng_pulses = random_torque_pulses(np.random.default_rng(5), num_joints=7, per_joint=1, duration_s=20.0)
    assert sorted(p.joint for p in rng_pulses) == list(range(7))


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"position_noise_std": -1e-3}, "position_noise_std"),
    ({"position_noise_std": "abc"}, "position_noise_std"),
    ({"velocity_noise_std": (0.1, float("nan"))}, "velocity_noise_std"),
    ({"delay_s": -0.001}, "delay_s"),
    ({"delay_s": True}, "delay_s"),
    ({"torque_noise_std": -0.1}, "torque_noise_std"),
    ({"torque_response": 0.0}, "torque_response"),
    ({"torque_response": 2.5}, "torque_response"),
    ({"torque_response": (1.0, 2.1)}, "torque_response"),
    ({"damping": float("inf")}, "damping"),
    ({"coulomb_friction": None}, "coulomb_friction"),
    ({"coulomb_smoothing_velocity": 0.0}, "coulomb_smoothing_velocity"),
    ({"rotor_inertia": -1e-5}, "rotor_inertia"),
    ({"gear_ratio": 0.0}, "gear_ratio"),
    ({"pulses": (1.0,)}, "pulses"),
    ({"pulses": "pulse"}, "pulses"),
    ({"plant_scaling": {"m3": 1.1}}, "plant_scaling"),
    ({"plant_scaling": {"link.weight": 1.1}}, "plant_scaling"),
    ({"plant_scaling": {"m2": 0.0}}, "plant_scaling"),
    ({"plant_scaling": [("m2", 1.1)]}, "plant_scaling"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
])
def test_bad_fields(kwargs, field):
    with pytest.raises(ValueError, match=rf"Disturbances\.{field}"):
        Disturbances(**kwargs)


def test_bad_pulses_and_generator_arguments():
    with pytest.raises(ValueError, match=r"TorquePulse\.joint"):
        TorquePulse(-1, 1.0, 0.1, 1.0)
    with pytest.raises(ValueError, match=r"TorquePulse\.width_s"):
        TorquePulse(0, 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"TorquePulse\.amplitude"):
        TorquePulse(0, 1.0, 0.1, "big")
    with pytest.raises(ValueError, match="duration_s"):
        random_torque_pulses(0, duration_s=7.0)  # needs > (6 + 1) · 1 s
    with pytest.raises(ValueError, match="width_range_s"):
        random_torque_pulses(0, width_range_s=(0.1, 0.05))
    with pytest.raises(ValueError, match="seed"):
        random_torque_pulses(-2)
    with pytest.raises(ValueError, match="from_dict"):
        Disturbances.from_dict({"delay": 0.01})


def test_dfki_c0_unmodeled_preset():
    d = Disturbances.dfki_c0_unmodeled()
    # DFKI's cf = (0.093, 0.078) of cf·arctan(100 q̇) is the level (π/2)·cf in the one law.
    assert d.coulomb_friction == pytest.approx((0.093 * math.pi / 2, 0.078 * math.pi / 2), rel=1e-15)
    assert d.rotor_inertia == 9.937e-5 and d.gear_ratio == 6.0 and d.coulomb_smoothing_velocity is None
    with pytest.raises(TypeError):
        Disturbances(coulomb_profile="arctan")  # one law: no profile any more
