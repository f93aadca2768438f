"""What the scene's systems share: the layout of ``body_poses``, the Meshcat paths (which double as
the legend), the colours and the camera's defaults."""


from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pydrake.geometry import (
    Rgba,
)

from tiltrotor_drake.systems.multibody import POSE_LINKS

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


def rgba_of(values: tuple[float, ...] | list[float]) -> Rgba:
    """A Drake Rgba from (r, g, b, a) in [0, 1]."""
    return Rgba(*[float(v) for v in values])


def com_pose(body_poses: NDArray[np.float64], i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(quaternion wxyz, position) of body ``i`` in the stacked body poses (7 per body)."""
    block = body_poses[7 * i : 7 * i + 7]
    return block[:4], block[4:]
