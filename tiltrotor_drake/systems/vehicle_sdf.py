"""A user's vehicle from an SDF file of the layout of ``tiltrotor.sdf``, through Drake's parser.

:func:`ReadVehicleSdf` reads the parameters of Chapter 2 from the file:

* Drake's ``Parser`` gives the masses, the centres of mass, the link poses at zero
  configuration (d₂, d₃ and β from the rotors' poses in B, l from the load's) and the joint
  damping (μ of α_r, α_l, γ₁, γ₂);
* the inertia tensors are the file's ``<inertia>`` elements, read from the XML: Drake's
  parser replaces an inertia that fails the triangle inequality (Table 1's body and rotors)
  by a "plausible" one and warns. Those warnings are silenced while parsing; the parameters
  carry the file's values and :func:`~tiltrotor_drake.model.params.warn_implausible_inertias`
  says, in one line, which ones no rigid body can have.

Gravity, the drag-torque ratio k_τ/b and the friction of the floating coordinates are not
in an SDF model; they come from ``base`` (Table 1's by default).

:func:`~tiltrotor_drake.systems.multibody.AddTiltrotorSdfToPlant` makes the multibody twin from the file: Drake's parser adds
its links, frames, revolute joints (with their damping) and visual geometry, with every
link's ``<inertial>`` replaced by a zero mass; each massive link then gets a body welded to
it that carries the parameters' mass, centre of mass and inertia as given
(``SpatialInertia(..., skip_validity_check=True)``), so the mass matrix is that of the
Lagrangian (2.17) and an ``uncertainty`` scaling acts on the twin too. The base link gets an
``RpyFloatingJoint`` to the world before ``Finalize()`` (a parsed model alone would get a
quaternion floating base), so the state maps onto (2.53) as for the twin built in code.

The layout: links ``body``, ``rotor_r``, ``rotor_l``, ``load_gimbal``, ``load``; revolute
joints ``alpha_r``/``alpha_l`` (body → rotor, about the rotor's y axis through its centre of
mass), ``gamma_2`` (body → load_gimbal, about y of B through its origin) and ``gamma_1``
(load_gimbal → load, about x through the origin of B); the rotors at Rx(∓β), the load l
below the origin of B. Anything else is a ``ValueError`` naming what differs.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from tiltrotor_drake.model.params import TiltrotorParams

#: Links of the layout, in the order of m₁…m₄ (then the massless gimbal).
LINKS: tuple[str, ...] = ("body", "rotor_r", "rotor_l", "load", "load_gimbal")
#: Revolute joints of the layout → (parent, child, axis in the child link, coordinate index in q).
JOINTS: dict[str, tuple[str, str, tuple[float, float, float], int]] = {
    "alpha_r": ("body", "rotor_r", (0.0, 1.0, 0.0), 6),
    "alpha_l": ("body", "rotor_l", (0.0, 1.0, 0.0), 7),
    "gamma_1": ("load_gimbal", "load", (1.0, 0.0, 0.0), 8),
    "gamma_2": ("body", "load_gimbal", (0.0, 1.0, 0.0), 9),
}
#: Lengths [m] and angles [rad] below this count as zero when the layout is checked.
LAYOUT_TOLERANCE = 1e-9


@contextlib.contextmanager
def _quiet_drake():
    """Drake's parser warnings (invalid inertias) silenced: the caller reports them in one line."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def SdfPath(path: str | pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"vehicle SDF {str(path)!r}: no such file")
    return path


def _xml_links(path: pathlib.Path) -> dict[str, ET.Element]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ValueError(f"vehicle SDF {path}: not valid XML: {err}") from None
    models = root.findall("model")
    if len(models) != 1:
        raise ValueError(f"vehicle SDF {path}: must hold exactly one <model>, found {len(models)}")
    return {link.get("name"): link for link in models[0].findall("link")}


def _numbers(text: str | None, n: int, where: str) -> NDArray[np.float64]:
    try:
        values = np.array([float(v) for v in (text or "").split()])
    except ValueError:
        raise ValueError(f"{where}: expected {n} numbers, got {text!r}") from None
    if values.shape != (n,):
        raise ValueError(f"{where}: expected {n} numbers, got {text!r}")
    return values


def _file_inertia(path: pathlib.Path, link: ET.Element) -> NDArray[np.float64]:
    """The ``<inertia>`` of ``link`` about its centre of mass, in the link frame [kg·m²]."""
    where = f"vehicle SDF {path}: link {link.get('name')!r}"
    inertial = link.find("inertial")
    element = inertial.find("inertia") if inertial is not None else None
    if element is None:
        raise ValueError(f"{where}: has no <inertial><inertia>")
    defaults = {"ixx": 1.0, "iyy": 1.0, "izz": 1.0, "ixy": 0.0, "ixz": 0.0, "iyz": 0.0}  # SDFormat's
    v = {k: float(_numbers(element.findtext(k), 1, f"{where}: {k}")[0]) if element.find(k) is not None else d
         for k, d in defaults.items()}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    pose = inertial.find("pose")
    if pose is not None and pose.text and pose.text.strip():
        R = RollPitchYaw(*_numbers(pose.text, 6, f"{where}: inertial pose")[3:]).ToRotationMatrix().matrix()
        inertia = R @ inertia @ R.T
    return inertia


def _make_parser(plant: MultibodyPlant) -> Parser:
    """Drake's Parser on ``plant``. With ``DRAKE_ALLOW_NETWORK=none`` Drake refuses to construct one at all (its
    default package map registers the remote ``drake_models`` package), so it is then constructed with only the
    package map allowed and the variable restored at once: a vehicle SDF of this layout names no ``package://``
    URI, so nothing is fetched."""
    try:
        return Parser(plant)
    except RuntimeError as err:
        if "DRAKE_ALLOW_NETWORK" not in str(err):
            raise
    old = os.environ.get("DRAKE_ALLOW_NETWORK")
    os.environ["DRAKE_ALLOW_NETWORK"] = "package_map"
    try:
        return Parser(plant)
    finally:
        if old is None:
            os.environ.pop("DRAKE_ALLOW_NETWORK", None)
        else:
            os.environ["DRAKE_ALLOW_NETWORK"] = old


def ParseSdfStructure(plant: MultibodyPlant, path: pathlib.Path, text: str | None = None) -> ModelInstanceIndex:
    parser = _make_parser(plant)
    with _quiet_drake():
        instances = parser.AddModelsFromString(text, "sdf") if text is not None else parser.AddModels(str(path))
    if len(instances) != 1:
        raise ValueError(f"vehicle SDF {path}: must hold exactly one model, found {len(instances)}")
    instance = instances[0]
    for name in LINKS:
        if not plant.HasBodyNamed(name, instance):
            raise ValueError(f"vehicle SDF {path}: no link {name!r} (the layout has links {', '.join(LINKS)})")
    for name, (parent, child, _, _) in JOINTS.items():
        if not plant.HasJointNamed(name, instance):
            raise ValueError(f"vehicle SDF {path}: no joint {name!r} (the layout has joints {', '.join(JOINTS)})")
        joint = plant.GetJointByName(name, instance)
        if (joint.type_name(), joint.parent_body().name(), joint.child_body().name()) != ("revolute", parent, child):
            raise ValueError(f"vehicle SDF {path}: joint {name!r} must be revolute from {parent!r} to {child!r}")
    return instance


def _close(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=0.0, atol=LAYOUT_TOLERANCE))


def _check_joints(plant: MultibodyPlant, context, instance: ModelInstanceIndex, path: pathlib.Path) -> None:
    """Each joint's axis and origin as the layout has them (see the module docstring)."""
    body_frame = plant.GetBodyByName("body", instance).body_frame()
    for name, (_, child, axis, _) in JOINTS.items():
        joint = plant.GetJointByName(name, instance)
        X_CJ = joint.frame_on_child().GetFixedPoseInBodyFrame()
        if not _close(X_CJ.rotation().matrix() @ joint.revolute_axis(), axis):
            raise ValueError(f"vehicle SDF {path}: joint {name!r} must turn about {axis} of link {child!r}")
        origin = plant.CalcRelativeTransform(context, body_frame, joint.frame_on_child()).translation()
        expected = np.zeros(3) if name.startswith("gamma") else plant.CalcRelativeTransform(
            context, body_frame, plant.GetBodyByName(child, instance).body_frame()).translation()
        if not _close(origin, expected):
            where = "the origin of B" if name.startswith("gamma") else f"the origin of link {child!r}"
            raise ValueError(f"vehicle SDF {path}: joint {name!r} must pass through {where}, got {origin.tolist()}")


def _rotor_pose(plant: MultibodyPlant, context, instance, name: str, sign: float, path) -> tuple[NDArray, float]:
    """(d, β) of a rotor: its link origin in B and β from R = Rx(sign·β)."""
    body = plant.GetBodyByName(name, instance)
    X_BR = plant.CalcRelativeTransform(context, plant.GetBodyByName("body", instance).body_frame(), body.body_frame())
    rpy = RollPitchYaw(X_BR.rotation())
    if not (_close(rpy.pitch_angle(), 0.0) and _close(rpy.yaw_angle(), 0.0)):
        raise ValueError(f"vehicle SDF {path}: link {name!r} must be rotated about x of B only (by ∓β)")
    if not _close(body.default_com(), np.zeros(3)):
        raise ValueError(f"vehicle SDF {path}: link {name!r} must have its centre of mass at its origin "
                         "(the tilt axis passes through it)")
    return X_BR.translation(), sign * rpy.roll_angle()


def _cable_length(plant: MultibodyPlant, context, instance, path: pathlib.Path) -> float:
    load = plant.GetBodyByName("load", instance)
    X_BL = plant.CalcRelativeTransform(context, plant.GetBodyByName("body", instance).body_frame(), load.body_frame())
    p = X_BL.translation()
    if not (_close(p[:2], [0.0, 0.0]) and p[2] < 0.0 and _close(X_BL.rotation().matrix(), np.eye(3))
            and _close(load.default_com(), np.zeros(3))):
        raise ValueError(f"vehicle SDF {path}: link 'load' must sit below the origin of B, unrotated, with its "
                         f"centre of mass at its origin; got {p.tolist()}")
    return float(-p[2])


def ReadVehicleSdf(path: str | pathlib.Path, base: TiltrotorParams | None = None) -> TiltrotorParams:
    """The :class:`TiltrotorParams` of the SDF at ``path`` (the module docstring says what comes from where).

    ``base`` gives gravity, k_τ/b and the friction of x, y, z, φ, θ, ψ (Table 1 by default).
    The result's ``source_sdf`` is ``path``. Raises ``ValueError`` when the file is not of the layout.
    """
    base = base if base is not None else TiltrotorParams()
    path = SdfPath(path)
    xml_links = _xml_links(path)
    plant = MultibodyPlant(time_step=0.0)
    instance = ParseSdfStructure(plant, path)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    _check_joints(plant, context, instance, path)
    d2, beta_r = _rotor_pose(plant, context, instance, "rotor_r", -1.0, path)
    d3, beta_l = _rotor_pose(plant, context, instance, "rotor_l", +1.0, path)
    if not math.isclose(beta_r, beta_l, rel_tol=0.0, abs_tol=LAYOUT_TOLERANCE):
        raise ValueError(f"vehicle SDF {path}: rotors must be inclined by the same β (Rx(-β), Rx(+β)); "
                         f"got {beta_r} and {beta_l} rad")
    bodies = {name: plant.GetBodyByName(name, instance) for name in LINKS}
    friction = list(base.friction[:6]) + [
        plant.GetJointByName(name, instance).default_damping() for name in ("alpha_r", "alpha_l", "gamma_1", "gamma_2")]
    if bodies["load_gimbal"].default_mass() != 0.0:
        raise ValueError(f"vehicle SDF {path}: link 'load_gimbal' must be massless (the load is one body, m4)")
    inertias = {name: _file_inertia(path, xml_links[name]) for name in LINKS[:4]}
    try:
        return base.replace(
            m1=bodies["body"].default_mass(), m2=bodies["rotor_r"].default_mass(),
            m3=bodies["rotor_l"].default_mass(), m4=bodies["load"].default_mass(),
            d1=tuple(bodies["body"].default_com()), d2=tuple(d2), d3=tuple(d3),
            I1=inertias["body"], I2=inertias["rotor_r"], I3=inertias["rotor_l"], I4=inertias["load"],
            beta=beta_r, cable_length=_cable_length(plant, context, instance, path), friction=tuple(friction),
            source_sdf=str(path),
        )
    except ValueError as err:
        raise ValueError(f"vehicle SDF {path}: {err}") from None


def MasslessSdfText(path: pathlib.Path) -> str:
    """The SDF text with every link's ``<inertial>`` a zero mass (the twin's carrier bodies hold the inertia)."""
    tree = ET.parse(path)
    for link in tree.getroot().iter("link"):
        for inertial in link.findall("inertial"):
            link.remove(inertial)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass").text = "0"
        inertia = ET.SubElement(inertial, "inertia")
        for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
            ET.SubElement(inertia, k).text = "0"
    return ET.tostring(tree.getroot(), encoding="unicode")


def CheckSdfGeometry(params: TiltrotorParams, path: pathlib.Path) -> None:
    """The twin takes the file's geometry; ``params`` may differ from the file in masses, inertias, friction only."""
    parsed = ReadVehicleSdf(path, params)
    for name in ("d2", "d3", "beta", "cable_length"):
        if not _close(getattr(parsed, name), getattr(params, name)):
            raise ValueError(f"vehicle SDF {path}: the multibody twin takes the file's geometry, but {name} is "
                             f"{getattr(params, name)} instead of the file's {getattr(parsed, name)}")
