"""The vehicle model: a spec generated from :class:`~tiltrotor_drake.params.TiltrotorParams`, and its SDF."""

from tiltrotor_drake.models.vehicle import (
    MODEL_NAME,
    TILTROTOR_SDF_PATH,
    JointSpec,
    LinkSpec,
    MakeTiltrotorSdf,
    MakeVehicleSpec,
    Pose,
    PropellerSpec,
    ShapeKind,
    VehicleSpec,
    VehicleVisuals,
    VisualSpec,
    WriteTiltrotorSdf,
)

__all__ = [
    "MODEL_NAME",
    "TILTROTOR_SDF_PATH",
    "JointSpec",
    "LinkSpec",
    "MakeTiltrotorSdf",
    "MakeVehicleSpec",
    "Pose",
    "PropellerSpec",
    "ShapeKind",
    "VehicleSpec",
    "VehicleVisuals",
    "VisualSpec",
    "WriteTiltrotorSdf",
]
