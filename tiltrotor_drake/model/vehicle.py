"""The vehicle as links, joints and visual geometry, generated from :class:`TiltrotorParams`.

One description, :func:`MakeVehicleSpec`, feeds both the SDF file of this package
(:func:`MakeTiltrotorSdf`, committed as ``tiltrotor.sdf`` and kept in sync by a test)
and the MultibodyPlant twin (:mod:`tiltrotor_drake.systems.multibody`), so the two
cannot drift apart.

Links (frames at zero configuration, model frame = frame B):

* ``body``: frame B itself; centre of mass at d₁ (2.6), inertia I₁ about it.
* ``rotor_r`` / ``rotor_l``: frame C₂ / C₃ at the rotor's centre of mass d₂ / d₃,
  rotated by Rx(∓β) (2.3–2.4); the tilt joint turns about the link's own y axis,
  so R_C2^B = Rx(−β)·Ry(α_r). Thrust acts along the link's z axis.
* ``load_gimbal``: massless link at the origin of B between the two load joints.
* ``load``: frame C₄ at the load's centre of mass, l below the origin of B;
  ``gamma_2`` turns the gimbal about y of B, then ``gamma_1`` turns the load about
  x of the gimbal, so R_C4^B = Ry(γ₂)·Rx(γ₁) (2.5).

The floating joint of ``body`` is not written in the SDF (SDFormat has no
roll-pitch-yaw floating joint); parsers make the body free (Drake: a quaternion
floating joint). Add a Drake ``RpyFloatingJoint`` from the world to ``body`` before
``Finalize()`` to get the twin's coordinates.

Table 1's inertias are not those of physical rigid bodies: the main body has
I_zz > I_xx + I_yy and the rotors I_yy (identified with the servo) > I_xx + I_zz.
The SDF carries them verbatim; Drake's SDF parser warns and substitutes a
"plausible" inertia. The twin built in code therefore adds its bodies with
``SpatialInertia(..., skip_validity_check=True)``, and the twin parsed from a user's
SDF of this layout (:mod:`tiltrotor_drake.systems.vehicle_sdf`) reads the file's
inertias itself and carries them on bodies welded to the parsed links.

Run ``python -m tiltrotor_drake.model`` to rewrite ``tiltrotor.sdf``.
"""

from __future__ import annotations

import enum
import math
import pathlib
import sys
from dataclasses import dataclass, field

from tiltrotor_drake.model.params import TiltrotorParams

Vector3 = tuple[float, float, float]
Rgba = tuple[float, float, float, float]

#: The committed SDF of the default (Table 1) parameters.
TILTROTOR_SDF_PATH = pathlib.Path(__file__).with_name("tiltrotor.sdf")
#: Name of the model (and of the Drake model instance).
MODEL_NAME = "tiltrotor"


@dataclass(frozen=True)
class VehicleVisuals:
    """Sizes [m] and colours (RGBA in [0, 1]) of the visual geometry. No physics here.

    Attributes
    ----------
    body_box : 3 float
        Box of the main body, centred on its centre of mass [m].
    arm_width : float
        Side of the square cross-section of the arms from B to each rotor [m].
    rotor_radius, rotor_thickness : float
        Disc of each rotor, centred on its centre of mass, normal along thrust [m].
    nacelle_radius, nacelle_length : float
        Cylinder of each servo/motor nacelle, along the tilt (y) axis [m].
    load_radius : float
        Sphere of the load [m].
    cable_radius : float
        Cylinder of the rod from the origin of B to the load [m].
    """

    body_box: Vector3 = (0.16, 0.12, 0.10)
    arm_width: float = 0.015
    rotor_radius: float = 0.127
    rotor_thickness: float = 0.004
    nacelle_radius: float = 0.018
    nacelle_length: float = 0.05
    load_radius: float = 0.04
    cable_radius: float = 0.002
    body_color: Rgba = (0.2, 0.3, 0.6, 1.0)
    arm_color: Rgba = (0.3, 0.3, 0.3, 1.0)
    rotor_r_color: Rgba = (0.85, 0.2, 0.2, 0.6)
    rotor_l_color: Rgba = (0.2, 0.7, 0.3, 0.6)
    nacelle_color: Rgba = (0.15, 0.15, 0.15, 1.0)
    load_color: Rgba = (0.9, 0.6, 0.1, 1.0)
    cable_color: Rgba = (0.1, 0.1, 0.1, 1.0)

    def __post_init__(self) -> None:
        sizes = {
            "arm_width": self.arm_width, "rotor_radius": self.rotor_radius,
            "rotor_thickness": self.rotor_thickness, "nacelle_radius": self.nacelle_radius,
            "nacelle_length": self.nacelle_length, "load_radius": self.load_radius,
            "cable_radius": self.cable_radius,
        }
        sizes.update({f"body_box[{i}]": v for i, v in enumerate(self.body_box)})
        for name, value in sizes.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"VehicleVisuals.{name} must be positive, got {value}")


class ShapeKind(enum.Enum):
    """Visual shapes used by the vehicle."""

    BOX = "box"  #: size = (x, y, z) [m]
    CYLINDER = "cylinder"  #: size = (radius, length) [m], axis along z of the geometry frame
    SPHERE = "sphere"  #: size = (radius,) [m]


@dataclass(frozen=True)
class Pose:
    """A pose as translation [m] and fixed-axis roll-pitch-yaw [rad]: R = Rz(yaw)·Ry(pitch)·Rx(roll)."""

    xyz: Vector3 = (0.0, 0.0, 0.0)
    rpy: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class VisualSpec:
    """One visual geometry of a link, posed in the link frame."""

    name: str
    shape: ShapeKind
    size: tuple[float, ...]
    pose: Pose
    rgba: Rgba


@dataclass(frozen=True)
class LinkSpec:
    """A rigid link: mass [kg], centre of mass [m] and inertia about it [kg·m²], in the link frame.

    ``pose`` is the link frame in the model frame (B) at zero configuration.
    """

    name: str
    mass: float
    com: Vector3
    inertia: tuple[Vector3, Vector3, Vector3]
    pose: Pose
    visuals: tuple[VisualSpec, ...] = ()


@dataclass(frozen=True)
class JointSpec:
    """A revolute joint. The joint frame is ``pose`` in the child link frame; ``axis`` is in it.

    ``coordinate`` is the index of the joint angle in q (2.1); ``damping`` [N·m·s/rad] is μ of it;
    ``actuated`` joints take a servo torque (the order of actuated joints is that of u[2:]).
    """

    name: str
    parent: str
    child: str
    pose: Pose
    axis: Vector3
    damping: float
    coordinate: int
    actuated: bool = False


@dataclass(frozen=True)
class PropellerSpec:
    """A propeller on a link: thrust ``f`` along z of the link at its origin and moment ``moment_ratio·f`` about z."""

    link: str
    command_index: int
    moment_ratio: float


@dataclass(frozen=True)
class VehicleSpec:
    """Links, joints and propellers of the vehicle (see the module docstring)."""

    links: tuple[LinkSpec, ...]
    joints: tuple[JointSpec, ...]
    propellers: tuple[PropellerSpec, ...]
    base_link: str = "body"
    model_name: str = MODEL_NAME
    visuals: VehicleVisuals = field(default_factory=VehicleVisuals)

    def link(self, name: str) -> LinkSpec:
        """The link called ``name``."""
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(name)


def MakeVehicleSpec(params: TiltrotorParams | None = None, visuals: VehicleVisuals | None = None) -> VehicleSpec:
    """The vehicle of Chapter 2 for ``params`` (default: Table 1) with ``visuals``."""
    params = params if params is not None else TiltrotorParams()
    visuals = visuals if visuals is not None else VehicleVisuals()
    if not isinstance(params, TiltrotorParams):
        raise ValueError(f"params must be a TiltrotorParams, got {type(params).__name__}")
    v = visuals
    length = params.cable_length
    zero = (0.0, 0.0, 0.0)
    half_pi = 0.5 * math.pi

    def arm(name: str, tip: Vector3) -> VisualSpec:
        # A bar from the origin of B to the rotor's centre of mass, in the body frame.
        dx, dy, dz = tip
        span = math.sqrt(dx * dx + dy * dy + dz * dz)
        yaw = math.atan2(-dx, dy) + 0.0  # the bar's local y axis points from B to the rotor
        roll = math.atan2(dz, math.hypot(dx, dy)) + 0.0
        return VisualSpec(
            name, ShapeKind.BOX, (v.arm_width, span, v.arm_width),
            Pose((0.5 * dx, 0.5 * dy, 0.5 * dz), (roll, 0.0, yaw)), v.arm_color,
        )

    def rotor_visuals(side: str, color: Rgba) -> tuple[VisualSpec, ...]:
        return (
            VisualSpec(f"{side}_disc", ShapeKind.CYLINDER, (v.rotor_radius, v.rotor_thickness),
                       Pose(), color),
            VisualSpec(f"{side}_nacelle", ShapeKind.CYLINDER, (v.nacelle_radius, v.nacelle_length),
                       Pose(zero, (half_pi, 0.0, 0.0)), v.nacelle_color),
        )

    links = (
        LinkSpec(
            "body", params.m1, params.d1, params.I1, Pose(),
            (
                VisualSpec("body_box", ShapeKind.BOX, v.body_box, Pose(params.d1), v.body_color),
                arm("arm_r", params.d2),
                arm("arm_l", params.d3),
            ),
        ),
        LinkSpec("rotor_r", params.m2, zero, params.I2, Pose(params.d2, (-params.beta, 0.0, 0.0)),
                 rotor_visuals("rotor_r", v.rotor_r_color)),
        LinkSpec("rotor_l", params.m3, zero, params.I3, Pose(params.d3, (params.beta, 0.0, 0.0)),
                 rotor_visuals("rotor_l", v.rotor_l_color)),
        LinkSpec("load_gimbal", 0.0, zero, (zero, zero, zero), Pose()),
        LinkSpec(
            "load", params.m4, zero, params.I4, Pose((0.0, 0.0, -length)),
            (
                VisualSpec("load_sphere", ShapeKind.SPHERE, (v.load_radius,), Pose(), v.load_color),
                VisualSpec("cable", ShapeKind.CYLINDER, (v.cable_radius, length),
                           Pose((0.0, 0.0, 0.5 * length)), v.cable_color),
            ),
        ),
    )
    mu = params.friction
    joints = (
        JointSpec("alpha_r", "body", "rotor_r", Pose(), (0.0, 1.0, 0.0), mu[6], 6, actuated=True),
        JointSpec("alpha_l", "body", "rotor_l", Pose(), (0.0, 1.0, 0.0), mu[7], 7, actuated=True),
        JointSpec("gamma_2", "body", "load_gimbal", Pose(), (0.0, 1.0, 0.0), mu[9], 9),
        JointSpec("gamma_1", "load_gimbal", "load", Pose((0.0, 0.0, length)), (1.0, 0.0, 0.0), mu[8], 8),
    )
    propellers = (
        PropellerSpec("rotor_r", 0, +params.drag_ratio),
        PropellerSpec("rotor_l", 1, -params.drag_ratio),
    )
    return VehicleSpec(links, joints, propellers, visuals=visuals)


# ----------------------------------------------------------------------------- SDF
def _num(x: float) -> str:
    return repr(float(x))


def _nums(values) -> str:
    return " ".join(_num(x) for x in values)


def _pose(pose: Pose, relative_to: str | None = None) -> str:
    attr = f' relative_to="{relative_to}"' if relative_to else ""
    return f"<pose{attr}>{_nums(pose.xyz)} {_nums(pose.rpy)}</pose>"


def _geometry(visual: VisualSpec) -> str:
    if visual.shape is ShapeKind.BOX:
        return f"<box><size>{_nums(visual.size)}</size></box>"
    if visual.shape is ShapeKind.CYLINDER:
        radius, length = visual.size
        return f"<cylinder><radius>{_num(radius)}</radius><length>{_num(length)}</length></cylinder>"
    (radius,) = visual.size
    return f"<sphere><radius>{_num(radius)}</radius></sphere>"


def MakeTiltrotorSdf(params: TiltrotorParams | None = None, visuals: VehicleVisuals | None = None) -> str:
    """SDFormat 1.9 text of the vehicle for ``params`` (see the module docstring for the caveats)."""
    spec = MakeVehicleSpec(params, visuals)
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by tiltrotor_drake.model.vehicle from TiltrotorParams; do not edit.",
        "     Regenerate: python -m tiltrotor_drake.model",
        "     Table 1 inertias of body and rotors violate the triangle inequality (see the module",
        "     docstring); thrust f and drag torque (k_tau/b) f act on the rotor links along +z. -->",
        '<sdf version="1.9">',
        f'  <model name="{spec.model_name}">',
    ]
    for link in spec.links:
        I = link.inertia
        out += [
            f'    <link name="{link.name}">',
            f"      {_pose(link.pose, '__model__')}",
            "      <inertial>",
            f"        <pose>{_nums(link.com)} 0.0 0.0 0.0</pose>",
            f"        <mass>{_num(link.mass)}</mass>",
            "        <inertia>"
            f"<ixx>{_num(I[0][0])}</ixx><ixy>{_num(I[0][1])}</ixy><ixz>{_num(I[0][2])}</ixz>"
            f"<iyy>{_num(I[1][1])}</iyy><iyz>{_num(I[1][2])}</iyz><izz>{_num(I[2][2])}</izz>"
            "</inertia>",
            "      </inertial>",
        ]
        for visual in link.visuals:
            out += [
                f'      <visual name="{visual.name}">',
                f"        {_pose(visual.pose)}",
                f"        <geometry>{_geometry(visual)}</geometry>",
                f"        <material><diffuse>{_nums(visual.rgba)}</diffuse></material>",
                "      </visual>",
            ]
        out.append("    </link>")
    for joint in spec.joints:
        out += [
            f'    <joint name="{joint.name}" type="revolute">',
            f"      <parent>{joint.parent}</parent>",
            f"      <child>{joint.child}</child>",
            f"      {_pose(joint.pose)}",
            "      <axis>",
            f"        <xyz>{_nums(joint.axis)}</xyz>",
            f"        <dynamics><damping>{_num(joint.damping)}</damping></dynamics>",
            "        <limit><lower>-1e16</lower><upper>1e16</upper></limit>",
            "      </axis>",
            "    </joint>",
        ]
    out += ["  </model>", "</sdf>", ""]
    return "\n".join(out)


def WriteTiltrotorSdf(path: pathlib.Path | str = TILTROTOR_SDF_PATH, params: TiltrotorParams | None = None) -> pathlib.Path:
    """Write :func:`MakeTiltrotorSdf` to ``path`` and return the path."""
    path = pathlib.Path(path)
    path.write_text(MakeTiltrotorSdf(params), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    """Rewrite ``tiltrotor.sdf`` (or the path given as the only argument)."""
    argv = sys.argv[1:] if argv is None else argv
    path = WriteTiltrotorSdf(argv[0] if argv else TILTROTOR_SDF_PATH)
    print(f"wrote {path}")
    return 0
