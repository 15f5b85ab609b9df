"""When the any-start controller enters, leaves or changes a plan: :class:`LibrarySwitchingConfig`.

The rules themselves are :class:`~fl_drake.controller.LibraryStabilizer`'s (its module docstring); this is their
radii, weights and gains.
"""

from __future__ import annotations

from dataclasses import dataclass

from fl_drake import _validation as v

__all__ = ["LibrarySwitchingConfig"]


@dataclass(frozen=True)
class LibrarySwitchingConfig:
    """When :class:`LibraryStabilizer` enters, leaves or changes a plan (validated: ``ValueError`` naming the field).

    Distances are d(x, y) = sqrt(|wrap(q_x − q_y)|² + w_v²|q̇_x − q̇_y|²) [rad].

    Parameters
    ----------
    velocity_weight_s : float
        w_v [s], > 0: 1 rad/s of velocity error counts as w_v rad.
    enter_radius : float
        Entering within this distance of the goal starts the goal regulator [rad], > 0.
    leave_radius : float
        The goal regulator hands back to the library beyond this distance from the goal [rad], >= enter_radius.
        The default 1.1 is about the farthest the goal LQR was seen to come back from (0.29–1.00 in plan-only
        trials of the committed robustness policy at m2, I2 and m2r2 × {0.85, 0.95, 1.1}); at 0.6 the library
        took over from an LQR that would have balanced. Measured with ``bench_robustness.py --robots pendubot
        --variants online_any_start frozen_any_start`` (DFKI C.0, 30 %), 0.6 → 1.1: online m2r2 / m2 / I2
        9 / 5 / 5 → 10 / 9 / 11 of 21, frozen 6 / 7 / 6 → 10 / 12 / 11, frozen pulses 37 → 41 of 50, score
        0.696 → 0.729 (online) and 0.687 → 0.759 (frozen); ``bench_boards.py`` Pendubot v3 median 0.548 → 0.575
        (min 0.519 → 0.455), acrobot 0.478 → 0.478.
    entry_radius : float
        A plan is entered only at a sample within this distance [rad], > 0; farther, it goes home.
    entry_time_per_rad : float
        β [s/rad], >= 0, or ``math.inf``: of the samples within ``entry_radius``, the controller enters the one
        with the least (T_p − τ) + β d, the plan time left after the sample plus β per rad of distance to it
        (``math.inf``: the nearest sample); re-entering, only if that sample is nearer than ``switch_ratio`` × the
        current distance. The global protocol scores the time up, and the nearest sample is often an earlier
        point of a plan than one that is hardly farther. Measured with ``run_global_swingup`` on the policies and
        libraries that ``bench_boards.py --policies`` kept (DFKI C.0, 30 %; libraries grown under the nearest
        rule), reset seeds 100–129 (three per policy; not the benchmark's 0–9), 30 runs per value, differences
        paired by run (± one standard error): Pendubot, nearest sample mean uptime 0.570; β = 0.3, 1, 3: 0.575,
        **0.603**, 0.595 (+0.005 ± 0.010, +0.033 ± 0.009, +0.024 ± 0.010; better in 17, 23, 22 of 30 runs).
        Acrobot, reset seeds 100–109: nearest 0.471, β = 1 0.526 (+0.055 ± 0.020, 9 of 10). The same choice among
        the 16 nearest samples only: Pendubot +0.024 ± 0.012 at β = 1.
    track_radius : float
        A followed plan is reconsidered beyond this distance from its reference [rad], > 0.
    abandon_radius : float
        Beyond this distance from the reference (or from the goal while balancing) with no sample to enter, the
        controller goes home [rad], >= track_radius.
    switch_ratio : float
        Re-enter only at a sample nearer than this fraction of the current distance, in (0, 1] (hysteresis).
    brake_speed : float
        Going home, the controller brakes while |q̇| (both joints) exceeds this [rad/s], > 0 (``math.inf``: never).
    brake_gain : float
        k_b [1/s], > 0: the braking command u = −k_b q̇_a [rad/s²] (large: the PFL saturates it).
    shed_gain : float
        κ [1/s], >= 0: with the actuated joint slower than ``brake_speed`` and the passive joint faster, the command
        is u = −c q̇_a + κ (M_ap / M_pp) q̇_p [rad/s²] (0: the braking command instead).
    shed_damping : float
        c [1/s], >= 0: the actuated joint's damping in that command.
    """

    velocity_weight_s: float = 0.1
    enter_radius: float = 0.25
    leave_radius: float = 1.1
    entry_radius: float = 0.6
    entry_time_per_rad: float = 1.0
    track_radius: float = 0.4
    abandon_radius: float = 1.0
    switch_ratio: float = 0.5
    brake_speed: float = 5.0
    brake_gain: float = 200.0
    shed_gain: float = 20.0
    shed_damping: float = 20.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name in ("shed_gain", "shed_damping"):
            object.__setattr__(self, name, v.positive(o, name, getattr(self, name), allow_zero=True))
        for name in ("velocity_weight_s", "enter_radius", "entry_radius", "track_radius", "brake_gain"):
            object.__setattr__(self, name, v.positive(o, name, getattr(self, name)))
        for name, strict, expected in (("brake_speed", True, "a speed > 0 [rad/s] or math.inf (never brake)"),
                                       ("entry_time_per_rad", False,
                                        "a weight >= 0 [s/rad] or math.inf (the nearest sample)")):
            value = getattr(self, name)  # math.inf allowed: v.positive takes finite values only
            if not (v.is_real(value) and (value > 0.0 if strict else value >= 0.0)):
                raise v.fail(o, name, expected, value)
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "leave_radius", v.real(o, "leave_radius", self.leave_radius, self.enter_radius))
        object.__setattr__(self, "abandon_radius", v.real(o, "abandon_radius", self.abandon_radius,
                                                          self.track_radius))
        object.__setattr__(self, "switch_ratio", v.real(o, "switch_ratio", self.switch_ratio, 0.0, 1.0,
                                                        low_open=True))
