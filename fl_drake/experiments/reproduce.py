"""The paper in one call: the iiwa tracking result (Fig. 2) and the Pendubot swing-up loop (Fig. 4-5), with a report.

:func:`reproduce` runs, with their defaults,

* the iiwa 7 at 20 % mismatch: nominal, learned (our GP input ``(q, q̇, u)``), the paper's variant (GP input
  ``(q, q̇, q̈)``) and the oracle, ideal encoder;
* beyond the paper (full mode only): the learned controller with a 20-bit encoder and unmodeled friction, and with a
  16-bit encoder, each against nominal;
* the Pendubot swing-up learning loop at 30 % mismatch;

and writes every figure (PNG), ``metrics.json`` and ``report.md`` (headline tables, figures embedded) into the output
directory. ``quick=True`` shortens everything (used by the tests); its numbers are not the headline ones.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fl_drake.experiments.iiwa_tracking import IiwaComparison, IiwaTrackingConfig, run_iiwa_comparison
from fl_drake.experiments.pendubot_swingup import PendubotSwingUpConfig, SwingUpResult, run_pendubot_swingup

__all__ = ["ReproduceConfig", "ReproduceResult", "reproduce"]

_ORACLE_FLOOR = 1e-9  # [rad]: below this the oracle's error is round-off (a joint at rest), not a tracking floor


@dataclass(frozen=True)
class ReproduceConfig:
    """What :func:`reproduce` runs and where it writes.

    Parameters
    ----------
    out_dir : str or Path
        Output directory (created).
    quick : bool
        Reduced run: 4 s per iiwa controller, no sensing scenarios, at most 3 Pendubot iterations.
    iiwa : IiwaTrackingConfig, optional
        Base iiwa configuration; default ``IiwaTrackingConfig.recommended()`` (20 s, or 4 s with ``quick``).
    pendubot : PendubotSwingUpConfig, optional
        Pendubot configuration; default ``PendubotSwingUpConfig()`` (``max_iterations`` 3 with ``quick``).
    sensing_scenarios : bool, optional
        Also run the 20-bit + friction and 16-bit iiwa scenarios; default ``not quick``.
    """

    out_dir: str | Path
    quick: bool = False
    iiwa: IiwaTrackingConfig | None = None
    pendubot: PendubotSwingUpConfig | None = None
    sensing_scenarios: bool | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.out_dir, str | Path) or str(self.out_dir) == "":
            raise ValueError(f"ReproduceConfig.out_dir: expected a non-empty path, received {self.out_dir!r}")
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        if not isinstance(self.quick, bool):
            raise ValueError(f"ReproduceConfig.quick: expected a bool, received {self.quick!r}")
        if self.iiwa is not None and not isinstance(self.iiwa, IiwaTrackingConfig):
            raise ValueError(f"ReproduceConfig.iiwa: expected an IiwaTrackingConfig or None, received {self.iiwa!r}")
        if self.pendubot is not None and not isinstance(self.pendubot, PendubotSwingUpConfig):
            raise ValueError(
                f"ReproduceConfig.pendubot: expected a PendubotSwingUpConfig or None, received {self.pendubot!r}"
            )
        if self.sensing_scenarios is not None and not isinstance(self.sensing_scenarios, bool):
            raise ValueError(
                f"ReproduceConfig.sensing_scenarios: expected a bool or None, received {self.sensing_scenarios!r}"
            )

    def iiwa_config(self) -> IiwaTrackingConfig:
        """The base iiwa configuration used (see the ``iiwa`` parameter)."""
        if self.iiwa is not None:
            return self.iiwa
        return IiwaTrackingConfig.recommended(duration_s=4.0 if self.quick else 20.0)

    def pendubot_config(self) -> PendubotSwingUpConfig:
        """The Pendubot configuration used (see the ``pendubot`` parameter)."""
        if self.pendubot is not None:
            return self.pendubot
        base = PendubotSwingUpConfig(compare_without_residual=True)
        return replace(base, max_iterations=min(base.max_iterations, 3)) if self.quick else base

    def runs_sensing_scenarios(self) -> bool:
        """Whether the quantised-encoder scenarios run."""
        return (not self.quick) if self.sensing_scenarios is None else self.sensing_scenarios


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` produced.

    Attributes
    ----------
    report_path, metrics_path : Path
        ``report.md`` and ``metrics.json``.
    figures : tuple[Path, ...]
        Every PNG written.
    iiwa : dict[str, IiwaComparison]
        By scenario: ``"ideal"`` (nominal, learned, oracle), ``"paper_input"`` (learned with the paper's GP input),
        and in full mode ``"20bit_friction"`` and ``"16bit"`` (nominal, learned).
    pendubot : SwingUpResult
        The swing-up learning loop.
    wall_time_s : float
        Total wall time [s].
    """

    report_path: Path
    metrics_path: Path
    figures: tuple[Path, ...]
    iiwa: dict[str, IiwaComparison]
    pendubot: SwingUpResult
    wall_time_s: float


def _iiwa_scenarios(config: ReproduceConfig) -> list[tuple[str, IiwaTrackingConfig, tuple[str, ...]]]:
    base = config.iiwa_config()
    scenarios = [
        ("ideal", base, ("nominal", "learned", "oracle")),
        ("paper_input", IiwaTrackingConfig.paper(duration_s=base.duration_s, mismatch=base.mismatch, seed=base.seed),
         ("learned",)),
    ]
    if config.runs_sensing_scenarios():
        common = {"duration_s": base.duration_s, "mismatch": base.mismatch, "seed": base.seed}
        scenarios.append(("20bit_friction", IiwaTrackingConfig.recommended(encoder_bits=20, friction=True, **common),
                          ("nominal", "learned")))
        scenarios.append(("16bit", IiwaTrackingConfig.recommended(encoder_bits=16, **common), ("nominal", "learned")))
    return scenarios


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _fmt(values: np.ndarray, spec: str = ".2e") -> list[str]:
    return [format(float(v), spec) for v in values]


def _iiwa_tables(iiwa: dict[str, IiwaComparison]) -> list[str]:
    ideal = iiwa["ideal"].results
    n = ideal["nominal"].final_period_rms_error.size
    joints = [f"j{j}" for j in range(1, n + 1)]
    lines = [
        "### iiwa 7, 20 % mismatch, ideal encoder: RMS tracking error over the last period [rad]",
        "",
        _row(["controller", *joints, "real-time factor"]),
        _row(["---"] * (n + 2)),
    ]
    named = [("nominal FL", ideal["nominal"]), ("learned FL, GP input (q, q̇, u)", ideal["learned"]),
             ("learned FL, paper's GP input (q, q̇, q̈)", iiwa["paper_input"].results["learned"]),
             ("oracle FL (true model)", ideal["oracle"])]
    for label, result in named:
        lines.append(_row([label, *_fmt(result.final_period_rms_error), f"{result.real_time_factor:.2f}"]))
    nominal = ideal["nominal"].final_period_rms_error
    paper = iiwa["paper_input"].results["learned"].final_period_rms_error
    lines.append(_row(["nominal / learned", *_fmt(nominal / ideal["learned"].final_period_rms_error, ".3g"), ""]))
    lines.append(_row(["nominal / learned (paper's input)", *_fmt(nominal / paper, ".3g"), ""]))
    oracle = ideal["oracle"].final_period_rms_error
    ratio = [format(float(r), ".3g") if o > _ORACLE_FLOOR else "–" for r, o in
             zip(iiwa["ideal"].ratio("learned", "oracle"), oracle, strict=True)]
    lines.append(_row(["learned / oracle", *ratio, ""]))
    if np.any(oracle <= _ORACLE_FLOOR):
        lines += ["", "–: the oracle holds this joint (at rest in the task) exactly, so the ratio is not meaningful."]
    sensing = [(k, label) for k, label in (("20bit_friction", "20-bit encoder + unmodeled friction"),
                                           ("16bit", "16-bit encoder")) if k in iiwa]
    if sensing:
        lines += ["", "### Beyond the paper: realistic sensing (nominal / learned, last period)", "",
                  _row(["scenario", *joints]), _row(["---"] * (n + 1))]
        for key, label in sensing:
            lines.append(_row([label, *_fmt(iiwa[key].ratio("nominal", "learned"), ".3g")]))
    return lines


def _pendubot_table(result: SwingUpResult) -> list[str]:
    lines = [
        f"### Pendubot swing-up, {100 * result.config.mismatch:.0f} % mismatch, seed {result.config.seed}: "
        f"success = {result.success}, iterations to success = {result.iterations_to_success}",
        "",
        _row(["iteration", "success", "final position error q1, q2 [rad]", "final velocity q̇1, q̇2 [rad/s]",
              "tracking RMS q1, q2 [rad]", "planner time [s]", "ε_u points"]),
        _row(["---"] * 7),
    ]
    for it in result.iterations:
        err = np.abs(it.final_state_error)
        lines.append(_row([
            str(it.iteration), "yes" if it.success else "no",
            ", ".join(_fmt(err[:2], ".3f")), ", ".join(_fmt(err[2:], ".3f")),
            ", ".join(_fmt(it.tracking_rms, ".3f")), f"{it.planner_time:.2f}", str(it.num_passive_points),
        ]))
    return lines


def _environment() -> dict[str, object]:
    import os
    from importlib import metadata

    try:
        drake_version = metadata.version("drake")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source build of drake
        drake_version = "unknown"
    return {"python": platform.python_version(), "drake": drake_version,
            "machine": platform.machine(), "cpus": os.cpu_count(),
            "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def reproduce(config: ReproduceConfig, progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run both experiments of the paper and write figures, ``metrics.json`` and ``report.md``.

    Parameters
    ----------
    config : ReproduceConfig
        What to run and where to write.
    progress : callable, optional
        Called with a short status line as the runs advance.

    Returns
    -------
    ReproduceResult
        Paths and results.
    """
    from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_rms_bars
    from fl_drake.plotting.pendubot import plot_swingup_frames, plot_swingup_iterations

    if not isinstance(config, ReproduceConfig):
        raise ValueError(f"config: expected a ReproduceConfig, received {type(config).__name__}")
    say = progress or (lambda message: None)
    start = time.perf_counter()
    out = Path(config.out_dir)
    out.mkdir(parents=True, exist_ok=True)

    iiwa: dict[str, IiwaComparison] = {}
    for key, scenario, controllers in _iiwa_scenarios(config):
        last = [-1.0]

        def report(name: str, fraction: float, key: str = key, last: list[float] = last) -> None:
            if fraction >= 1.0 or fraction - last[0] >= 0.25:
                last[0] = fraction
                say(f"iiwa {key}: {name} {100 * fraction:.0f} %")

        iiwa[key] = run_iiwa_comparison(scenario, controllers, report)
    figures = [
        plot_fig2_analogue(iiwa["ideal"].results["nominal"], iiwa["ideal"].results["learned"], out / "fig2_iiwa.png"),
        plot_rms_bars(iiwa["ideal"].results, out / "rms_bars_iiwa.png"),
    ]
    say("pendubot: swing-up learning loop")
    pendubot = run_pendubot_swingup(config.pendubot_config())
    figures.append(plot_swingup_iterations(pendubot, out / "fig4_pendubot.png"))
    figures.append(plot_swingup_frames(pendubot, out / "fig5_pendubot.png"))
    wall = time.perf_counter() - start

    metrics = {
        "quick": config.quick,
        "environment": _environment(),
        "iiwa": {key: comparison.metrics() for key, comparison in iiwa.items()},
        "pendubot": pendubot.summary(),
        "wall_time_s": wall,
    }
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2, default=_json_default))
    env = metrics["environment"]
    lines = [
        "# fl_drake: the paper's results, reproduced",
        "",
        f"`fl-drake reproduce{' --quick' if config.quick else ''}` on {env['cpus']} CPUs, Python {env['python']}, "
        f"drake {env['drake']}, OPENBLAS_NUM_THREADS={env['openblas_threads']}; wall time {wall:.0f} s."
        + (" Quick mode: shortened runs, not the headline numbers." if config.quick else ""),
        "",
        *_iiwa_tables(iiwa),
        "",
        *_pendubot_table(pendubot),
        "",
        "## Figures",
        "",
        *[f"![{p.stem}]({p.name})" for p in figures],
        "",
    ]
    report_path = out / "report.md"
    report_path.write_text("\n".join(lines))
    say(f"wrote {report_path}")
    return ReproduceResult(report_path=report_path, metrics_path=metrics_path, figures=tuple(figures), iiwa=iiwa,
                           pendubot=pendubot, wall_time_s=wall)


def _json_default(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.floating | np.integer):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)
