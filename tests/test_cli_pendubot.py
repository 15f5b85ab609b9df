"""``fl-drake pendubot``: one default per setting (the config's), choices from the enums, the config it builds."""

from __future__ import annotations

import argparse

import pytest

from fl_drake.choices import Distribution, PlannerCost, values
from fl_drake.cli import build_parser
from fl_drake.cli.pendubot import config_from_args
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.models import PendubotParameters


def _parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(["pendubot", *argv])


def test_defaults_are_the_configs():
    args = _parse()
    default = PendubotSwingUpConfig()
    assert (args.mismatch, args.seed, args.max_iterations) == (default.mismatch, default.seed, default.max_iterations)
    assert args.distribution == default.distribution
    config = config_from_args(args)
    assert config.planning == default.planning and config.sensing == default.sensing
    assert config.trial_settings == default.trial_settings and config.offline == default.offline
    assert config.true_parameters == PendubotParameters()


def test_choices_come_from_the_enums_and_reach_theconfig_from_args():
    for cost in values(PlannerCost):
        assert _parse("--cost", cost).cost == cost
    for distribution in values(Distribution):
        assert _parse("--distribution", distribution).distribution == distribution
    config = config_from_args(_parse("--robot", "dfki_c0", "--cost", "effort", "--encoder-bits", "16", "--perturbation",
                            "uniform"))
    assert config.true_parameters == PendubotParameters.dfki_c0()
    assert config.planning.planner.cost is PlannerCost.EFFORT and config.sensing.encoder_bits == 16
    assert config.planning.seed_cost == PendubotSwingUpConfig().planning.seed_cost  # only the cost changed
    assert config.distribution is Distribution.UNIFORM


def test_bad_values_are_rejected():
    with pytest.raises(SystemExit):
        _parse("--cost", "cheapest")
    with pytest.raises(ValueError, match="PendubotSwingUpConfig.mismatch"):
        config_from_args(_parse("--mismatch", "1.5"))


def test_paper_flag_and_disturbance_flags_reach_the_config():
    config = config_from_args(_parse("--paper", "--torque-noise", "0.2", "--delay", "0.002", "--damping", "-0.05",
                                     "--seed", "4"))
    assert not config.offline.trial_data.refit_nominal and config.actuated.acceleration_input == "measured"
    assert config.planning.planner.cost == "effort" and config.planning.seed_cost is None
    d = config.disturbances
    assert (d.torque_noise_std, d.delay_s, d.damping, d.seed) == (0.2, 0.002, -0.05, 4)
    assert config_from_args(_parse()).offline.trial_data.refit_nominal  # the default loop refits the model


def test_global_protocol_flags():
    args = _parse("--global-protocol", "--library-starts", "4")
    assert args.global_protocol and args.library_starts == 4
    assert not _parse().global_protocol and _parse().library_starts == 6
    assert _parse().library_growth is None and _parse("--library-growth", "3").library_growth == 3
    acrobot = build_parser().parse_args(["acrobot", "--global-protocol"])
    assert acrobot.global_protocol and acrobot.robot_kind == "acrobot"
