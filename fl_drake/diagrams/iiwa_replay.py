"""A Meshcat replay Diagram of logged iiwa runs: one robot per run, side by side, driven by logged positions.

:func:`build_iiwa_replay` only wires the systems (a continuous MultibodyPlant holding the robots, a SceneGraph, a
MeshcatVisualizer); :func:`fl_drake.plotting.write_meshcat_html` sets the logged positions frame by frame and
saves the recording. No simulation happens.
"""

from __future__ import annotations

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

__all__ = ["IiwaReplay", "build_iiwa_replay"]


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
