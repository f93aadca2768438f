"""The whole scene (:func:`AddMeshcatScene`): geometry, visualizer, reference path, trail and camera, and
the HTML recording of a run (:class:`MeshcatScene`)."""


from __future__ import annotations

import logging
import pathlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    SceneGraph,
    StartMeshcat,
)
from pydrake.systems.framework import Context, DiagramBuilder

from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Trajectory
from tiltrotor_drake.model.vehicle import MakeVehicleSpec, VehicleVisuals
from tiltrotor_drake.systems.meshcat_scene.camera import ChaseCamera, FrameCamera
from tiltrotor_drake.systems.meshcat_scene.drawing import (
    LoadTrail,
    PredictionPolyline,
    ReferencePathPoints,
    SetReferencePath,
    TiltrotorGeometry,
)
from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant

_logger = logging.getLogger(__package__)  # the package's name: tiltrotor_drake.systems.meshcat_scene


def StartMeshcatIfAvailable(quiet: bool = False) -> Meshcat | None:
    """``StartMeshcat()``, or ``None`` (with a log message) when Meshcat cannot run here.

    Drake refuses to start Meshcat when ``DRAKE_ALLOW_NETWORK`` excludes it, and the
    server can fail to bind a port; in both cases the caller simulates without a viewer.
    ``quiet``: Drake's "Meshcat listening for connections at …" line is not logged (a Meshcat
    started only to record a run has no viewer to connect).
    """
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    if quiet:
        drake_log.setLevel(max(level, logging.WARNING))
    try:
        return StartMeshcat()
    except RuntimeError as err:
        _logger.info("Meshcat is not available, continuing without a viewer: %s", err)
        return None
    finally:
        drake_log.setLevel(level)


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
    camera: str = "fixed"
    chase: ChaseCamera | None = None
    reference_points: NDArray[np.float64] | None = None
    prediction: PredictionPolyline | None = None
    cable_length: float = 0.0
    has_recording: bool = False

    def StartRecording(self, live: bool = False) -> None:
        """Start recording an animation (frame rate 1/publish period). Call before simulating.

        ``live``: keep updating the browsers while recording (a live run); otherwise the
        poses only go into the recording (faster).
        """
        self.visualizer.StartRecording(set_transforms_while_recording=live)
        self.has_recording = True

    def SaveRecording(self, path: pathlib.Path | str, context: Context | None = None) -> pathlib.Path:
        """Stop recording, publish the animation and write Meshcat's self-contained HTML to ``path``.

        With the root ``context`` of the simulated diagram the load's trail is added to
        the animation too: it grows as the vehicle flies (``trail_segments`` pieces), and
        the camera frames the reference and the flown path. The predicted horizon's
        markers move with the recording; its line (the last horizon) is hidden.
        The parent directory is created if needed. Returns the path.
        """
        path = pathlib.Path(path)
        self.visualizer.StopRecording()
        samples = None
        if self.trail is not None and context is not None:
            samples = self.trail.GetTrail(self.trail.GetMyContextFromRoot(context))
            self._AnimateTrail(samples)
        self._FrameRecording(samples)
        if self.prediction is not None:
            self.visualizer.get_mutable_recording().SetProperty(0, f"{self.prediction.path}/line", "visible", False)
        self.visualizer.PublishRecording()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.meshcat.StaticHtml(), encoding="utf-8")
        return path

    def _FrameRecording(self, samples: NDArray[np.float64] | None) -> None:
        points = [] if self.reference_points is None else [self.reference_points]
        if samples is not None and len(samples):
            load = samples[:, 1:]
            points += [load, load + np.array([0.0, 0.0, self.cable_length])]  # the vehicle hangs above
        if points:
            FrameCamera(self.meshcat, np.vstack(points))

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


CAMERAS = ("fixed", "chase")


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
    camera: str = "fixed",
    initial_position: NDArray[np.float64] | None = None,
) -> MeshcatScene | None:
    """Show ``plant`` (``TiltrotorPlant`` or ``TiltrotorMultibodyPlant``, already in ``builder``) in ``meshcat``.

    Adds a SceneGraph holding the vehicle's visual geometry, driven by the plant's
    ``body_poses`` output, a MeshcatVisualizer, the reference path (an (n, 3) array of
    positions [m], or a trajectory sampled over ``reference_duration`` s) and the load's
    trail. ``params`` defaults to ``plant.params``. With ``meshcat=None`` nothing is added
    and ``None`` is returned.

    ``camera``: ``fixed`` looks at the bounding box of the reference path and
    ``initial_position`` [m] (the vehicle's start); ``chase`` follows the vehicle
    (:class:`ChaseCamera`).
    """
    if meshcat is None:
        return None
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, got {camera!r}")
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
    points = None
    if reference_path is not None:
        points = (
            ReferencePathPoints(reference_path, reference_duration)
            if isinstance(reference_path, Trajectory) else np.asarray(reference_path, dtype=float)
        )
        SetReferencePath(meshcat, points)
    frame = [p for p in (points, None if initial_position is None else np.reshape(initial_position, (1, 3)))
             if p is not None]
    if frame:  # the vehicle's path and, a cable length below, the load's
        frame = np.vstack(frame)
        FrameCamera(meshcat, np.vstack([frame, frame - np.array([0.0, 0.0, params.cable_length])]))
    chase = None
    if camera == "chase":
        chase = builder.AddNamedSystem("chase_camera", ChaseCamera(meshcat, period=publish_period))
        builder.Connect(body_poses, chase.get_input_port(0))
    return MeshcatScene(meshcat, visualizer, scene_graph, geometry, trail, camera=camera, chase=chase,
                        reference_points=points, cable_length=params.cable_length)
