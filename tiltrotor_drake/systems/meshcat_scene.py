"""Meshcat scenes of the tilt-rotor: the vehicle, the reference path, the load's trail, HTML recordings.

Either plant can be shown: both have a ``body_poses`` output (centre-of-mass poses of
body, rotors and load), and :class:`TiltrotorGeometry` turns it into SceneGraph frame
poses for the visual geometry of :func:`tiltrotor_drake.model.vehicle.MakeVehicleSpec` (the
geometry of the SDF and of the MultibodyPlant twin).

Meshcat is optional. :func:`StartMeshcatIfAvailable` returns ``None`` when Meshcat
cannot start (for instance with ``DRAKE_ALLOW_NETWORK=none``), and
:func:`AddMeshcatScene` with ``meshcat=None`` adds nothing and returns ``None``, so
the same diagram code runs with and without a viewer::

    meshcat = StartMeshcatIfAvailable()
    scene = AddMeshcatScene(builder, plant, meshcat, reference_path=trajectory)
    ...
    if scene is not None:
        scene.StartRecording()
    simulator.AdvanceTo(t_final)
    if scene is not None:
        scene.SaveRecording("out/run.html", simulator.get_context())
"""

from __future__ import annotations

import logging
import math
import pathlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import Value
from pydrake.geometry import (
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    SceneGraph,
    StartMeshcat,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, OutputPort, State

from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Trajectory
from tiltrotor_drake.model.vehicle import MakeVehicleSpec, VehicleSpec, VehicleVisuals
from tiltrotor_drake.systems.multibody import POSE_LINKS, MakeShape, PoseToRigidTransform, TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant

_logger = logging.getLogger(__name__)

#: Index of the load in the ``body_poses`` vector (7 entries per body).
LOAD_INDEX = POSE_LINKS.index("load")


def StartMeshcatIfAvailable() -> Meshcat | None:
    """``StartMeshcat()``, or ``None`` (with a log message) when Meshcat cannot run here.

    Drake refuses to start Meshcat when ``DRAKE_ALLOW_NETWORK`` excludes it, and the
    server can fail to bind a port; in both cases the caller simulates without a viewer.
    """
    try:
        return StartMeshcat()
    except RuntimeError as err:
        _logger.info("Meshcat is not available, continuing without a viewer: %s", err)
        return None


def _rgba(values: tuple[float, ...] | list[float]) -> Rgba:
    return Rgba(*[float(v) for v in values])


def _com_pose(body_poses: NDArray[np.float64], i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    block = body_poses[7 * i : 7 * i + 7]
    return block[:4], block[4:]


# ----------------------------------------------------------------------------- geometry
class TiltrotorGeometry(LeafSystem):
    """Frame poses of the vehicle's visual geometry from a plant's ``body_poses``.

    Registers itself with a SceneGraph as a geometry source with one frame per link that
    has visuals (body, rotor_r, rotor_l, load), and the spec's visual geometry with
    illustration properties. Use :meth:`AddToBuilder`.

    Inputs
    ------
    body_poses : 28
        Centre-of-mass poses (qw, qx, qy, qz, px, py, pz) of body, rotor_r, rotor_l and
        load in the world [-, m], as ``TiltrotorPlant.body_poses``.

    Outputs
    -------
    geometry_pose : abstract FramePoseVector
        Poses of the registered frames (link frames) in the world.

    State
    -----
    None.

    Parameters
    ----------
    scene_graph : SceneGraph
        Where the geometry is registered.
    spec : VehicleSpec
        Links and visuals (from :func:`~tiltrotor_drake.model.vehicle.MakeVehicleSpec`).
    """

    def __init__(self, scene_graph: SceneGraph, spec: VehicleSpec, source_name: str = "tiltrotor") -> None:
        super().__init__()
        self.source_id = scene_graph.RegisterSource(source_name)
        self._frames = []  # (frame id, index in body_poses, X_CF: link frame from the CoM)
        for i, name in enumerate(POSE_LINKS):
            link = spec.link(name)
            if not link.visuals:
                continue
            frame_id = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"{source_name}::{name}"))
            for visual in link.visuals:
                geometry_id = scene_graph.RegisterGeometry(
                    self.source_id, frame_id,
                    GeometryInstance(PoseToRigidTransform(visual.pose), MakeShape(visual), visual.name),
                )
                scene_graph.AssignRole(self.source_id, geometry_id, MakePhongIllustrationProperties(visual.rgba))
            self._frames.append((frame_id, i, RigidTransform(-np.asarray(link.com, dtype=float))))
        self._poses = self.DeclareVectorInputPort(name="body_poses", size=7 * len(POSE_LINKS))
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: Value(FramePoseVector()), self.CalcFramePoses,
        )

    @classmethod
    def AddToBuilder(
        cls, builder: DiagramBuilder, body_poses_port: OutputPort, scene_graph: SceneGraph, spec: VehicleSpec,
    ) -> TiltrotorGeometry:
        """Add the system, feed it ``body_poses_port`` and connect it to ``scene_graph``."""
        geometry = builder.AddNamedSystem("tiltrotor_geometry", cls(scene_graph, spec))
        builder.Connect(body_poses_port, geometry.get_input_port(0))
        builder.Connect(geometry.get_output_port(0), scene_graph.get_source_pose_port(geometry.source_id))
        return geometry

    def CalcFramePoses(self, context: Context, output) -> None:
        body_poses = self._poses.Eval(context)
        poses = output.get_mutable_value()
        poses.clear()
        for frame_id, i, X_CF in self._frames:
            wxyz, p = _com_pose(body_poses, i)
            quaternion = Quaternion(wxyz / np.linalg.norm(wxyz))
            poses.set_value(frame_id, RigidTransform(quaternion, p) @ X_CF)


# ----------------------------------------------------------------------------- trail
class LoadTrail(LeafSystem):
    """Records the load's position and draws it in Meshcat as a polyline.

    Inputs
    ------
    body_poses : 28
        As ``TiltrotorPlant.body_poses``; the load's position is used [m].

    Outputs
    -------
    None.

    State
    -----
    Abstract: an (n, 4) array of samples (t [s], x, y, z [m]), one per ``period``.

    Parameters
    ----------
    meshcat : Meshcat
        The viewer.
    period : float
        Sampling (and live drawing) period [s].
    path : str
        Meshcat path of the live trail.
    rgba : 4 float
        Colour; ``line_width`` in pixels.
    """

    def __init__(self, meshcat: Meshcat, period: float = 0.05, path: str = "/tiltrotor_trail/load",
                 rgba=(0.9, 0.6, 0.1, 1.0), line_width: float = 2.0) -> None:
        super().__init__()
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"LoadTrail.period must be positive, got {period}")
        self._meshcat = meshcat
        self.path = path
        self.rgba = _rgba(rgba)
        self.line_width = float(line_width)
        self._poses = self.DeclareVectorInputPort(name="body_poses", size=7 * len(POSE_LINKS))
        self._trail = self.DeclareAbstractState(Value[object](np.zeros((0, 4))))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._Append)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=period, offset_sec=period, update=self._Append)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=period, publish=self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    def _Append(self, context: Context, state: State) -> None:
        _, p = _com_pose(self._poses.Eval(context), LOAD_INDEX)
        trail = context.get_abstract_state(self._trail).get_value()
        sample = np.concatenate([[context.get_time()], p])[np.newaxis, :]
        state.get_mutable_abstract_state(self._trail).set_value(np.vstack([trail, sample]))

    def _Draw(self, context: Context) -> None:
        points = self.GetTrail(context)[:, 1:]
        if len(points) >= 2:
            self._meshcat.SetLine(self.path, np.asfortranarray(points.T), self.line_width, self.rgba)

    def GetTrail(self, context: Context) -> NDArray[np.float64]:
        """The samples so far, (n, 4): t [s], x, y, z [m]."""
        return np.asarray(context.get_abstract_state(self._trail).get_value())


class PredictionPolyline(LeafSystem):
    """Draws the MPC's predicted positions over the horizon as a polyline, updated every sample.

    Inputs
    ------
    prediction : 3·N
        Predicted positions [x, y, z] per horizon sample [m] (the MPC's ``mpc_prediction``).

    Outputs
    -------
    None.

    State
    -----
    None.

    Parameters
    ----------
    meshcat : Meshcat
        The viewer.
    horizon : int
        N, the number of predicted samples.
    period : float
        Drawing period [s] (default 0.012 s, the controllers' t_s).
    path : str
        Meshcat path of the polyline; ``rgba`` its colour, ``line_width`` in pixels.
    """

    def __init__(self, meshcat: Meshcat, horizon: int, period: float = 0.012, path: str = "/tiltrotor_prediction",
                 rgba=(0.1, 0.8, 0.2, 1.0), line_width: float = 4.0) -> None:
        super().__init__()
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"PredictionPolyline.horizon must be a positive integer, got {horizon!r}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"PredictionPolyline.period must be positive, got {period}")
        self._meshcat = meshcat
        self.path = path
        self.rgba = _rgba(rgba)
        self.line_width = float(line_width)
        self.horizon = horizon
        self._input = self.DeclareVectorInputPort(name="prediction", size=3 * horizon)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=0.0, publish=self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    def _Draw(self, context: Context) -> None:
        points = np.asarray(self._input.Eval(context)).reshape(self.horizon, 3)
        if self.horizon >= 2 and np.all(np.isfinite(points)):
            self._meshcat.SetLine(self.path, np.asfortranarray(points.T), self.line_width, self.rgba)


# ----------------------------------------------------------------------------- reference
def ReferencePathPoints(trajectory: Trajectory, duration: float, count: int = 400) -> NDArray[np.float64]:
    """(count, 3) positions [m] of ``trajectory`` on [0, ``duration``] s."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be positive, got {duration}")
    if count < 2:
        raise ValueError(f"count must be at least 2, got {count}")
    return np.array([trajectory.evaluate(t).position for t in np.linspace(0.0, duration, count)])


def SetReferencePath(meshcat: Meshcat, points: NDArray[np.float64], path: str = "/tiltrotor_reference",
                     rgba=(0.1, 0.4, 0.9, 1.0), line_width: float = 2.0) -> None:
    """Draw the reference positions ``points`` (n, 3) [m] as a polyline at ``path``."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        raise ValueError(f"reference path must be an (n >= 2, 3) array, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("reference path must be finite")
    meshcat.SetLine(path, np.asfortranarray(points.T), line_width, _rgba(rgba))


# ----------------------------------------------------------------------------- scene
@dataclass
class MeshcatScene:
    """What :func:`AddMeshcatScene` added: the viewer and the systems that feed it."""

    meshcat: Meshcat
    visualizer: MeshcatVisualizer
    scene_graph: SceneGraph
    geometry: TiltrotorGeometry
    trail: LoadTrail | None = None
    trail_segments: int = 100

    def StartRecording(self) -> None:
        """Start recording an animation (frame rate 1/publish period). Call before simulating."""
        self.visualizer.StartRecording(set_transforms_while_recording=False)

    def SaveRecording(self, path: pathlib.Path | str, context: Context | None = None) -> pathlib.Path:
        """Stop recording, publish the animation and write Meshcat's self-contained HTML to ``path``.

        With the root ``context`` of the simulated diagram the load's trail is added to
        the animation too: it grows as the vehicle flies (``trail_segments`` pieces).
        The parent directory is created if needed. Returns the path.
        """
        path = pathlib.Path(path)
        self.visualizer.StopRecording()
        if self.trail is not None and context is not None:
            self._AnimateTrail(self.trail.GetTrail(self.trail.GetMyContextFromRoot(context)))
        self.visualizer.PublishRecording()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.meshcat.StaticHtml(), encoding="utf-8")
        return path

    def _AnimateTrail(self, samples: NDArray[np.float64]) -> None:
        if len(samples) < 2:
            return
        animation = self.visualizer.get_mutable_recording()
        self.meshcat.Delete(self.trail.path)
        root = f"{self.trail.path}_recorded"
        start_time = animation.start_time()
        bounds = np.unique(np.linspace(0, len(samples) - 1, self.trail_segments + 1).astype(int))
        for k, (i, j) in enumerate(zip(bounds[:-1], bounds[1:])):
            segment = f"{root}/{k}"
            self.meshcat.SetLine(segment, np.asfortranarray(samples[i : j + 1, 1:].T), self.trail.line_width,
                                 self.trail.rgba)
            # Hidden at the first frame, shown from the frame at which its last point was recorded.
            shown = animation.frame(max(float(samples[j, 0]), start_time))
            animation.SetProperty(0, segment, "visible", False)
            animation.SetProperty(max(shown, 1), segment, "visible", True)


def AddMeshcatScene(
    builder: DiagramBuilder,
    plant: TiltrotorPlant | TiltrotorMultibodyPlant,
    meshcat: Meshcat | None,
    *,
    params: TiltrotorParams | None = None,
    visuals: VehicleVisuals | None = None,
    reference_path: NDArray[np.float64] | Trajectory | None = None,
    reference_duration: float = 100.0,
    load_trail: bool = True,
    trail_period: float = 0.05,
    publish_period: float = 1.0 / 32.0,
) -> MeshcatScene | None:
    """Show ``plant`` (``TiltrotorPlant`` or ``TiltrotorMultibodyPlant``, already in ``builder``) in ``meshcat``.

    Adds a SceneGraph holding the vehicle's visual geometry, driven by the plant's
    ``body_poses`` output, a MeshcatVisualizer, the reference path (an (n, 3) array of
    positions [m], or a trajectory sampled over ``reference_duration`` s) and the load's
    trail. ``params`` defaults to ``plant.params``. With ``meshcat=None`` nothing is added
    and ``None`` is returned.
    """
    if meshcat is None:
        return None
    params = params if params is not None else getattr(plant, "params", None)
    if not isinstance(params, TiltrotorParams):
        raise ValueError("params must be given (a TiltrotorParams) when the plant has no .params")
    body_poses = plant.GetOutputPort("body_poses")
    scene_graph = builder.AddNamedSystem("visual_scene_graph", SceneGraph())
    geometry = TiltrotorGeometry.AddToBuilder(builder, body_poses, scene_graph, MakeVehicleSpec(params, visuals))
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=publish_period)
    )
    trail = None
    if load_trail:
        trail = builder.AddNamedSystem("load_trail", LoadTrail(meshcat, trail_period))
        meshcat.Delete(trail.path.rsplit("/", 1)[0] or trail.path)  # the trails of earlier runs
        builder.Connect(body_poses, trail.get_input_port(0))
    if reference_path is not None:
        points = (
            ReferencePathPoints(reference_path, reference_duration)
            if isinstance(reference_path, Trajectory) else np.asarray(reference_path, dtype=float)
        )
        SetReferencePath(meshcat, points)
    return MeshcatScene(meshcat, visualizer, scene_graph, geometry, trail)


__all__ = [
    "LOAD_INDEX",
    "LoadTrail",
    "MeshcatScene",
    "ReferencePathPoints",
    "SetReferencePath",
    "StartMeshcatIfAvailable",
    "TiltrotorGeometry",
    "AddMeshcatScene",
]
