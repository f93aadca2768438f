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

import dataclasses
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
    Sphere,
    StartMeshcat,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, OutputPort, State
from pydrake.systems.primitives import Adder

from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Trajectory, TrajectorySamples, evaluate_many
from tiltrotor_drake.model.vehicle import MakeVehicleSpec, VehicleSpec, VehicleVisuals
from tiltrotor_drake.systems.multibody import POSE_LINKS, MakeShape, PoseToRigidTransform, TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant

_logger = logging.getLogger(__name__)

#: Index of the load in the ``body_poses`` vector (7 entries per body).
LOAD_INDEX = POSE_LINKS.index("load")
#: Index of the main body in the ``body_poses`` vector.
BODY_INDEX = POSE_LINKS.index("body")

# Meshcat paths double as the legend: the controls panel's scene tree lists them by name.
REFERENCE_PATH = "/reference path (blue)"
TRAIL_PATH = "/load trail (orange)/load"
PREDICTION_PATH = "/predicted horizon (magenta)"
REFERENCE_RGBA = (0.1, 0.4, 0.9, 1.0)
TRAIL_RGBA = (0.9, 0.6, 0.1, 1.0)
PREDICTION_RGBA = (0.85, 0.1, 0.75, 1.0)
#: Meshcat's default perspective camera: vertical field of view [deg].
CAMERA_FOV_DEG = 75.0
#: Default viewing direction of the fixed camera (from the target towards the camera), z up.
CAMERA_DIRECTION = (1.0, -1.5, 0.9)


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

    def __init__(self, meshcat: Meshcat, period: float = 0.05, path: str = TRAIL_PATH,
                 rgba=TRAIL_RGBA, line_width: float = 2.0) -> None:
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
    """Draws the MPC's predicted positions over the horizon as a polyline with a marker per sample.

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
        Meshcat path: the polyline is ``path/line``, the sample markers ``path/points/<j>``.
    rgba : 4 float
        Colour (magenta by default: no other object uses it); ``line_width`` in pixels
        (browsers may draw WebGL lines one pixel wide, hence the markers);
        ``point_radius`` [m] of the markers.

    While a Meshcat recording runs, the markers' poses are recorded too, so the horizon
    moves in the saved HTML animation.
    """

    def __init__(self, meshcat: Meshcat, horizon: int, period: float = 0.012, path: str = PREDICTION_PATH,
                 rgba=PREDICTION_RGBA, line_width: float = 4.0, point_radius: float = 0.012) -> None:
        super().__init__()
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"PredictionPolyline.horizon must be a positive integer, got {horizon!r}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"PredictionPolyline.period must be positive, got {period}")
        if not (math.isfinite(point_radius) and point_radius > 0.0):
            raise ValueError(f"PredictionPolyline.point_radius must be positive, got {point_radius}")
        self._meshcat = meshcat
        self.path = path
        self.rgba = _rgba(rgba)
        self.line_width = float(line_width)
        self.horizon = horizon
        for j in range(horizon):
            meshcat.SetObject(f"{path}/points/{j}", Sphere(point_radius), self.rgba)
        self._input = self.DeclareVectorInputPort(name="prediction", size=3 * horizon)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=0.0, publish=self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    def _Draw(self, context: Context) -> None:
        points = np.asarray(self._input.Eval(context)).reshape(self.horizon, 3)
        if not np.all(np.isfinite(points)):
            return
        if self.horizon >= 2:
            self._meshcat.SetLine(f"{self.path}/line", np.asfortranarray(points.T), self.line_width, self.rgba)
        t = context.get_time()
        for j, p in enumerate(points):
            self._meshcat.SetTransform(f"{self.path}/points/{j}", RigidTransform(p), t)


# ----------------------------------------------------------------------------- reference
def ReferencePathPoints(trajectory: Trajectory, duration: float, count: int = 400) -> NDArray[np.float64]:
    """(count, 3) positions [m] of ``trajectory`` on [0, ``duration``] s."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be positive, got {duration}")
    if count < 2:
        raise ValueError(f"count must be at least 2, got {count}")
    return evaluate_many(trajectory, np.linspace(0.0, duration, count)).position


def SetReferencePath(meshcat: Meshcat, points: NDArray[np.float64], path: str = REFERENCE_PATH,
                     rgba=REFERENCE_RGBA, line_width: float = 2.0) -> None:
    """Draw the reference positions ``points`` (n, 3) [m] as a polyline at ``path``."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        raise ValueError(f"reference path must be an (n >= 2, 3) array, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("reference path must be finite")
    meshcat.SetLine(path, np.asfortranarray(points.T), line_width, _rgba(rgba))


# ----------------------------------------------------------------------------- camera
def FramingCameraPose(points: NDArray[np.float64], direction=CAMERA_DIRECTION, fov_deg: float = CAMERA_FOV_DEG,
                      aspect: float = 16.0 / 9.0, margin: float = 1.15, min_radius: float = 1.0,
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera position and target [m] that frame ``points`` (n, 3): the bounding box is in view.

    The target is the centre of the box; the camera looks at it along ``direction`` from
    the distance at which the box's enclosing sphere (radius at least ``min_radius``,
    times ``margin``) fits the narrower of the vertical field of view ``fov_deg`` and the
    horizontal one of an ``aspect`` (width / height) window.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 1 or not np.all(np.isfinite(points)):
        raise ValueError(f"points must be a finite (n >= 1, 3) array, got shape {points.shape}")
    direction = np.asarray(direction, dtype=float)
    if direction.shape != (3,) or not np.linalg.norm(direction) > 0:
        raise ValueError(f"direction must be a non-zero 3-vector, got {direction}")
    if not (0.0 < fov_deg < 180.0 and aspect > 0.0 and margin > 0.0 and min_radius > 0.0):
        raise ValueError("fov_deg must be in (0, 180), aspect, margin and min_radius positive")
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    radius = margin * max(min_radius, 0.5 * float(np.linalg.norm(hi - lo)))
    half_v = math.radians(fov_deg) / 2.0
    half = min(half_v, math.atan(aspect * math.tan(half_v)))
    distance = radius / math.sin(half)
    return target + distance * direction / np.linalg.norm(direction), target


def FrameCamera(meshcat: Meshcat, points: NDArray[np.float64], **kwargs) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Point Meshcat's camera at the bounding box of ``points`` (see :func:`FramingCameraPose`)."""
    camera, target = FramingCameraPose(points, **kwargs)
    meshcat.SetCameraPose(camera, target)
    return camera, target


class ChaseCamera(LeafSystem):
    """Keeps Meshcat's camera at a fixed offset from the vehicle, looking at it.

    Inputs
    ------
    body_poses : 28
        As ``TiltrotorPlant.body_poses``; the main body's position is followed [m].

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
    offset : 3 float
        Camera position relative to the vehicle [m] (world axes).
    period : float
        Update period [s].

    The camera of a saved HTML recording is not animated (Meshcat's orbit controls keep
    their own target); recordings keep the framing camera.
    """

    def __init__(self, meshcat: Meshcat, offset=(1.2, -1.8, 0.9), period: float = 1.0 / 32.0) -> None:
        super().__init__()
        offset = np.asarray(offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)) or not np.linalg.norm(offset) > 0:
            raise ValueError(f"ChaseCamera.offset must be a finite non-zero 3-vector, got {offset}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"ChaseCamera.period must be positive, got {period}")
        self._meshcat = meshcat
        self.offset = offset
        self._poses = self.DeclareVectorInputPort(name="body_poses", size=7 * len(POSE_LINKS))
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=0.0, publish=self._Follow)
        self.DeclareForcedPublishEvent(self._Follow)

    def _Follow(self, context: Context) -> None:
        _, p = _com_pose(self._poses.Eval(context), BODY_INDEX)
        if np.all(np.isfinite(p)):
            self._meshcat.SetCameraPose(p + self.offset, p)


# ----------------------------------------------------------------------------- live controls
class HeadingOffset:
    """A reference trajectory with an adjustable heading: yaw = base yaw + offset(t).

    :meth:`Retarget` (called by :class:`LiveControls` when the heading slider moves)
    schedules a ramp from the current offset to a new one at ``rate`` [rad/s]: the
    reference yaw and yaw rate stay consistent for the controllers (the MPCs evaluate the
    trajectory over their horizon too); the ramp's corners are not smoothed (the yaw
    acceleration is the base's). Positions are the base's. The ramps are kept in this
    object, outside any Context (they come from a person at the sliders): simulating the
    same diagram again replays them.
    """

    def __init__(self, base: Trajectory, rate: float = 0.5) -> None:
        if not hasattr(base, "evaluate"):
            raise ValueError(f"base must have evaluate(t), got {type(base).__name__}")
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"HeadingOffset.rate must be positive, got {rate}")
        self.base = base
        self.rate = float(rate)
        self._ramps: list[tuple[float, float, float]] = []  # (start time, start offset, end offset)

    def offset(self, t: float) -> tuple[float, float]:
        """The heading offset [rad] and its rate [rad/s] at time ``t`` [s]."""
        value, rate = 0.0, 0.0
        for t0, a, b in self._ramps:
            if t < t0:
                break
            span = abs(b - a) / self.rate
            if t >= t0 + span:
                value, rate = b, 0.0
            else:
                value, rate = a + math.copysign(self.rate, b - a) * (t - t0), math.copysign(self.rate, b - a)
        return value, rate

    def Retarget(self, t: float, target: float) -> None:
        """From time ``t`` [s] on, move the offset towards ``target`` [rad]."""
        if not math.isfinite(target):
            raise ValueError(f"heading offset must be finite, got {target}")
        self._ramps = [r for r in self._ramps if r[0] <= t]
        self._ramps.append((float(t), self.offset(t)[0], float(target)))

    def evaluate(self, t: float):
        sample = self.base.evaluate(t)
        value, rate = self.offset(t)
        return dataclasses.replace(sample, yaw=sample.yaw + value, yaw_rate=sample.yaw_rate + rate)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (defined here: ``__getattr__`` would hand out the base's, without the offset)."""
        base = evaluate_many(self.base, times)
        offsets = np.array([self.offset(float(t)) for t in np.asarray(times, dtype=float)]).reshape(-1, 2)
        return dataclasses.replace(base, yaw=base.yaw + offsets[:, 0], yaw_rate=base.yaw_rate + offsets[:, 1])

    def __getattr__(self, name):  # period, duration, … of the base trajectory
        if name == "base":  # not set yet (a copy being made): no recursion
            raise AttributeError(name)
        return getattr(self.base, name)


#: Slider name → (coordinate index in q, range [N or N·m], step).
PUSH_SLIDERS: dict[str, tuple[int, float, float]] = {
    "push x [N]": (0, 3.0, 0.1),
    "push y [N]": (1, 3.0, 0.1),
    "push z [N]": (2, 5.0, 0.1),
    "push load γ1 [N·m]": (8, 0.3, 0.01),
    "push load γ2 [N·m]": (9, 0.3, 0.01),
}
HEADING_SLIDER = "reference heading offset [rad]"
#: Range of the heading slider [rad]: ±π (every controller flies any heading in the reference's
#: heading frame; a 1 rad and a π rad ramp on the Chapter 5 circle are tracked like ψ_r = 0).
HEADING_LIMIT: float = math.pi
PAUSE_BUTTON = "pause / resume (space)"
RECORD_BUTTON = "record: stop and save / restart (R)"
REPLAY_BUTTON = "replay the recording"


class LiveControls(LeafSystem):
    """Meshcat sliders that push the vehicle and turn the reference heading while a run flies.

    Adds the sliders of :data:`PUSH_SLIDERS` (a generalized force on x, y, z and the load
    angles) and :data:`HEADING_SLIDER` to the Meshcat controls panel, reads them every
    ``period`` and holds the values in its state.

    Inputs
    ------
    None.

    Outputs
    -------
    generalized_force : 10
        The pushes on the generalized coordinates [N, N·m] (order of (2.53)); add it to
        the plant's ``disturbance`` input.

    State
    -----
    Discrete: the 10 generalized forces and the heading offset [rad] last read.

    Parameters
    ----------
    meshcat : Meshcat
        The viewer (sliders are added at construction; :meth:`Remove` deletes them).
    heading : HeadingOffset or None
        The reference whose heading the slider moves (None: no heading slider).
    period : float
        How often the sliders are read [s].
    """

    def __init__(self, meshcat: Meshcat, heading: HeadingOffset | None = None, period: float = 0.05) -> None:
        super().__init__()
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"LiveControls.period must be positive, got {period}")
        self._meshcat = meshcat
        self.heading = heading
        names = set(meshcat.GetSliderNames())
        for name, (_, limit, step) in PUSH_SLIDERS.items():
            if name in names:
                meshcat.DeleteSlider(name)
            meshcat.AddSlider(name, -limit, limit, step, 0.0)
        if heading is not None:
            if HEADING_SLIDER in names:
                meshcat.DeleteSlider(HEADING_SLIDER)
            meshcat.AddSlider(HEADING_SLIDER, -HEADING_LIMIT, HEADING_LIMIT, 0.05, 0.0)
        self._state = self.DeclareDiscreteState(11)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0, update=self._Read)
        self.DeclareVectorOutputPort("generalized_force", 10, self._Output, prerequisites_of_calc={self.xd_ticket()})

    def _Read(self, context: Context, discrete_state) -> None:
        x = np.array(context.get_discrete_state(self._state).get_value())
        for name, (i, _, _) in PUSH_SLIDERS.items():
            x[i] = self._meshcat.GetSliderValue(name)
        if self.heading is not None:
            target = self._meshcat.GetSliderValue(HEADING_SLIDER)
            if target != x[10]:
                self.heading.Retarget(context.get_time(), target)
                x[10] = target
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)

    def _Output(self, context: Context, output) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[:10])

    def Remove(self) -> None:
        """Delete the sliders from the controls panel."""
        names = set(self._meshcat.GetSliderNames())
        for name in [*PUSH_SLIDERS, HEADING_SLIDER]:
            if name in names:
                self._meshcat.DeleteSlider(name)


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


def AddLiveControls(builder: DiagramBuilder, meshcat: Meshcat, heading: HeadingOffset | None,
                    disturbance: OutputPort | None) -> tuple[LiveControls, OutputPort]:
    """Add :class:`LiveControls`; return it and the port of ``disturbance`` + the pushes (or the pushes alone).

    Connect the returned port to the plant's ``disturbance`` input instead of ``disturbance``.
    """
    controls = builder.AddNamedSystem("live_controls", LiveControls(meshcat, heading))
    if disturbance is None:
        return controls, controls.get_output_port()
    adder = builder.AddNamedSystem("disturbance_plus_pushes", Adder(2, 10))
    builder.Connect(disturbance, adder.get_input_port(0))
    builder.Connect(controls.get_output_port(), adder.get_input_port(1))
    return controls, adder.get_output_port()


__all__ = [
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
