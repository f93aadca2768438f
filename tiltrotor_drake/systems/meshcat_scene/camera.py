"""Meshcat's camera: a fixed pose that frames a set of points, or one that follows the vehicle."""


from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pydrake.geometry import (
    Meshcat,
)
from pydrake.systems.framework import Context, LeafSystem

from tiltrotor_drake.systems.meshcat_scene.common import BODY_INDEX, CAMERA_DIRECTION, CAMERA_FOV_DEG, com_pose
from tiltrotor_drake.systems.multibody import POSE_LINKS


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
        _, p = com_pose(self._poses.Eval(context), BODY_INDEX)
        if np.all(np.isfinite(p)):
            self._meshcat.SetCameraPose(p + self.offset, p)
