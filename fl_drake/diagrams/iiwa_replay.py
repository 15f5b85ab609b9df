"""A Meshcat replay Diagram of logged iiwa runs: one robot per run, side by side, driven by logged positions.

:func:`build_iiwa_replay` only wires the systems (a continuous MultibodyPlant holding the robots, a SceneGraph, a
MeshcatVisualizer); :func:`write_meshcat_html` sets the logged positions frame by frame and
saves the recording. No simulation happens.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder

from fl_drake import _validation as v
from fl_drake.models import IIWA7_URDF, register_model_package

__all__ = ["IiwaReplay", "build_iiwa_replay", "write_meshcat_html"]


@dataclass(frozen=True)
class IiwaReplay:
    """The replay Diagram and its parts.

    Attributes
    ----------
    diagram : Diagram
        Plant, SceneGraph and MeshcatVisualizer.
    plant : MultibodyPlant
        Holds one robot per run (model instances named after the runs).
    instances : tuple[ModelInstanceIndex, ...]
        One per run, in order.
    visualizer : MeshcatVisualizer
        Records the animation.
    """

    diagram: Diagram
    plant: MultibodyPlant
    instances: tuple[ModelInstanceIndex, ...]
    visualizer: MeshcatVisualizer


def build_iiwa_replay(names: tuple[str, ...], meshcat: Meshcat, spacing_m: float = 0.8,
                      model: str | Path = IIWA7_URDF, base_frame: str = "iiwa_link_0") -> IiwaReplay:
    """One robot per name, ``spacing_m`` apart along the world y axis, drawn in ``meshcat``.

    Parameters
    ----------
    names : tuple[str, ...]
        Run names (model instance names), at least one, distinct.
    meshcat : Meshcat
        Where to draw.
    spacing_m : float
        Distance between neighbouring robots [m], > 0.
    model : str or Path
        Model file (default the iiwa 7).
    base_frame : str
        Frame welded to the world.
    """
    o = "build_iiwa_replay"
    if not names or len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
        raise v.fail(o, "names", "at least one distinct, non-empty name", names)
    spacing = v.positive(o, "spacing_m", spacing_m, unit="m")
    builder = DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = builder.AddNamedSystem("plant", MultibodyPlant(0.0))
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instances = []
    for i, name in enumerate(names):
        parser = Parser(plant, name)
        register_model_package(parser)
        (instance,) = parser.AddModels(str(model))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(base_frame, instance),
                         RigidTransform([0.0, spacing * i, 0.0]))
        instances.append(instance)
    plant.Finalize()
    builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    return IiwaReplay(builder.Build(), plant, tuple(instances), visualizer)


def write_meshcat_html(
    results: Mapping[str, object],
    path: str | Path,
    meshcat: object | None = None,
    frame_stride: int = 20,
) -> Path:
    """Replay logged runs side by side in Meshcat and save the animation as a self-contained HTML file.

    One iiwa per run, 0.8 m apart along the world y axis (:func:`fl_drake.diagrams.iiwa_replay.build_iiwa_replay`),
    drawn from the logged joint positions (no simulation).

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
    from pydrake.geometry import StartMeshcat

    runs = dict(results)
    if not runs or any(not hasattr(r, "q") or not hasattr(r, "t") for r in runs.values()):
        raise ValueError(f"results: expected a non-empty mapping of name -> TrackingResult, received {results!r}")
    if isinstance(frame_stride, bool) or not isinstance(frame_stride, int) or frame_stride < 1:
        raise ValueError(f"frame_stride: expected an int >= 1, received {frame_stride!r}")
    meshcat = StartMeshcat() if meshcat is None else meshcat
    replay = build_iiwa_replay(tuple(runs), meshcat)
    context = replay.diagram.CreateDefaultContext()
    plant_context = replay.plant.GetMyMutableContextFromRoot(context)
    replay.visualizer.StartRecording(set_transforms_while_recording=False)
    first = next(iter(runs.values()))
    for i in range(0, first.t.size, frame_stride):
        context.SetTime(float(first.t[i]))
        for instance, result in zip(replay.instances, runs.values(), strict=True):
            replay.plant.SetPositions(plant_context, instance, result.q[min(i, result.q.shape[0] - 1)])
        replay.diagram.ForcedPublish(context)
    replay.visualizer.StopRecording()
    replay.visualizer.PublishRecording()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path
