"""A learned swing-up policy you can keep: :class:`SwingUpPolicy` (save / load) and :func:`run_policy_trial`.

A policy is what one trial of the learning loop executed: the plan and its feedback schedule (plain arrays), the ε_a
GP the trial started from, the ε_u GP the plan was made with, the nominal parameters the controller assumes and the
:class:`~fl_drake.experiments.pendubot_settings.TrialSettings` it was learned with (period, sensing, estimator, ε_a,
success criteria). :meth:`SwingUpPolicy.save` writes a directory of ``policy.json`` (settings and parameters),
``plan.npz``, ``schedule.npz`` (and ``library.npz`` with a library of any-start plans; arrays, no pickle) and the
GPs in their own versioned format (:meth:`~fl_drake.learning.OnlineGaussianProcess.save`); no pydrake object is
stored. :func:`run_policy_trial` runs one trial of a policy on any true Pendubot with any disturbances, with the
online ε_a on or frozen, and returns the benchmark's record: the 2-ms grid over 10 s, the loop's ``success`` and the
benchmark's ``benchmark_success``, and the v2 leaderboard score. :class:`PolicyTrialConfig` is the picklable form
for sweeps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from fl_drake import _validation as v
from fl_drake.analysis import LeaderboardScores, resample_record
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.diagrams.swingup import SwingUpTrialConfig
from fl_drake.experiments._pendubot_defaults import default_actuated_learning
from fl_drake.experiments.pendubot_results import TrialOutcome, TrialRecord, evaluate_trial
from fl_drake.experiments.pendubot_settings import SuccessCriteria, TrialSettings
from fl_drake.experiments.pendubot_trial import run_swingup_trial
from fl_drake.learning import GPConfig, OnlineGaussianProcess
from fl_drake.models import PendubotParameters
from fl_drake.planning.plan import SwingUpPlan
from fl_drake.planning.stabilization import FeedbackSchedule
from fl_drake.planning.swingup_library import SwingUpLibrary

__all__ = ["PolicyTrialConfig", "PolicyTrialRecord", "SwingUpPolicy", "run_policy_trial", "run_policy_trial_config"]

FORMAT_NAME = "fl_drake.SwingUpPolicy"
FORMAT_VERSION = 1
_LIBRARY_FILE = "library.npz"
_GP_FILES = {"actuated_gp": "actuated_gp.npz", "passive_gp": "passive_gp.npz"}


def _plain(value: object) -> object:
    """A config value as JSON data (enums as values, tuples as lists, nested GPConfig as its dict)."""
    if isinstance(value, GPConfig):
        return value.to_dict()
    if hasattr(value, "__dataclass_fields__"):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(x) for x in value]
    if isinstance(value, str):
        return str(value)
    return value


def _learning_from(data: dict) -> ResidualLearningConfig:
    """The stored ε_a settings; a field the file predates takes the Pendubot's default
    (:func:`~fl_drake.experiments._pendubot_defaults.default_actuated_learning`)."""
    data = dict(data)
    if data.get("gp") is not None:
        data["gp"] = GPConfig(**data["gp"])
    return replace(default_actuated_learning(), **data)


@dataclass(frozen=True, eq=False)
class SwingUpPolicy:
    """A swing-up policy learned by :func:`~fl_drake.experiments.run_pendubot_swingup` (or ``run_acrobot_swingup``).

    Attributes
    ----------
    plan : SwingUpPlan
        The swing-up plan (knot arrays).
    schedule : FeedbackSchedule
        The TVLQR gains along it and the goal LQR (arrays).
    actuated_gp : OnlineGaussianProcess or None
        The ε_a GP a trial starts from (input (q, q̇, q̈_a or u), output [N·m]); None = no ε_a. The policy of a
        successful learning run holds the dataset its successful trial *ended* with (what a frozen replay,
        ``learn_online=False``, predicts from; before, it held the empty GP that trial started from, so a frozen
        replay had no ε_a at all -- the cause of the frozen policy's 0 of 50 under torque pulses).
    passive_gp : OnlineGaussianProcess or None
        The ε_u GP the plan was made with (input (q, q̇, q̈_a), output [rad/s²]).
    nominal_parameters : PendubotParameters
        The model the controller assumes.
    settings : TrialSettings
        The settings it was learned with and every trial of it uses: period, sensor, estimator, ε_a training pairs,
        success criteria (stored resolved, :meth:`~fl_drake.experiments.pendubot_settings.TrialSettings.resolved`).
    learned_on : PendubotParameters or None
        The true Pendubot it was learned on (the default true plant of :func:`run_policy_trial`).
    actuated_joint : int
        The robot: 0 = the shoulder carries the torque (the Pendubot, default), 1 = the elbow (the acrobot,
        :func:`~fl_drake.experiments.run_acrobot_swingup`). Its trials, controller and scores follow it.
    library : SwingUpLibrary or None
        Swing-ups planned ahead from a grid of start states (:func:`~fl_drake.experiments.any_start_policy`): the
        controller then starts from any state (:class:`~fl_drake.controller.LibraryStabilizer`). None (default):
        the plan from its start only (:class:`~fl_drake.controller.TrajectoryStabilizer`).
    """

    plan: SwingUpPlan
    schedule: FeedbackSchedule
    actuated_gp: OnlineGaussianProcess | None
    passive_gp: OnlineGaussianProcess | None
    nominal_parameters: PendubotParameters
    settings: TrialSettings = field(default_factory=TrialSettings)
    learned_on: PendubotParameters | None = None
    actuated_joint: int = 0
    library: SwingUpLibrary | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        v.instance(o, "plan", self.plan, SwingUpPlan)
        v.instance(o, "schedule", self.schedule, FeedbackSchedule)
        v.instance(o, "actuated_gp", self.actuated_gp, OnlineGaussianProcess, optional=True)
        v.instance(o, "passive_gp", self.passive_gp, OnlineGaussianProcess, optional=True)
        v.instance(o, "nominal_parameters", self.nominal_parameters, PendubotParameters)
        v.instance(o, "settings", self.settings, TrialSettings)
        object.__setattr__(self, "settings", self.settings.trial_settings.resolved())
        v.instance(o, "learned_on", self.learned_on, PendubotParameters, optional=True)
        object.__setattr__(self, "actuated_joint", v.integer(o, "actuated_joint", self.actuated_joint, 0, 1))
        v.instance(o, "library", self.library, SwingUpLibrary, optional=True)

    def trial_config(self, *, true_parameters: PendubotParameters | None = None,
                     disturbances: Disturbances | None = None, learn_online: bool = True,
                     seed: int = 0, plant_time_step_s: float | None = None,
                     any_start: bool = False) -> SwingUpTrialConfig:
        """The :class:`~fl_drake.diagrams.SwingUpTrialConfig` of one trial of this policy, from rest hanging down.

        Parameters
        ----------
        true_parameters : PendubotParameters, optional
            The simulated robot; None = the robot the policy was learned on (else its nominal model).
        disturbances : Disturbances, optional
            Conditions the policy is not told about; None = none.
        learn_online : bool
            Keep learning ε_a during the trial (False = the policy's ε_a GP frozen).
        seed : int
            Seed of the encoder noise (>= 0).
        plant_time_step_s : float or None
            Time step of the simulated true plant [s] (None = the period; 0 = continuous).
        any_start : bool
            True: the any-start controller of the policy's plan library (``library``, required): it enters a
            plan that passes near and, when the robot leaves it (a push, an effect the plan does not know), re-enters
            another or goes home (:class:`~fl_drake.controller.LibraryStabilizer`). False (default): the plan alone
            (:class:`~fl_drake.controller.TrajectoryStabilizer`), library or not.

        Raises
        ------
        ValueError
            For ``any_start`` without a library.
        """
        if v.boolean("SwingUpPolicy.trial_config", "any_start", any_start) and self.library is None:
            raise v.fail("SwingUpPolicy.trial_config", "any_start", "False for a policy without a plan library "
                         "(fl_drake.experiments.any_start_policy makes one)", any_start)
        true = true_parameters or self.learned_on or self.nominal_parameters
        return SwingUpTrialConfig(true_parameters=true, nominal_parameters=self.nominal_parameters,
                                  schedule=self.schedule, settings=self.settings, actuated_gp=self.actuated_gp,
                                  learn_online=learn_online, plant_time_step_s=plant_time_step_s,
                                  disturbances=Disturbances() if disturbances is None else disturbances, seed=seed,
                                  actuated_joint=self.actuated_joint, library=self.library if any_start else None)

    def save(self, path: str | Path) -> Path:
        """Write the policy to the directory ``path`` (created; files in it are replaced).

        Parameters
        ----------
        path : str or Path
            Directory.

        Returns
        -------
        Path
            The directory.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        np.savez(folder / "plan.npz", **self.plan.to_arrays())
        np.savez(folder / "schedule.npz", **{f.name: np.asarray(getattr(self.schedule, f.name))
                                              for f in fields(FeedbackSchedule)})
        gps = {}
        for name, filename in _GP_FILES.items():
            gp = getattr(self, name)
            if gp is not None:
                gp.save(folder / filename, metadata={"policy": FORMAT_NAME, "role": name,
                                                     "period_s": self.settings.period_s})
                gps[name] = filename
        library = folder / _LIBRARY_FILE
        if self.library is not None:
            np.savez(library, **self.library.to_arrays())
        elif library.exists():
            library.unlink()
        settings = self.settings
        meta = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "period_s": settings.period_s,
                "nominal_parameters": self.nominal_parameters.as_dict(),
                "learned_on": None if self.learned_on is None else self.learned_on.as_dict(),
                "sensing": _plain(settings.sensing), "estimator": _plain(settings.estimator),
                "actuated": _plain(settings.actuated), "criteria": _plain(settings.criteria),
                "actuated_joint": self.actuated_joint, "gps": gps}
        (folder / "policy.json").write_text(json.dumps(meta, indent=2))
        return folder

    @classmethod
    def load(cls, path: str | Path) -> SwingUpPolicy:
        """Read a policy written by :meth:`save`.

        Parameters
        ----------
        path : str or Path
            The directory.

        Raises
        ------
        ValueError
            If the directory holds no policy of this format and version (or a GP file is unusable,
            :class:`~fl_drake.learning.GPFileError`).
        """
        folder = Path(path)
        try:
            meta = json.loads((folder / "policy.json").read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"path: expected a directory written by SwingUpPolicy.save, received {str(folder)!r} "
                             f"({error})") from None
        if meta.get("format") != FORMAT_NAME or meta.get("version") != FORMAT_VERSION:
            raise ValueError(f"path: expected a {FORMAT_NAME} version {FORMAT_VERSION}, received format "
                             f"{meta.get('format')!r} version {meta.get('version')!r} in {str(folder)!r}")
        with np.load(folder / "plan.npz", allow_pickle=False) as data:
            plan = SwingUpPlan.from_arrays({k: data[k] for k in data.files})
        with np.load(folder / "schedule.npz", allow_pickle=False) as data:
            schedule = FeedbackSchedule(**{k: data[k].copy() for k in data.files})
        gps = {name: OnlineGaussianProcess.load(folder / filename) for name, filename in meta["gps"].items()}
        library = None
        if (folder / _LIBRARY_FILE).exists():
            with np.load(folder / _LIBRARY_FILE, allow_pickle=False) as data:
                library = SwingUpLibrary.from_arrays({k: data[k] for k in data.files})
        learned_on = meta.get("learned_on")
        settings = TrialSettings(period_s=meta["period_s"], sensing=SensingConfig(**meta["sensing"]),
                                 estimator=EstimatorConfig(**meta["estimator"]),
                                 actuated=_learning_from(meta["actuated"]),
                                 criteria=SuccessCriteria(**meta.get("criteria", {})))
        return cls(plan=plan, schedule=schedule, actuated_gp=gps.get("actuated_gp"), passive_gp=gps.get("passive_gp"),
                   nominal_parameters=PendubotParameters(**meta["nominal_parameters"]), settings=settings,
                   learned_on=None if learned_on is None else PendubotParameters(**learned_on),
                   # a file written before the acrobot: a Pendubot; before the library: none
                   actuated_joint=meta.get("actuated_joint", 0), library=library)


@dataclass(frozen=True, kw_only=True)
class PolicyTrialRecord:
    """One trial of a policy, on the benchmark's grid.

    Attributes
    ----------
    times : numpy.ndarray
        (N,) the 2-ms grid 0, 0.002, …, 9.998 s (N = 5000 for a 10-s trial).
    states : numpy.ndarray
        (N, 4) true state (q1, q2, q̇1, q̇2) [rad, rad/s].
    torques : numpy.ndarray
        (N,) actuated-joint torque (the Pendubot's shoulder, the acrobot's elbow) applied over [t_k, t_k+1) [N·m].
    record : TrialRecord
        The full-rate logs.
    outcome : TrialOutcome
        Its metrics (:func:`~fl_drake.experiments.pendubot_results.evaluate_trial` with the policy's criteria).
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    record: TrialRecord
    outcome: TrialOutcome

    @property
    def success(self) -> bool:
        """The loop's criterion (the policy's :class:`~fl_drake.experiments.pendubot_settings.SuccessCriteria`):
        within the goal tolerances at the plan's end, then the tip above ``height_fraction``·(l1 + l2) to the end."""
        return self.outcome.success

    @property
    def benchmark_success(self) -> bool:
        """The DFKI robustness benchmark's criterion: the state at t = 10 s within (0.35, 0.35, 1, 1) of
        (π, 0, 0, 0) (False for a record shorter than the 10-s window)."""
        return self.outcome.benchmark_success

    @property
    def leaderboard(self) -> LeaderboardScores | None:
        """v2 criteria and score of the trial (None for an empty record)."""
        return self.outcome.leaderboard

    def summary(self) -> dict[str, object]:
        """JSON-ready metrics (no time series)."""
        final = self.record.states[-1].tolist() if self.record.times.size else None
        return {"success": self.success, "benchmark_success": self.benchmark_success, "final_state": final,
                "duration_s": float(self.record.times[-1]) if self.record.times.size else 0.0,
                "leaderboard": None if self.leaderboard is None else self.leaderboard.as_dict()}


def run_policy_trial(policy: SwingUpPolicy, *, true_parameters: PendubotParameters | None = None,
                     disturbances: Disturbances | None = None, learn_online: bool = True, duration_s: float = 10.0,
                     seed: int = 0, any_start: bool = False) -> PolicyTrialRecord:
    """Run one trial of ``policy`` on a true Pendubot, from rest hanging down.

    Parameters
    ----------
    policy : SwingUpPolicy
        The policy.
    true_parameters, disturbances, learn_online, seed, any_start
        As for :meth:`SwingUpPolicy.trial_config` (``any_start``: the plan library's controller, not the plan
        alone).
    duration_s : float
        Simulated time [s], > 0 (the benchmark: 10; a shorter trial warns that it has no ``benchmark_success``).

    Returns
    -------
    PolicyTrialRecord
    """
    o = "run_policy_trial"
    v.instance(o, "policy", policy, SwingUpPolicy)
    v.instance(o, "true_parameters", true_parameters, PendubotParameters, optional=True)
    trial = policy.trial_config(true_parameters=true_parameters, disturbances=disturbances,
                                learn_online=v.boolean(o, "learn_online", learn_online), seed=seed,
                                any_start=any_start)
    duration = v.positive(o, "duration_s", duration_s, unit="s")
    record, _ = run_swingup_trial(trial, duration)
    outcome = evaluate_trial(record, policy.plan.duration, planned_end=duration,
                             goal=tuple(policy.schedule.goal_state), true_parameters=trial.true_parameters,
                             criteria=policy.settings.criteria, actuated_joint=policy.actuated_joint)
    times, states, torques = resample_record(record.times, record.states, record.torque, t_final=duration) \
        if record.times.size > 1 else (np.zeros(0), np.zeros((0, 4)), np.zeros(0))
    return PolicyTrialRecord(times=times, states=states, torques=torques, record=record, outcome=outcome)


@dataclass(frozen=True)
class PolicyTrialConfig:
    """One policy trial as a picklable run config (for :func:`fl_drake.robustness.run_sweep`).

    Parameters
    ----------
    policy_path : str
        Directory of a saved :class:`SwingUpPolicy` (each worker loads it).
    true_parameters : PendubotParameters or None
        The simulated robot (None = the one it was learned on).
    disturbances : Disturbances
        Conditions of the trial.
    learn_online : bool
        Online ε_a on (True) or frozen.
    duration_s : float
        [s], > 0.
    seed : int
        Encoder-noise seed (>= 0).
    any_start : bool
        True: the any-start controller of the policy's plan library (the policy must hold one); False (default):
        its plan alone, even when it holds a library.
    """

    policy_path: str
    true_parameters: PendubotParameters | None = None
    disturbances: Disturbances = field(default_factory=Disturbances)
    learn_online: bool = True
    duration_s: float = 10.0
    seed: int = 0
    any_start: bool = False

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "any_start", v.boolean(o, "any_start", self.any_start))
        if not isinstance(self.policy_path, str | Path) or not str(self.policy_path):
            raise v.fail(o, "policy_path", "a directory path", self.policy_path)
        object.__setattr__(self, "policy_path", str(self.policy_path))
        v.instance(o, "true_parameters", self.true_parameters, PendubotParameters, optional=True)
        v.instance(o, "disturbances", self.disturbances, Disturbances)
        object.__setattr__(self, "learn_online", v.boolean(o, "learn_online", self.learn_online))
        object.__setattr__(self, "duration_s", v.positive(o, "duration_s", self.duration_s, unit="s"))
        object.__setattr__(self, "seed", v.integer(o, "seed", self.seed, 0))

    def with_disturbances(self, disturbances: Disturbances) -> PolicyTrialConfig:
        """A copy with other disturbances.

        Parameters
        ----------
        disturbances : Disturbances
            The new conditions.
        """
        return replace(self, disturbances=disturbances)


def run_policy_trial_config(config: PolicyTrialConfig) -> dict[str, object]:
    """Runner of :class:`PolicyTrialConfig` for sweeps: load the policy, run the trial, return its summary.

    The summary's ``any_start`` says which controller ran: the plan library's any-start one, or the plan alone.

    Parameters
    ----------
    config : PolicyTrialConfig
        The trial.

    Raises
    ------
    ValueError
        For ``any_start`` with a policy that holds no plan library.
    """
    o = "run_policy_trial_config"
    v.instance(o, "config", config, PolicyTrialConfig)
    policy = SwingUpPolicy.load(config.policy_path)
    if config.any_start and policy.library is None:
        raise v.fail(o, "config.policy_path", "a policy with a plan library for any_start=True "
                     "(fl_drake.experiments.any_start_policy)", config.policy_path)
    summary = run_policy_trial(policy, true_parameters=config.true_parameters, disturbances=config.disturbances,
                               learn_online=config.learn_online, duration_s=config.duration_s,
                               seed=config.seed, any_start=config.any_start).summary()
    return {**summary, "any_start": config.any_start}
