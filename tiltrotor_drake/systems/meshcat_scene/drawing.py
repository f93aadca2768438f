"""The scene's geometry and lines: the vehicle's visual geometry, the load's trail, the MPC's predicted
horizon and the reference path."""


from __future__ import annotations

import math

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
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, OutputPort, State

from tiltrotor_drake.model.trajectories import Trajectory, evaluate_many
from tiltrotor_drake.model.vehicle import VehicleSpec
from tiltrotor_drake.systems.meshcat_scene.common import (
    LOAD_INDEX,
    PREDICTION_PATH,
    PREDICTION_RGBA,
    REFERENCE_PATH,
    REFERENCE_RGBA,
    TRAIL_PATH,
    TRAIL_RGBA,
    com_pose,
    rgba_of,
)
from tiltrotor_drake.systems.multibody import POSE_LINKS, MakeShape, PoseToRigidTransform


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
            wxyz, p = com_pose(body_poses, i)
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
        self.rgba = rgba_of(rgba)
        self.line_width = float(line_width)
        self._poses = self.DeclareVectorInputPort(name="body_poses", size=7 * len(POSE_LINKS))
        self._trail = self.DeclareAbstractState(Value[object](np.zeros((0, 4))))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._Append)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=period, offset_sec=period, update=self._Append)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=period, publish=self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    def _Append(self, context: Context, state: State) -> None:
        _, p = com_pose(self._poses.Eval(context), LOAD_INDEX)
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
        self.rgba = rgba_of(rgba)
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
    meshcat.SetLine(path, np.asfortranarray(points.T), line_width, rgba_of(rgba))
