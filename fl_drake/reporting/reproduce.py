"""The paper's results and ours in one call: runs, ``metrics.json``, figures and ``report.md``.

:func:`reproduce` runs, with the library's defaults,

* the iiwa 7 at 20 % mismatch, ideal encoder: nominal FL, learned FL (GP input (q, q̇, u)), the paper's input
  (q, q̇, q̈) and the oracle (the paper's Fig. 2);
* (full mode) the stated-sensor scenarios: a 20-bit encoder with unmodeled friction, and a 16-bit encoder;
* (full mode) the baselines side by side -- PD, nominal FL, Drake's C++ ``InverseDynamicsController``, Slotine–Li
  adaptive, learned FL (both inputs), oracle -- with ideal sensing, 20 bit + friction, and a 2-kg payload picked up
  at 10 s;
* the Pendubot swing-up learning loop at 30 % mismatch on the default robot, and (full mode) on the DFKI C.0 robot
  and with the paper's loop (GPs only, :meth:`~fl_drake.experiments.PendubotSwingUpConfig.paper`), each trial
  scored by the RealAIGym v2 leaderboard;

and writes ``metrics.json`` (everything the tables need, JSON-ready), the figures (PNG) and ``report.md``. Every
table of the report is rendered from ``metrics.json`` by :func:`report_tables` -- the same function renders the
README's tables from the committed ``docs/results/metrics.json``, so the two cannot drift.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fl_drake import _validation as v
from fl_drake.reporting.iiwa import baselines_table, comparison_table, payload_table, sensing_table
from fl_drake.reporting.pendubot import swingup_iterations_table

__all__ = ["ReproduceConfig", "ReproduceResult", "report_tables", "reproduce"]

_PENDUBOT_RUNS = {"default": "Pendubot (default robot)", "dfki_c0": "Pendubot, DFKI C.0 robot (6 N·m)",
                  "paper": "Pendubot (default robot), the paper's loop: GPs only"}


@dataclass(frozen=True)
class ReproduceConfig:
    """What :func:`reproduce` runs and where it writes.

    Parameters
    ----------
    out_dir : str or Path
        Output directory (created).
    quick : bool
        Reduced run (used by the tests): 4 s per iiwa controller, ideal sensing only, at most 3 Pendubot trials on
        the default robot; its numbers are not the headline ones.
    iiwa : IiwaTrackingConfig, optional
        Base of every iiwa run (task, mismatch, seed, duration); default ``IiwaTrackingConfig()`` (20 s, or 4 s with
        ``quick``).
    pendubot : PendubotSwingUpConfig, optional
        The default-robot learning run; default ``PendubotSwingUpConfig()`` (at most 3 trials with ``quick``).
    sensing_scenarios : bool, optional
        Run the stated-sensor scenarios and the baselines; default ``not quick``.
    """

    out_dir: str | Path
    quick: bool = False
    iiwa: object | None = None
    pendubot: object | None = None
    sensing_scenarios: bool | None = None

    def __post_init__(self) -> None:
        from fl_drake.experiments import IiwaTrackingConfig, PendubotSwingUpConfig

        o = "ReproduceConfig"
        if not isinstance(self.out_dir, str | Path) or str(self.out_dir) == "":
            raise v.fail(o, "out_dir", "a non-empty path", self.out_dir)
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "quick", v.boolean(o, "quick", self.quick))
        v.instance(o, "iiwa", self.iiwa, IiwaTrackingConfig, optional=True)
        v.instance(o, "pendubot", self.pendubot, PendubotSwingUpConfig, optional=True)
        if self.sensing_scenarios is not None:
            object.__setattr__(self, "sensing_scenarios", v.boolean(o, "sensing_scenarios", self.sensing_scenarios))

    @property
    def full(self) -> bool:
        """Whether the stated-sensor scenarios, the baselines and the extra Pendubot runs are run."""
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
    metrics : dict
        The contents of ``metrics.json``.
    wall_time_s : float
        Total wall time [s].
    """

    report_path: Path
    metrics_path: Path
    figures: tuple[Path, ...]
    metrics: dict
    wall_time_s: float


def _environment() -> dict[str, object]:
    from importlib import metadata

    try:
        drake = metadata.version("drake")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source build of drake
        drake = "unknown"
    return {"python": platform.python_version(), "drake": drake, "machine": platform.machine(),
            "cpus": os.cpu_count(), "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def _iiwa(config: ReproduceConfig, say: Callable[[str], None], out: Path) -> tuple[dict, list[Path]]:
    from fl_drake.config import SensingConfig
    from fl_drake.experiments import IiwaTrackingConfig, run_iiwa_baselines, run_iiwa_comparison
    from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_payload_change, plot_rms_bars

    base = config.iiwa if config.iiwa is not None else IiwaTrackingConfig(duration_s=4.0 if config.quick else 20.0)
    duration = base.duration_s

    def report(key: str) -> Callable[[str, float], None]:
        last = [-1.0]

        def call(name: str, fraction: float) -> None:
            if fraction >= 1.0 or fraction - last[0] >= 0.25:
                last[0] = fraction
                say(f"iiwa {key}: {name} {100 * fraction:.0f} %")
        return call

    ideal = run_iiwa_comparison(base, ("nominal", "learned", "oracle"), report("ideal"))
    paper = run_iiwa_comparison(IiwaTrackingConfig.paper(duration_s=duration, mismatch=base.mismatch, seed=base.seed),
                                ("learned",), report("paper input"))
    metrics: dict[str, object] = {"ideal": ideal.metrics(), "paper_input": paper.metrics()}
    figures = [plot_fig2_analogue(ideal.results["nominal"], ideal.results["learned"], out / "fig2_iiwa.png"),
               plot_rms_bars(ideal.results, out / "rms_bars_iiwa.png")]
    if config.full:
        sensing = {}
        for key, scenario in (("20bit_friction", IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20),
                                                                    friction=True)),
                              ("16bit", IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=16)))):
            scenario = replace(scenario, duration_s=duration, mismatch=base.mismatch, seed=base.seed)
            sensing[key] = run_iiwa_comparison(scenario, ("nominal", "learned"), report(key)).metrics()
        metrics["sensing"] = sensing
        baselines = run_iiwa_baselines(base, progress=lambda s, c, f: report(s)(c, f))
        metrics["baselines"] = {name: comparison.metrics() for name, comparison in baselines.items()}
        payload = {k: v_ for k, v_ in baselines.items() if any(r.payload is not None for r in v_.results.values())}
        for name, comparison in payload.items():
            figures.append(plot_payload_change(comparison.results, out / f"payload_{name}.png"))
    return metrics, figures


def _pendubot(config: ReproduceConfig, say: Callable[[str], None], out: Path) -> tuple[dict, list[Path]]:
    from fl_drake.experiments import PendubotSwingUpConfig, run_pendubot_swingup
    from fl_drake.models import PendubotParameters
    from fl_drake.plotting.pendubot import plot_swingup_frames, plot_swingup_iterations, plot_swingup_scores

    default = config.pendubot if config.pendubot is not None else PendubotSwingUpConfig(
        compare_without_residual=True, max_iterations=3 if config.quick else PendubotSwingUpConfig().max_iterations)
    runs = {"default": default}
    if config.full:
        runs["dfki_c0"] = PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0())
        runs["paper"] = PendubotSwingUpConfig.paper()
    metrics, figures = {}, []
    for key, run in runs.items():
        say(f"pendubot {key}: swing-up learning loop")
        result = run_pendubot_swingup(run, progress=lambda p, k=key: say(f"pendubot {k}: {p.line()}"))
        metrics[key] = result.summary()
        figures.append(plot_swingup_iterations(result, out / f"fig4_pendubot_{key}.png"))
        if key == "default":
            figures.append(plot_swingup_frames(result, out / "fig5_pendubot.png"))
        if any(it.leaderboard is not None for it in result.iterations):
            figures.append(plot_swingup_scores(result, out / f"scores_pendubot_{key}.png"))
    return metrics, figures


def report_tables(metrics: Mapping[str, object]) -> dict[str, str]:
    """Every table of the report, by name, rendered from a ``metrics.json`` (see the module docstring).

    Parameters
    ----------
    metrics : Mapping
        The contents of a ``metrics.json`` written by :func:`reproduce`.

    Returns
    -------
    dict[str, str]
        ``iiwa-ideal`` (always), ``iiwa-sensing``, ``iiwa-baselines``, ``iiwa-payload`` (full mode),
        ``pendubot-default``, ``pendubot-dfki_c0``, ``pendubot-paper`` (those that ran).
    """
    iiwa = metrics["iiwa"]
    ideal = dict(iiwa["ideal"])
    ideal = {"nominal": ideal["nominal"], "learned": ideal["learned"],
             "learned, paper's GP input (q, q̇, q̈)": iiwa["paper_input"]["learned"], "oracle": ideal["oracle"]}
    tables = {"iiwa-ideal": comparison_table(ideal)}
    if "sensing" in iiwa:
        sensing = iiwa["sensing"]
        tables["iiwa-sensing"] = sensing_table({"20-bit encoder + unmodeled friction": sensing["20bit_friction"],
                                                "16-bit encoder": sensing["16bit"]})
    if "baselines" in iiwa:
        tables["iiwa-baselines"] = baselines_table(iiwa["baselines"])
        for runs in iiwa["baselines"].values():
            if any(isinstance(r, Mapping) and r.get("payload") for r in runs.values()):
                tables["iiwa-payload"] = payload_table(runs)
    for key in _PENDUBOT_RUNS:
        if key in metrics["pendubot"]:
            tables[f"pendubot-{key}"] = swingup_iterations_table(metrics["pendubot"][key])
    return tables


def _report(metrics: Mapping[str, object], figures: list[Path], quick: bool, wall: float) -> str:
    env = metrics["environment"]
    tables = report_tables(metrics)
    titles = {"iiwa-ideal": "iiwa 7, 20 % mismatch, ideal encoder: final-period RMS error [rad]",
              "iiwa-sensing": "iiwa 7, stated sensors: nominal / learned per joint (last period)",
              "iiwa-baselines": "iiwa 7, baselines side by side (final-period RMS, joints 1–6)",
              "iiwa-payload": "iiwa 7, a 2-kg payload picked up at 10 s",
              **{f"pendubot-{k}": f"{title}, 30 % mismatch, seed 0" for k, title in _PENDUBOT_RUNS.items()}}
    lines = ["# fl_drake: the paper's results, reproduced", "",
             f"`fl-drake reproduce{' --quick' if quick else ''}` on {env['cpus']} CPUs, Python {env['python']}, "
             f"drake {env['drake']}, OPENBLAS_NUM_THREADS={env['openblas_threads']}; wall time {wall:.0f} s."
             + (" Quick mode: shortened runs, not the headline numbers." if quick else ""), ""]
    for name, table in tables.items():
        lines += [f"## {titles[name]}", "", table, ""]
    lines += ["## Figures", "", *[f"![{p.stem}]({p.name})" for p in figures], ""]
    return "\n".join(lines)


def reproduce(config: ReproduceConfig, progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run the experiments of the module docstring and write ``metrics.json``, the figures and ``report.md``.

    Parameters
    ----------
    config : ReproduceConfig
        What to run and where to write.
    progress : callable, optional
        Called with a short status line as the runs advance.

    Returns
    -------
    ReproduceResult
        Paths, metrics and wall time.
    """
    v.instance("reproduce", "config", config, ReproduceConfig)
    say = progress or (lambda message: None)
    start = time.perf_counter()
    out = Path(config.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    iiwa, iiwa_figures = _iiwa(config, say, out)
    pendubot, pendubot_figures = _pendubot(config, say, out)
    wall = time.perf_counter() - start
    metrics = {"quick": config.quick, "environment": _environment(), "iiwa": iiwa, "pendubot": pendubot,
               "wall_time_s": wall}
    metrics = json.loads(json.dumps(metrics, default=_json_default))
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2) + "\n")
    figures = [*iiwa_figures, *pendubot_figures]
    report_path = out / "report.md"
    report_path.write_text(_report(metrics, figures, config.quick, wall))
    say(f"wrote {report_path}")
    return ReproduceResult(report_path=report_path, metrics_path=metrics_path, figures=tuple(figures),
                           metrics=metrics, wall_time_s=wall)


def _json_default(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.floating | np.integer):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)
