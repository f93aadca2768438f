"""A MultibodyPlant twin of the tilt-rotor: the same physics as Chapter 2, computed by Drake.

:class:`TiltrotorMultibodyPlant` is a Diagram with the ports of
:class:`~tiltrotor_drake.systems.plant.TiltrotorPlant` (``control``, ``disturbance``,
``state``, ``body_poses``) around a continuous ``MultibodyPlant`` built from
:func:`tiltrotor_drake.model.vehicle.MakeVehicleSpec` — the description that also writes
``model/tiltrotor.sdf`` — or parsed from a user's SDF of the same layout
(:func:`AddTiltrotorSdfToPlant`, :mod:`tiltrotor_drake.systems.vehicle_sdf`):

* the main body on an ``RpyFloatingJoint`` (q = [φ, θ, ψ, x, y, z]; its angles are
  fixed-axis roll-pitch-yaw, R = Rz(ψ)·Ry(θ)·Rx(φ) as (2.11); its velocities are the
  angular velocity ω and translational velocity of B, both in the world frame);
* revolute joints ``alpha_r``/``alpha_l`` about each rotor's y axis after the fixed
  Rx(∓β), and ``gamma_2`` (about y of B) then ``gamma_1`` (about x) for the load,
  with joint damping μ;
* thrust and drag torque as a Drake ``Propeller`` on each rotor body (thrust along the
  rotor's z axis at its centre of mass; moment ±(k_τ/b)·f about the same axis — on the
  rotor, which the tilt joint passes to the body unchanged since the moment is normal
  to the joint axis), servo torques as joint actuators;
* a small converter that maps the disturbance F_ext (generalized forces in the
  dissertation's coordinates) and the body friction μ_ξ, μ_η (zero in Table 1) to
  MultibodyPlant generalized forces, and checks that no NaN or infinity reaches the plant.

Table 1's inertias are not physically valid rigid-body inertias (triangle inequality),
so the bodies are added with ``SpatialInertia(..., skip_validity_check=True)``: the
mass matrix is then exactly that of the Lagrangian (2.17).

Coordinates. With N(η) = R_B^I·W_η the world-frame Euler-rate matrix (ω = N·η̇):
η̇ = N⁻¹·ω, η̈ = N⁻¹·(ω̇ − Ṅ·η̇), and a generalized force F_η on η is the world torque
τ = N⁻ᵀ·F_η (equal power F_η·η̇ = τ·ω). The other coordinates coincide.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydrake.geometry import Box, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ModelInstanceIndex,
    RevoluteJoint,
    RigidBody,
    RpyFloatingJoint,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, InputPort, LeafSystem, OutputPort
from pydrake.systems.primitives import Demultiplexer

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.vehicle import LinkSpec, MakeVehicleSpec, Pose, ShapeKind, VehicleSpec, VisualSpec
from tiltrotor_drake.systems.plant import BODY_NAMES, NonFiniteValueError
from tiltrotor_drake.systems.vehicle_sdf import JOINTS as SDF_JOINTS
from tiltrotor_drake.systems.vehicle_sdf import LINKS as SDF_LINKS
from tiltrotor_drake.systems.vehicle_sdf import CheckSdfGeometry, MasslessSdfText, ParseSdfStructure, SdfPath

#: Links of the vehicle whose centre-of-mass poses form the ``body_poses`` output, in order
#: (the same bodies, and names, as ``TiltrotorPlant.body_poses``).
POSE_LINKS: tuple[str, ...] = BODY_NAMES


# ----------------------------------------------------------------------------- model building
def PoseToRigidTransform(pose: Pose) -> RigidTransform:
    """The RigidTransform of a spec :class:`~tiltrotor_drake.model.vehicle.Pose`."""
    return RigidTransform(RollPitchYaw(*pose.rpy), np.asarray(pose.xyz, dtype=float))


def MakeShape(visual: VisualSpec) -> Shape:
    """The Drake shape of a spec visual."""
    if visual.shape is ShapeKind.BOX:
        return Box(*visual.size)
    if visual.shape is ShapeKind.CYLINDER:
        return Cylinder(*visual.size)
    return Sphere(*visual.size)


def MakeSpatialInertia(link: LinkSpec) -> SpatialInertia:
    """M_BBo_B of ``link`` about its frame origin, exactly as given (no validity check).

    The rotational inertia about the origin is I_cm + m·(|c|²·1 − c·cᵀ) (parallel axes).
    """
    inertia = np.asarray(link.inertia, dtype=float)
    if link.mass == 0.0:
        if np.any(inertia != 0.0):
            raise ValueError(f"link {link.name!r} has zero mass but a non-zero inertia")
        return SpatialInertia.Zero()
    com = np.asarray(link.com, dtype=float)
    I_o = inertia + link.mass * (com @ com * np.eye(3) - np.outer(com, com))
    G = I_o / link.mass
    unit = UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2])
    return SpatialInertia(link.mass, com, unit, skip_validity_check=True)


@dataclass(frozen=True)
class TiltrotorMultibodyModel:
    """Handles to the vehicle inside a MultibodyPlant (from :func:`AddTiltrotorToPlant`)."""

    instance: ModelInstanceIndex
    bodies: dict[str, RigidBody]
    floating_joint: RpyFloatingJoint
    joints: dict[str, RevoluteJoint]
    propeller_info: tuple[PropellerInfo, ...]
    spec: VehicleSpec


def AddTiltrotorToPlant(plant: MultibodyPlant, spec: VehicleSpec) -> TiltrotorMultibodyModel:
    """Add the links, joints and servo actuators of ``spec`` to ``plant`` (not finalized).

    The base link gets an ``RpyFloatingJoint`` to the world; each spec joint becomes a
    ``RevoluteJoint`` with its damping, and the actuated ones get a ``JointActuator``.

    Visual geometry is registered when ``plant`` is registered with a SceneGraph.
    The propellers are returned as ``PropellerInfo`` for a ``Propeller`` system.
    """
    instance = plant.AddModelInstance(spec.model_name)
    bodies: dict[str, RigidBody] = {}
    link_poses = {link.name: PoseToRigidTransform(link.pose) for link in spec.links}
    with_geometry = plant.geometry_source_is_registered()
    for link in spec.links:
        body = plant.AddRigidBody(link.name, instance, MakeSpatialInertia(link))
        bodies[link.name] = body
        if with_geometry:
            for visual in link.visuals:
                plant.RegisterVisualGeometry(
                    body, PoseToRigidTransform(visual.pose), MakeShape(visual), visual.name,
                    np.asarray(visual.rgba, dtype=float),
                )
    floating = plant.AddJoint(
        RpyFloatingJoint("floating", plant.world_frame(), bodies[spec.base_link].body_frame())
    )
    joints: dict[str, RevoluteJoint] = {}
    for joint in spec.joints:
        X_CJ = PoseToRigidTransform(joint.pose)
        # Joint frame on the parent from the zero configuration: X_PJ = X_MP⁻¹·X_MC·X_CJ.
        X_PJ = link_poses[joint.parent].inverse() @ link_poses[joint.child] @ X_CJ
        parent_frame = plant.AddFrame(
            FixedOffsetFrame(f"{joint.name}_parent", bodies[joint.parent].body_frame(), X_PJ)
        )
        child_frame = plant.AddFrame(
            FixedOffsetFrame(f"{joint.name}_child", bodies[joint.child].body_frame(), X_CJ)
        )
        joints[joint.name] = plant.AddJoint(
            RevoluteJoint(joint.name, parent_frame, child_frame, np.asarray(joint.axis, dtype=float), joint.damping)
        )
    for joint in spec.joints:
        if joint.actuated:
            plant.AddJointActuator(joint.name, joints[joint.name])
    propeller_info = tuple(
        PropellerInfo(bodies[p.link].index(), RigidTransform(), 1.0, p.moment_ratio) for p in spec.propellers
    )
    return TiltrotorMultibodyModel(instance, bodies, floating, joints, propeller_info, spec)


def AddTiltrotorSdfToPlant(plant: MultibodyPlant, path: str | pathlib.Path,
                           params: TiltrotorParams) -> TiltrotorMultibodyModel:
    """Parse the SDF at ``path`` into ``plant`` (not finalized) as the twin of ``params``.

    Drake's parser adds the links, joints and visuals of the file with zero masses; a body welded to
    each massive link carries the mass and inertia of ``params`` (:mod:`~tiltrotor_drake.systems.vehicle_sdf`
    says why); the base link gets an ``RpyFloatingJoint``. The servo actuators (α_r, α_l) and the propellers (thrust along z of each rotor link at its
    origin, moment ±(k_τ/b)·f) are added as for the twin built in code.
    """
    path = SdfPath(path)
    CheckSdfGeometry(params, path)
    spec = MakeVehicleSpec(params)
    instance = ParseSdfStructure(plant, path, MasslessSdfText(path))
    bodies = {name: plant.GetBodyByName(name, instance) for name in SDF_LINKS}
    for link in spec.links:
        if link.mass > 0.0:
            carrier = plant.AddRigidBody(f"{link.name}_inertia", instance, MakeSpatialInertia(link))
            plant.WeldFrames(bodies[link.name].body_frame(), carrier.body_frame(), RigidTransform())
    floating = plant.AddJoint(RpyFloatingJoint("floating", plant.world_frame(), bodies["body"].body_frame()))
    joints = {name: plant.GetJointByName(name, instance) for name in SDF_JOINTS}
    for index in plant.GetJointActuatorIndices():  # the parser's, on every joint with an effort limit
        if plant.get_joint_actuator(index).model_instance() == instance:
            plant.RemoveJointActuator(plant.get_joint_actuator(index))
    for name in ("alpha_r", "alpha_l"):
        plant.AddJointActuator(f"{name}_servo", joints[name])
    propeller_info = tuple(
        PropellerInfo(bodies[p.link].index(), RigidTransform(), 1.0, p.moment_ratio) for p in spec.propellers)
    return TiltrotorMultibodyModel(instance, bodies, floating, joints, propeller_info, spec)


# ----------------------------------------------------------------------------- coordinates
@dataclass(frozen=True)
class MultibodyCoordinates:
    """Where the dissertation's coordinates sit in the MultibodyPlant state (positions, then velocities).

    ``rpy``/``xyz`` index the floating joint's positions, ``angular``/``linear`` its
    velocities (ω and v of B in the world), ``joint_q``/``joint_v`` the positions and
    velocities of α_r, α_l, γ₁, γ₂ (dissertation order).
    """

    num_positions: int
    num_velocities: int
    rpy: NDArray[np.int_]
    xyz: NDArray[np.int_]
    angular: NDArray[np.int_]
    linear: NDArray[np.int_]
    joint_q: NDArray[np.int_]
    joint_v: NDArray[np.int_]

    @staticmethod
    def FromModel(plant: MultibodyPlant, model: TiltrotorMultibodyModel) -> MultibodyCoordinates:
        """The index maps of a finalized ``plant`` holding ``model``."""
        fj = model.floating_joint
        q0, v0 = fj.position_start(), fj.velocity_start()
        by_coordinate = sorted(model.spec.joints, key=lambda j: j.coordinate)
        if [j.coordinate for j in by_coordinate] != [6, 7, 8, 9]:
            raise ValueError("the vehicle's revolute joints must be coordinates 6..9 (alpha_r, alpha_l, gamma_1, gamma_2)")
        return MultibodyCoordinates(
            num_positions=plant.num_positions(),
            num_velocities=plant.num_velocities(),
            rpy=np.arange(q0, q0 + 3),
            xyz=np.arange(q0 + 3, q0 + 6),
            angular=np.arange(v0, v0 + 3),
            linear=np.arange(v0 + 3, v0 + 6),
            joint_q=np.array([model.joints[j.name].position_start() for j in by_coordinate]),
            joint_v=np.array([model.joints[j.name].velocity_start() for j in by_coordinate]),
        )


def EulerRateMatrixInWorld(eta: NDArray[np.float64]) -> NDArray[np.float64]:
    """N(η) = R_B^I·W_η: the world-frame angular velocity of B is ω = N·η̇ (η = (φ, θ, ψ))."""
    _, theta, psi = eta
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi)
    return np.array([[cp * ct, -sp, 0.0], [sp * ct, cp, 0.0], [-st, 0.0, 1.0]])


def EulerRateMatrixInWorldDot(eta: NDArray[np.float64], eta_dot: NDArray[np.float64]) -> NDArray[np.float64]:
    """dN/dt along η̇."""
    _, theta, psi = eta
    _, theta_dot, psi_dot = eta_dot
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi)
    return np.array(
        [
            [-sp * psi_dot * ct - cp * st * theta_dot, -cp * psi_dot, 0.0],
            [cp * psi_dot * ct - sp * st * theta_dot, -sp * psi_dot, 0.0],
            [-ct * theta_dot, 0.0, 0.0],
        ]
    )


def ApplyInverseEulerRateMatrix(eta: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """N(η)⁻¹·w in closed form (for w = ω this is η̇); singular at cos θ = 0."""
    _, theta, psi = eta
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi)
    wx, wy, wz = w
    phi_rate = (cp * wx + sp * wy) / ct
    return np.array([phi_rate, -sp * wx + cp * wy, wz + st * phi_rate])


def ApplyInverseTransposeEulerRateMatrix(eta: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
    """N(η)⁻ᵀ·f in closed form: the world torque whose generalized forces on (φ, θ, ψ) are f."""
    _, theta, psi = eta
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi)
    f_phi, f_theta, f_psi = f
    a = (f_phi + st * f_psi) / ct
    return np.array([cp * a - sp * f_theta, sp * a + cp * f_theta, f_psi])


def DissertationToMultibodyState(x: NDArray[np.float64], coords: MultibodyCoordinates) -> NDArray[np.float64]:
    """MultibodyPlant state [q; v] from x_s = (q, q̇) of (2.53)."""
    x = np.asarray(x, dtype=float)
    if x.shape != (dynamics.NX,):
        raise ValueError(f"state must have {dynamics.NX} entries, got shape {x.shape}")
    q, qd = x[: dynamics.NQ], x[dynamics.NQ :]
    nq = coords.num_positions
    out = np.zeros(nq + coords.num_velocities)
    out[coords.xyz] = q[0:3]
    out[coords.rpy] = q[3:6]
    out[coords.joint_q] = q[6:10]
    out[nq + coords.linear] = qd[0:3]
    out[nq + coords.angular] = EulerRateMatrixInWorld(q[3:6]) @ qd[3:6]
    out[nq + coords.joint_v] = qd[6:10]
    return out


def MultibodyToDissertationState(x_mb: NDArray[np.float64], coords: MultibodyCoordinates) -> NDArray[np.float64]:
    """x_s = (q, q̇) of (2.53) from the MultibodyPlant state [q; v]."""
    x_mb = np.asarray(x_mb, dtype=float)
    nq = coords.num_positions
    v = x_mb[nq:]
    eta = x_mb[coords.rpy]
    out = np.empty(dynamics.NX)
    out[0:3] = x_mb[coords.xyz]
    out[3:6] = eta
    out[6:10] = x_mb[coords.joint_q]
    out[10:13] = v[coords.linear]
    out[13:16] = ApplyInverseEulerRateMatrix(eta, v[coords.angular])
    out[16:20] = v[coords.joint_v]
    return out


def MultibodyToDissertationAccelerations(
    x: NDArray[np.float64], v_dot: NDArray[np.float64], coords: MultibodyCoordinates
) -> NDArray[np.float64]:
    """q̈ (10) from the state x_s (2.53) and the MultibodyPlant accelerations v̇."""
    eta, eta_dot = x[3:6], x[13:16]
    out = np.empty(dynamics.NQ)
    out[0:3] = v_dot[coords.linear]
    out[3:6] = ApplyInverseEulerRateMatrix(
        eta, v_dot[coords.angular] - EulerRateMatrixInWorldDot(eta, eta_dot) @ eta_dot
    )
    out[6:10] = v_dot[coords.joint_v]
    return out


def DissertationToMultibodyForces(
    x_mb: NDArray[np.float64], forces: NDArray[np.float64], coords: MultibodyCoordinates
) -> NDArray[np.float64]:
    """MultibodyPlant generalized forces (nv) equivalent to generalized forces (10) on q of (2.1).

    On ξ and the joint angles they coincide; on η the world torque is τ = N⁻ᵀ·F_η.
    """
    out = np.zeros(coords.num_velocities)
    out[coords.linear] = forces[0:3]
    out[coords.angular] = ApplyInverseTransposeEulerRateMatrix(x_mb[coords.rpy], forces[3:6])
    out[coords.joint_v] = forces[6:10]
    return out


# ----------------------------------------------------------------------------- small systems
def _describe_nonfinite(name: str, value: NDArray[np.float64], time_s: float) -> str:
    bad = [i for i, v in enumerate(value) if not math.isfinite(v)]
    return (
        f"TiltrotorMultibodyPlant: non-finite {name} at t = {time_s:.6g} s (entries {bad}): "
        f"{np.array2string(value, precision=4)}"
    )


class DissertationForceToMultibody(LeafSystem):
    """Maps generalized forces in the dissertation's coordinates to MultibodyPlant generalized forces.

    Also applies the viscous friction μ of the floating coordinates (x, y, z, φ, θ, ψ),
    −μᵢ·q̇ᵢ in the dissertation's coordinates (the joint damping of α and γ is in the
    plant), and refuses non-finite values: Drake's error-controlled integrators spin
    forever on NaN.

    Inputs
    ------
    control : 4
        u = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m]; read only to name a non-finite input
        in the error (the plant's own ports reject NaN; an infinite thrust makes the
        state non-finite, which is caught here at the next evaluation).
    disturbance : 10
        F_ext [N on x, y, z; N·m on the angles]; zero when not connected.
    multibody_state : nq + nv
        The MultibodyPlant state.

    Outputs
    -------
    generalized_force : nv
        For the plant's ``applied_generalized_force`` input [N, N·m].

    State
    -----
    None.

    Parameters
    ----------
    coords : MultibodyCoordinates
        Index maps of the plant.
    friction : 10 float
        μ (2.59); entries 0–5 are applied here [N·s/m, N·m·s/rad].
    """

    def __init__(self, coords: MultibodyCoordinates, friction: tuple[float, ...]) -> None:
        super().__init__()
        self._coords = coords
        self._body_friction = np.asarray(friction[0:6], dtype=float)
        self._has_body_friction = bool(np.any(self._body_friction != 0.0))
        self._zero_forces = np.zeros(dynamics.NQ)
        self._control = self.DeclareVectorInputPort(name="control", size=dynamics.NU)
        self._disturbance = self.DeclareVectorInputPort(name="disturbance", size=dynamics.NQ)
        self._state = self.DeclareVectorInputPort(
            name="multibody_state", size=coords.num_positions + coords.num_velocities
        )
        self.DeclareVectorOutputPort(
            name="generalized_force", size=coords.num_velocities, calc=self.CalcGeneralizedForce,
        )

    def CalcGeneralizedForce(self, context: Context, output: BasicVector) -> None:
        # Called at every derivative evaluation: keep the common path (no disturbance) short.
        x_mb = self._state.Eval(context)
        if not math.isfinite(x_mb.sum()):
            self._RaiseNonFinite(context, x_mb)
        has_disturbance = self._disturbance.HasValue(context)
        if not (has_disturbance or self._has_body_friction):
            output.SetZero()
            return
        forces = self._disturbance.Eval(context) if has_disturbance else self._zero_forces.copy()
        if not math.isfinite(forces.sum()):
            self._RaiseNonFinite(context, x_mb)
        if self._has_body_friction:
            coords = self._coords
            v = x_mb[coords.num_positions :]
            eta_dot = ApplyInverseEulerRateMatrix(x_mb[coords.rpy], v[coords.angular])
            forces[0:3] -= self._body_friction[0:3] * v[coords.linear]
            forces[3:6] -= self._body_friction[3:6] * eta_dot
        output.SetFromVector(DissertationToMultibodyForces(x_mb, forces, self._coords))

    def CheckInputs(self, context: Context) -> None:
        """Raise :class:`NonFiniteValueError` if an input or the state is not finite."""
        self._RaiseNonFinite(context, self._state.Eval(context), only_if_bad=True)

    def _RaiseNonFinite(self, context: Context, x_mb: NDArray[np.float64], only_if_bad: bool = False) -> None:
        # An infinite control input is not caught by MultibodyPlant (it checks NaN only):
        # the state it produces is, one integration stage later; name the inputs then.
        values = [("control input", self._control.Eval(context))]
        if self._disturbance.HasValue(context):
            values.append(("disturbance input", self._disturbance.Eval(context)))
        values.append(("state", x_mb))
        for name, value in values:
            if not np.all(np.isfinite(value)):
                raise NonFiniteValueError(_describe_nonfinite(name, value, context.get_time()))
        if not only_if_bad:
            raise NonFiniteValueError(_describe_nonfinite("state", x_mb, context.get_time()))


class MultibodyToDissertationStateSystem(LeafSystem):
    """The MultibodyPlant state in the dissertation's coordinates.

    Inputs
    ------
    multibody_state : nq + nv
        The MultibodyPlant state.

    Outputs
    -------
    state : 20
        x_s = (q, q̇), order of (2.53) [m, rad, m/s, rad/s].

    State
    -----
    None.

    Parameters
    ----------
    coords : MultibodyCoordinates
        Index maps of the plant.
    """

    def __init__(self, coords: MultibodyCoordinates) -> None:
        super().__init__()
        self._coords = coords
        self._input = self.DeclareVectorInputPort(
            name="multibody_state", size=coords.num_positions + coords.num_velocities
        )
        self.DeclareVectorOutputPort(name="state", size=dynamics.NX, calc=self.CalcState)

    def CalcState(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(MultibodyToDissertationState(self._input.Eval(context), self._coords))


class BodyPosesToComPoses(LeafSystem):
    """Centre-of-mass poses of the four bodies from MultibodyPlant body poses.

    Inputs
    ------
    body_poses_in : abstract
        ``MultibodyPlant.get_body_poses_output_port()`` (list of RigidTransform X_WB).

    Outputs
    -------
    body_poses : 28
        For body, rotor_r, rotor_l, load: (qw, qx, qy, qz, px, py, pz) of each centre of
        mass in the world [-, m], as ``TiltrotorPlant.body_poses``.

    State
    -----
    None.

    Parameters
    ----------
    plant : MultibodyPlant
        The finalized plant (only read here).
    model : TiltrotorMultibodyModel
        The vehicle in it.
    """

    def __init__(self, plant: MultibodyPlant, model: TiltrotorMultibodyModel) -> None:
        super().__init__()
        self._indices = [int(model.bodies[name].index()) for name in POSE_LINKS]
        self._com = [np.asarray(model.spec.link(name).com, dtype=float) for name in POSE_LINKS]
        self._input = self.DeclareAbstractInputPort(
            "body_poses_in", plant.get_body_poses_output_port().Allocate()
        )
        self.DeclareVectorOutputPort(name="body_poses", size=7 * len(POSE_LINKS), calc=self.CalcComPoses)

    def CalcComPoses(self, context: Context, output: BasicVector) -> None:
        poses = self._input.Eval(context)
        out = np.empty(7 * len(POSE_LINKS))
        for i, (index, com) in enumerate(zip(self._indices, self._com)):
            X_WB = poses[index]
            out[7 * i : 7 * i + 4] = X_WB.rotation().ToQuaternion().wxyz()
            out[7 * i + 4 : 7 * i + 7] = X_WB.multiply(com)
        output.SetFromVector(out)


# ----------------------------------------------------------------------------- the twin
class TiltrotorMultibodyPlant(Diagram):
    """The tilt-rotor with suspended load as a Drake MultibodyPlant (a twin of ``TiltrotorPlant``).

    Inputs
    ------
    control : 4
        u = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m].
    disturbance : 10
        F_ext, generalized forces in the coordinates of (2.1) [N on x, y, z; N·m on the
        angles]; zero when not connected.

    Outputs
    -------
    state : 20
        x_s = (q, q̇) in the order and coordinates of (2.53).
    body_poses : 28
        Centre-of-mass poses of body, rotor_r, rotor_l, load in the world,
        (qw, qx, qy, qz, px, py, pz) each, as ``TiltrotorPlant.body_poses``.

    State
    -----
    Continuous, 20: the MultibodyPlant's [q; v] (``RpyFloatingJoint`` angles and
    position, then the joint angles; ω and v of B in the world, then joint rates). Use
    :meth:`SetDissertationState` / :meth:`GetDissertationState` to work in x_s.

    Parameters
    ----------
    params : TiltrotorParams
        Physical parameters (Table 1); defaults to ``TiltrotorParams()``.
    sdf : path or None
        An SDF file of the vehicle's layout: the plant is then that file parsed by Drake
        (:func:`AddTiltrotorSdfToPlant`), with the masses
        and inertias of ``params``. Defaults to ``params.source_sdf``; None builds the plant in
        code from :func:`~tiltrotor_drake.model.vehicle.MakeVehicleSpec`.

    Notes
    -----
    A non-finite input or state raises :class:`~tiltrotor_drake.systems.plant.NonFiniteValueError`
    (or Drake's own NaN error of the plant's input ports). This Diagram is float only.
    """

    def __init__(self, params: TiltrotorParams | None = None, sdf: str | None = None) -> None:
        super().__init__()
        self.params = params if params is not None else TiltrotorParams()
        if not isinstance(self.params, TiltrotorParams):
            raise ValueError(f"params must be a TiltrotorParams, got {type(self.params).__name__}")
        self.sdf = sdf if sdf is not None else self.params.source_sdf
        builder = DiagramBuilder()
        plant = builder.AddNamedSystem("multibody_plant", MultibodyPlant(time_step=0.0))
        if self.sdf is not None:
            self.model = AddTiltrotorSdfToPlant(plant, self.sdf, self.params)
        else:
            self.model = AddTiltrotorToPlant(plant, MakeVehicleSpec(self.params))
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -self.params.gravity])
        plant.Finalize()
        self._plant = plant
        self.coordinates = MultibodyCoordinates.FromModel(plant, self.model)

        split = builder.AddNamedSystem("control_split", Demultiplexer([2, 2]))
        propellers = builder.AddNamedSystem("propellers", Propeller(list(self.model.propeller_info)))
        forces = builder.AddNamedSystem(
            "generalized_forces", DissertationForceToMultibody(self.coordinates, self.params.friction)
        )
        self._forces = forces
        to_state = builder.AddNamedSystem("state_converter", MultibodyToDissertationStateSystem(self.coordinates))
        to_poses = builder.AddNamedSystem("pose_converter", BodyPosesToComPoses(plant, self.model))

        builder.Connect(split.get_output_port(0), propellers.get_command_input_port())
        builder.Connect(split.get_output_port(1), plant.get_actuation_input_port())
        builder.Connect(plant.get_body_poses_output_port(), propellers.get_body_poses_input_port())
        builder.Connect(propellers.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
        builder.Connect(plant.get_state_output_port(), forces.GetInputPort("multibody_state"))
        builder.Connect(forces.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
        builder.Connect(plant.get_state_output_port(), to_state.GetInputPort("multibody_state"))
        builder.Connect(plant.get_body_poses_output_port(), to_poses.GetInputPort("body_poses_in"))

        control = builder.ExportInput(split.get_input_port(), "control")
        builder.ConnectInput(control, forces.GetInputPort("control"))
        builder.ExportInput(forces.GetInputPort("disturbance"), "disturbance")
        builder.ExportOutput(to_state.GetOutputPort("state"), "state")
        builder.ExportOutput(to_poses.GetOutputPort("body_poses"), "body_poses")
        builder.BuildInto(self)
        self.set_name("tiltrotor_multibody_plant")

    # -------------------------------------------------------------------- ports and parts
    def get_control_input_port(self) -> InputPort:
        """The ``control`` input (4)."""
        return self.GetInputPort("control")

    def get_disturbance_input_port(self) -> InputPort:
        """The ``disturbance`` input (10)."""
        return self.GetInputPort("disturbance")

    def get_state_output_port(self) -> OutputPort:
        """The ``state`` output (20)."""
        return self.GetOutputPort("state")

    def get_body_poses_output_port(self) -> OutputPort:
        """The ``body_poses`` output (28)."""
        return self.GetOutputPort("body_poses")

    def get_multibody_plant(self) -> MultibodyPlant:
        """The MultibodyPlant inside."""
        return self._plant

    # -------------------------------------------------------------------- dissertation coordinates
    def SetDissertationState(self, context: Context, x: NDArray[np.float64]) -> None:
        """Set the state from x_s (20, order of (2.53)) in this Diagram's ``context``."""
        plant_context = self.GetMutableSubsystemContext(self._plant, context)
        self._plant.SetPositionsAndVelocities(plant_context, DissertationToMultibodyState(x, self.coordinates))

    def GetDissertationState(self, context: Context) -> NDArray[np.float64]:
        """x_s (20, order of (2.53)) from this Diagram's ``context``."""
        plant_context = self.GetSubsystemContext(self._plant, context)
        return MultibodyToDissertationState(self._plant.GetPositionsAndVelocities(plant_context), self.coordinates)

    def CalcDissertationStateDerivative(self, context: Context) -> NDArray[np.float64]:
        """ẋ_s (20): q̇ then q̈ in the order of (2.53), at this Diagram's ``context``."""
        self._forces.CheckInputs(self.GetSubsystemContext(self._forces, context))
        plant_context = self.GetSubsystemContext(self._plant, context)
        x = self.GetDissertationState(context)
        nq = self.coordinates.num_positions
        v_dot = self._plant.EvalTimeDerivatives(plant_context).CopyToVector()[nq:]
        return np.concatenate([x[dynamics.NQ :], MultibodyToDissertationAccelerations(x, v_dot, self.coordinates)])


# ----------------------------------------------------------------------------- benchmark
