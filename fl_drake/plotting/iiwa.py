"""Figures of the iiwa tracking experiment, drawn from :class:`~fl_drake.experiments.iiwa_tracking.TrackingResult`.

No simulation happens here. Every function writes a PNG and returns its path; figures are closed after saving, and
the backend is left to the user (the CLI selects Agg).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fl_drake.experiments.iiwa_tracking import TrackingResult

__all__ = ["plot_fig2_analogue", "plot_rms_bars", "write_meshcat_html"]

_COLORS = {"nominal": "tab:red", "learned": "tab:blue", "oracle": "tab:green", "pd": "tab:gray"}


def _check(result: object, name: str) -> TrackingResult:
    if not isinstance(result, TrackingResult):
        raise ValueError(f"{name}: expected a TrackingResult, received {type(result).__name__}")
    return result


def plot_fig2_analogue(
    nominal: TrackingResult,
    learned: TrackingResult,
    path: str | Path,
    joints: Sequence[int] = (1, 2, 4),
) -> Path:
    """The paper's Fig. 2: ``|e|`` of three joints and the end-effector path, nominal (red) vs learned (blue).

    Parameters
    ----------
    nominal, learned : TrackingResult
        Runs of the nominal and the learned controller on the same task.
    path : str or Path
        Output PNG file (parent directories are created).
    joints : sequence of int
        Three 1-based joint numbers to show (default 1, 2 and 4, as in the paper).

    Returns
    -------
    Path
        The written file.
    """
    nominal, learned = _check(nominal, "nominal"), _check(learned, "learned")
    joints = tuple(joints)
    n = nominal.q.shape[1]
    if len(joints) != 3 or any(not isinstance(j, int) or not 1 <= j <= n for j in joints):
        raise ValueError(f"joints: expected three joint numbers in [1, {n}], received {joints!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(11, 8))
    for i, joint in enumerate(joints):
        ax = fig.add_subplot(2, 2, i + 1)
        for label, result in (("nominal", nominal), ("learned", learned)):
            ax.semilogy(result.t, np.maximum(np.abs(result.error[:, joint - 1]), 1e-9), color=_COLORS[label],
                        lw=0.8, label=label)
        ax.set_title(f"joint {joint}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("|q - q_d| [rad]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper right")
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    ax.plot(*nominal.ee_desired.T, color="k", lw=1.0, ls="--", label="desired")
    ax.plot(*nominal.ee_actual.T, color=_COLORS["nominal"], lw=0.8, label="nominal")
    ax.plot(*learned.ee_actual.T, color=_COLORS["learned"], lw=0.8, label="learned")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("end-effector path")
    ax.legend(loc="upper left")
    cfg = learned.config
    fig.suptitle(f"iiwa 7, {100 * cfg.mismatch:.0f} % mismatch, encoder "
                 f"{'ideal' if cfg.encoder_bits is None else f'{cfg.encoder_bits} bit'}"
                 f"{', friction' if cfg.friction else ''}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_rms_bars(results: Mapping[str, TrackingResult], path: str | Path, final_period: bool = True) -> Path:
    """Per-joint RMS tracking error bars (log scale) for several controllers.

    Parameters
    ----------
    results : Mapping[str, TrackingResult]
        Runs by controller name (e.g. nominal, learned, oracle), drawn in this order.
    path : str or Path
        Output PNG file (parent directories are created).
    final_period : bool
        Use ``final_period_rms_error`` (default) instead of the whole-run ``rms_error``.

    Returns
    -------
    Path
        The written file.
    """
    if not results:
        raise ValueError("results: expected at least one TrackingResult, received none")
    runs = {name: _check(r, f"results[{name!r}]") for name, r in results.items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = next(iter(runs.values())).q.shape[1]
    width = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, (name, result) in enumerate(runs.items()):
        values = result.final_period_rms_error if final_period else result.rms_error
        ax.bar(np.arange(1, n + 1) + (i - (len(runs) - 1) / 2) * width, np.maximum(values, 1e-9), width,
               label=name, color=_COLORS.get(name))
    ax.set_yscale("log")
    ax.set_xticks(np.arange(1, n + 1))
    ax.set_xlabel("joint")
    ax.set_ylabel(("final-period " if final_period else "") + "RMS error [rad]")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_meshcat_html(
    results: Mapping[str, TrackingResult],
    path: str | Path,
    meshcat: object | None = None,
    frame_stride: int = 20,
) -> Path:
    """Replay logged runs side by side in Meshcat and save the animation as a self-contained HTML file.

    One iiwa per run, 0.8 m apart along the world y axis, drawn from the logged joint positions (no simulation).

    Parameters
    ----------
    results : Mapping[str, TrackingResult]
        Runs by name (e.g. nominal, learned), placed in this order.
    path : str or Path
        Output ``.html`` file (parent directories are created).
    meshcat : pydrake.geometry.Meshcat, optional
        A Meshcat instance to draw into; default: a new one (``StartMeshcat``, offline on localhost).
    frame_stride : int
        Animate every ``frame_stride``-th logged sample (>= 1).

    Returns
    -------
    Path
        The written file.
    """
    from pydrake.geometry import MeshcatVisualizer, SceneGraph, StartMeshcat
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    from fl_drake.models import IIWA7_URDF, register_model_package

    if not results:
        raise ValueError("results: expected at least one TrackingResult, received none")
    if isinstance(frame_stride, bool) or not isinstance(frame_stride, int) or frame_stride < 1:
        raise ValueError(f"frame_stride: expected an int >= 1, received {frame_stride!r}")
    runs = {name: _check(r, f"results[{name!r}]") for name, r in results.items()}
    meshcat = StartMeshcat() if meshcat is None else meshcat
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    plant = builder.AddSystem(MultibodyPlant(0.0))
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instances = []
    for i, name in enumerate(runs):
        parser = Parser(plant, name)
        register_model_package(parser)
        (instance,) = parser.AddModels(str(IIWA7_URDF))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", instance),
                         RigidTransform([0.0, 0.8 * i, 0.0]))
        instances.append(instance)
    plant.Finalize()
    builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    visualizer.StartRecording(set_transforms_while_recording=False)
    first = next(iter(runs.values()))
    for i in range(0, first.t.size, frame_stride):
        context.SetTime(float(first.t[i]))
        for instance, result in zip(instances, runs.values(), strict=True):
            plant.SetPositions(plant_context, instance, result.q[min(i, result.q.shape[0] - 1)])
        diagram.ForcedPublish(context)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path
