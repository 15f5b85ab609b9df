"""Meshcat replay of a logged Pendubot trial: a visual-only Diagram, posed from the log (no simulation).

:func:`build_replay_diagram` builds a continuous plant of the Pendubot with a SceneGraph and a MeshcatVisualizer;
:func:`write_replay_html` poses it at the logged positions frame by frame, records the animation and writes Meshcat's
self-contained HTML (``Meshcat.StaticHtml``, ~2 MB, works offline). :func:`write_swingup_html` does that for the last
executed trial of a swing-up result.

This replay re-learns nothing and simulates nothing: it draws a log. To run a saved policy again on a (perturbed)
simulated robot use :func:`~fl_drake.experiments.run_policy_trial`; that re-learns ε_a online (if ``learn_online``)
and never ε_u or the plan (:attr:`fl_drake.diagrams.swingup.SwingUpTrialConfig.relearns`, ``docs/friction.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder

from fl_drake import _validation as v
from fl_drake.models import PendubotParameters, add_pendubot

__all__ = ["ReplayDiagram", "build_replay_diagram", "write_replay_html", "write_swingup_html"]


@dataclass(frozen=True)
class ReplayDiagram:
    """The replay Diagram and its parts.

    Attributes
    ----------
    diagram : Diagram
        ``"swingup_replay"``.
    plant : MultibodyPlant
        The Pendubot (continuous, only posed), ``"plant"``.
    visualizer : MeshcatVisualizer
        ``"visualizer"``.
    meshcat : Meshcat
        The Meshcat it draws into.
    """

    diagram: Diagram
    plant: MultibodyPlant
    visualizer: MeshcatVisualizer
    meshcat: Meshcat


def build_replay_diagram(parameters: PendubotParameters, meshcat: Meshcat | None = None) -> ReplayDiagram:
    """A Pendubot of ``parameters`` drawn in ``meshcat`` (a new local Meshcat if None).

    Parameters
    ----------
    parameters : PendubotParameters
        Link lengths and shapes of the drawing.
    meshcat : Meshcat, optional
        Where to draw.
    """
    v.instance("build_replay_diagram", "parameters", parameters, PendubotParameters)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    add_pendubot(plant, parameters)
    plant.Finalize()
    meshcat = Meshcat() if meshcat is None else meshcat
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    visualizer.set_name("visualizer")
    diagram = builder.Build()
    diagram.set_name("swingup_replay")
    return ReplayDiagram(diagram, plant, visualizer, meshcat)


def write_replay_html(times: np.ndarray, positions: np.ndarray, parameters: PendubotParameters, path: str | Path,
                      frame_period: float = 1.0 / 30.0, meshcat: Meshcat | None = None) -> Path:
    """Replay logged positions in Meshcat and write the self-contained HTML.

    Parameters
    ----------
    times : numpy.ndarray
        (N,) increasing log times [s].
    positions : numpy.ndarray
        (N, 2) or (N, 4) logged (q1, q2[, q̇1, q̇2]) [rad]; only the positions are used.
    parameters : PendubotParameters
        The drawn Pendubot.
    path : str or Path
        Output file (.html).
    frame_period : float
        Animation frame spacing [s], > 0.
    meshcat : Meshcat, optional
        Where to draw (a new local one if None).

    Returns
    -------
    Path
        The written file.
    """
    times = np.asarray(times, dtype=float).ravel()
    positions = np.asarray(positions, dtype=float)
    if times.size < 1 or positions.ndim != 2 or positions.shape[0] != times.size or positions.shape[1] < 2:
        raise ValueError(f"positions: expected an ({times.size}, 2) or ({times.size}, 4) array matching times, "
                         f"received shape {positions.shape}")
    frame = v.positive("write_replay_html", "frame_period", frame_period, unit="s")
    replay = build_replay_diagram(parameters, meshcat)
    context = replay.diagram.CreateDefaultContext()
    plant_context = replay.plant.GetMyContextFromRoot(context)
    replay.visualizer.StartRecording(set_transforms_while_recording=False)
    for t in np.arange(0.0, float(times[-1]), frame):
        i = min(int(np.searchsorted(times, t)), times.size - 1)
        context.SetTime(float(t))
        replay.plant.SetPositions(plant_context, positions[i, :2])
        replay.diagram.ForcedPublish(context)
    replay.visualizer.StopRecording()
    replay.visualizer.PublishRecording()
    path = Path(path)
    path.write_text(replay.meshcat.StaticHtml())
    return path


def write_swingup_html(result: object, path: str | Path, frame_period: float = 1.0 / 30.0) -> Path:
    """Replay the last executed trial of a swing-up result (anything with ``iterations`` and ``true_parameters``).

    Parameters
    ----------
    result : SwingUpResult
        Output of :func:`fl_drake.experiments.run_pendubot_swingup`.
    path : str or Path
        Output file (.html).
    frame_period : float
        Animation frame spacing [s], > 0.

    Returns
    -------
    Path
        The written file.
    """
    trials = [it for it in getattr(result, "iterations", ()) if it.times.size]
    if not trials:
        raise ValueError("result: expected a swing-up result with at least one executed trial, received none")
    return write_replay_html(trials[-1].times, trials[-1].actual, result.true_parameters, path, frame_period)
