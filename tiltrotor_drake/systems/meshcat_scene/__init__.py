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

The modules by job: :mod:`.drawing` (the vehicle's geometry, the load's trail, the
predicted horizon, the reference path), :mod:`.camera` (framing and chase cameras),
:mod:`.controls` (the live sliders and :class:`HeadingOffset`), :mod:`.scene`
(:func:`AddMeshcatScene` and the HTML recording) and :mod:`.common` (paths, colours,
the ``body_poses`` layout).
"""

from __future__ import annotations

from tiltrotor_drake.systems.meshcat_scene.camera import ChaseCamera, FrameCamera, FramingCameraPose
from tiltrotor_drake.systems.meshcat_scene.common import (
    BODY_INDEX,
    CAMERA_DIRECTION,
    CAMERA_FOV_DEG,
    LOAD_INDEX,
    PREDICTION_PATH,
    PREDICTION_RGBA,
    REFERENCE_PATH,
    REFERENCE_RGBA,
    TRAIL_PATH,
    TRAIL_RGBA,
)
from tiltrotor_drake.systems.meshcat_scene.controls import (
    HEADING_LIMIT,
    HEADING_SLIDER,
    PAUSE_BUTTON,
    PUSH_SLIDERS,
    RECORD_BUTTON,
    REPLAY_BUTTON,
    AddLiveControls,
    HeadingOffset,
    LiveControls,
)
from tiltrotor_drake.systems.meshcat_scene.drawing import (
    LoadTrail,
    PredictionPolyline,
    ReferencePathPoints,
    SetReferencePath,
    TiltrotorGeometry,
)
from tiltrotor_drake.systems.meshcat_scene.scene import CAMERAS, AddMeshcatScene, MeshcatScene, StartMeshcatIfAvailable

__all__ = [
    "BODY_INDEX",
    "CAMERA_DIRECTION",
    "CAMERA_FOV_DEG",
    "PREDICTION_PATH",
    "PREDICTION_RGBA",
    "REFERENCE_PATH",
    "REFERENCE_RGBA",
    "TRAIL_PATH",
    "TRAIL_RGBA",
    "HEADING_LIMIT",
    "CAMERAS",
    "HEADING_SLIDER",
    "PAUSE_BUTTON",
    "PUSH_SLIDERS",
    "RECORD_BUTTON",
    "REPLAY_BUTTON",
    "AddLiveControls",
    "ChaseCamera",
    "FrameCamera",
    "FramingCameraPose",
    "HeadingOffset",
    "LiveControls",
    "PredictionPolyline",
    "LOAD_INDEX",
    "LoadTrail",
    "MeshcatScene",
    "ReferencePathPoints",
    "SetReferencePath",
    "StartMeshcatIfAvailable",
    "TiltrotorGeometry",
    "AddMeshcatScene",
]
