"""The MultibodyPlant twin against the Euler–Lagrange model of Chapter 2 (dynamics.state_derivative)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import RpyFloatingJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.vehicle import TILTROTOR_SDF_PATH, MakeTiltrotorSdf, MakeVehicleSpec
from tiltrotor_drake.systems.multibody import (
    DissertationToMultibodyForces,
    DissertationToMultibodyState,
    EulerRateMatrixInWorld,
    EulerRateMatrixInWorldDot,
    MultibodyToDissertationState,
    TiltrotorMultibodyPlant,
)
from tiltrotor_drake.systems.plant import NonFiniteValueError, TiltrotorPlant

#: Non-default parameters that exercise every term: drag torque and friction on all coordinates.
RICH_PARAMS = TiltrotorParams(
    drag_ratio=0.013,
    friction=(0.1, 0.2, 0.3, 0.01, 0.02, 0.03, 0.30485, 0.25, 0.005, 0.007),
)
#: Inertia tensors with products of inertia (Table 1's are diagonal), and asymmetric rotors.
FULL_INERTIA_PARAMS = TiltrotorParams(
    I1=((0.0174, 0.0012, -0.0008), (0.0012, 0.0057, 0.0005), (-0.0008, 0.0005, 0.0273)),
    I2=((0.00011, 0.00002, 0.00001), (0.00002, 0.021978, -0.00003), (0.00001, -0.00003, 0.00084)),
    I3=((0.00013, -0.00001, 0.0), (-0.00001, 0.02, 0.00002), (0.0, 0.00002, 0.0009)),
    I4=((0.00004, 0.000001, 0.0), (0.000001, 0.00003, 0.0), (0.0, 0.0, 0.00005)),
    d2=(0.01, -0.25, 0.007), d3=(-0.005, 0.24, 0.01), m3=0.2,
)


def random_case(rng: np.random.Generator):
    """A state (angles ±0.5 rad, rates ±3 rad/s), an input and a disturbance."""
    x = np.concatenate([
        rng.uniform(-3, 3, 3), rng.uniform(-0.5, 0.5, 7), rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 7),
    ])
    u = np.concatenate([rng.uniform(0, 17, 2), rng.uniform(-2, 2, 2)])
    d = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-0.2, 0.2, 7)])
    return x, u, d


@pytest.fixture(scope="module")
def dut() -> TiltrotorMultibodyPlant:
    return TiltrotorMultibodyPlant()


# ----------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize(
    "params, count",
    [(TiltrotorParams(), 200), (RICH_PARAMS, 100), (FULL_INERTIA_PARAMS, 100), (TiltrotorParams().scaled(1.3), 50)],
    ids=["table1", "drag+friction", "full-inertias", "scaled+30%"],
)
def test_accelerations_equal_euler_lagrange(params: TiltrotorParams, count: int) -> None:
    dut = TiltrotorMultibodyPlant(params)
    context = dut.CreateDefaultContext()
    rng = np.random.default_rng(20260213)
    worst = 0.0
    for _ in range(count):
        x, u, d = random_case(rng)
        dut.SetDissertationState(context, x)
        dut.get_control_input_port().FixValue(context, u)
        dut.get_disturbance_input_port().FixValue(context, d)
        xdot = dut.CalcDissertationStateDerivative(context)
        expected = dynamics.state_derivative(x, u, params, d)
        np.testing.assert_allclose(xdot[:10], x[10:], rtol=1e-14, atol=1e-14)
        worst = max(worst, np.max(np.abs(xdot[10:] - expected[10:])) / np.max(np.abs(expected[10:])))
    assert worst < 5e-14, worst  # measured ≤ 4.3e-15 relative over the four parameter sets: ~10× round-off


def test_disturbance_defaults_to_zero(dut: TiltrotorMultibodyPlant) -> None:
    rng = np.random.default_rng(3)
    x, u, _ = random_case(rng)
    context = dut.CreateDefaultContext()
    dut.SetDissertationState(context, x)
    dut.get_control_input_port().FixValue(context, u)
    expected = dynamics.state_derivative(x, u, dut.params)
    np.testing.assert_allclose(dut.CalcDissertationStateDerivative(context), expected, rtol=1e-9, atol=1e-9)


def test_hover_equilibrium_has_zero_accelerations(dut: TiltrotorMultibodyPlant) -> None:
    eq = hover_equilibrium(dut.params)
    context = dut.CreateDefaultContext()
    dut.SetDissertationState(context, eq.state((1.0, -2.0, 3.0)))
    dut.get_control_input_port().FixValue(context, eq.u)
    xdot = dut.CalcDissertationStateDerivative(context)
    assert np.max(np.abs(xdot)) < 1e-8, xdot
    # ... and a small thrust change does move it: the test is not vacuous.
    dut.get_control_input_port().FixValue(context, eq.u + np.array([0.1, 0.0, 0.0, 0.0]))
    assert np.max(np.abs(dut.CalcDissertationStateDerivative(context))) > 1e-3


def _simulate(system, x0: np.ndarray, u: np.ndarray, d: np.ndarray, duration: float, accuracy: float) -> np.ndarray:
    builder = DiagramBuilder()
    plant = builder.AddSystem(system)
    control = builder.AddSystem(ConstantVectorSource(u))
    disturbance = builder.AddSystem(ConstantVectorSource(d))
    builder.Connect(control.get_output_port(), plant.GetInputPort("control"))
    builder.Connect(disturbance.get_output_port(), plant.GetInputPort("disturbance"))
    builder.ExportOutput(plant.GetOutputPort("state"), "state")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if isinstance(plant, TiltrotorMultibodyPlant):
        plant.SetDissertationState(plant_context, x0)
    else:
        plant.SetState(plant_context, x0)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(accuracy)
    simulator.AdvanceTo(duration)
    return diagram.GetOutputPort("state").Eval(context)


@pytest.mark.slow
def test_open_loop_simulations_agree() -> None:
    """3 s from the same state with the same inputs (the vehicle tumbles: open loop is unstable)."""
    params = RICH_PARAMS
    eq = hover_equilibrium(params)
    rng = np.random.default_rng(7)
    x0 = eq.state((0.5, -0.5, 2.0))
    x0[3:10] += rng.uniform(-0.1, 0.1, 7)
    x0[10:] = rng.uniform(-0.3, 0.3, 10)
    u = eq.u + np.array([0.05, -0.05, 0.002, -0.002])
    d = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.01, 0.01, 7)])
    # Error-controlled RK3 at 1e-10: each plant's own integration error is far below 1e-6.
    x_el = _simulate(TiltrotorPlant(params), x0, u, d, 3.0, accuracy=1e-10)
    x_mb = _simulate(TiltrotorMultibodyPlant(params), x0, u, d, 3.0, accuracy=1e-10)
    assert np.linalg.norm(x_el[:10] - x0[:10]) > 1.0  # the vehicle really moved
    np.testing.assert_allclose(x_mb, x_el, rtol=0, atol=1e-6)


# ----------------------------------------------------------------------------- ports and coordinates
def test_ports_match_tiltrotor_plant(dut: TiltrotorMultibodyPlant) -> None:
    el = TiltrotorPlant()
    for name in ("control", "disturbance"):
        assert dut.GetInputPort(name).size() == el.GetInputPort(name).size()
    for name in ("state", "body_poses"):
        assert dut.GetOutputPort(name).size() == el.GetOutputPort(name).size()
    assert dut.get_control_input_port().size() == 4
    assert dut.get_disturbance_input_port().size() == 10
    assert dut.get_state_output_port().size() == 20


def test_state_and_body_poses_outputs_equal_euler_lagrange(dut: TiltrotorMultibodyPlant) -> None:
    el = TiltrotorPlant()
    rng = np.random.default_rng(11)
    context, el_context = dut.CreateDefaultContext(), el.CreateDefaultContext()
    for _ in range(20):
        x, _, _ = random_case(rng)
        dut.SetDissertationState(context, x)
        el.SetState(el_context, x)
        np.testing.assert_allclose(dut.get_state_output_port().Eval(context), x, rtol=0, atol=1e-13)
        np.testing.assert_allclose(dut.GetDissertationState(context), x, rtol=0, atol=1e-13)
        poses = dut.get_body_poses_output_port().Eval(context).reshape(4, 7)
        expected = el.GetOutputPort("body_poses").Eval(el_context).reshape(4, 7)
        for got, want in zip(poses, expected):
            sign = np.sign(got[:4] @ want[:4])  # q and −q are the same rotation
            np.testing.assert_allclose(sign * got[:4], want[:4], atol=1e-12)
            np.testing.assert_allclose(got[4:], want[4:], atol=1e-12)


def test_euler_rate_matrices_match_dynamics() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        eta, eta_dot = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3)
        R = np.array(dynamics.rotation_body_to_world(*eta, dynamics.FLOAT_TRIG), dtype=float)
        W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.FLOAT_TRIG), dtype=float)
        np.testing.assert_allclose(EulerRateMatrixInWorld(eta), R @ W, atol=1e-14)
        h = 1e-6
        numeric = (EulerRateMatrixInWorld(eta + h * eta_dot) - EulerRateMatrixInWorld(eta - h * eta_dot)) / (2 * h)
        np.testing.assert_allclose(EulerRateMatrixInWorldDot(eta, eta_dot), numeric, atol=1e-8)


def test_generalized_forces_preserve_power(dut: TiltrotorMultibodyPlant) -> None:
    rng = np.random.default_rng(9)
    coords = dut.coordinates
    for _ in range(10):
        x, _, d = random_case(rng)
        x_mb = DissertationToMultibodyState(x, coords)
        tau = DissertationToMultibodyForces(x_mb, d, coords)
        v = x_mb[coords.num_positions :]
        assert tau @ v == pytest.approx(d @ x[10:], rel=1e-12)
        np.testing.assert_allclose(MultibodyToDissertationState(x_mb, coords), x, atol=1e-14)


def test_table1_inertias_kept_exactly(dut: TiltrotorMultibodyPlant) -> None:
    params = dut.params
    # Drake's validity check rejects them (the trap this plant works around) ...
    with pytest.raises(RuntimeError):
        SpatialInertia(params.m2, np.zeros(3), UnitInertia(*(np.diag(params.I2) / params.m2)))
    # ... and the plant holds them anyway, about each centre of mass.
    plant = dut.get_multibody_plant()
    for name, mass, com, inertia in (
        ("body", params.m1, params.d1, params.I1), ("rotor_r", params.m2, (0, 0, 0), params.I2),
        ("rotor_l", params.m3, (0, 0, 0), params.I3), ("load", params.m4, (0, 0, 0), params.I4),
    ):
        M = plant.GetBodyByName(name).default_spatial_inertia()
        assert M.get_mass() == pytest.approx(mass, rel=1e-15)
        np.testing.assert_allclose(M.get_com(), com, atol=1e-15)
        central = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(central, inertia, rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------------------- failures
@pytest.mark.parametrize("where, index", [("control", 0), ("control", 2), ("disturbance", 4)])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nonfinite_inputs_raise(dut: TiltrotorMultibodyPlant, where: str, index: int, bad: float) -> None:
    eq = hover_equilibrium(dut.params)
    context = dut.CreateDefaultContext()
    dut.SetDissertationState(context, eq.state())
    u, d = eq.u.copy(), np.zeros(10)
    (u if where == "control" else d)[index] = bad
    dut.get_control_input_port().FixValue(context, u)
    dut.get_disturbance_input_port().FixValue(context, d)
    with pytest.raises(RuntimeError, match="(?i)nan|non-finite"):
        dut.CalcDissertationStateDerivative(context)


@pytest.mark.parametrize("where", ["control", "disturbance"])
def test_nonfinite_input_stops_a_simulation(where: str) -> None:
    dut = TiltrotorMultibodyPlant()
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    eq = hover_equilibrium()
    dut.SetDissertationState(context, eq.state())
    u, d = eq.u.copy(), np.zeros(10)
    (u if where == "control" else d)[0] = np.inf
    dut.get_control_input_port().FixValue(context, u)
    dut.get_disturbance_input_port().FixValue(context, d)
    # Drake's own NaN check (inf thrust gives NaN spatial forces) or ours; never a hang.
    with pytest.raises(RuntimeError, match="(?i)nan|non-finite"):
        simulator.AdvanceTo(0.1)
    assert context.get_time() < 0.1


def test_nonfinite_disturbance_is_named() -> None:
    dut = TiltrotorMultibodyPlant()
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    eq = hover_equilibrium()
    dut.SetDissertationState(context, eq.state())
    dut.get_control_input_port().FixValue(context, eq.u)
    dut.get_disturbance_input_port().FixValue(context, [0, 0, 0, 0, -np.inf, 0, 0, 0, 0, 0])
    with pytest.raises(NonFiniteValueError, match=r"disturbance input .*entries \[4\]"):
        simulator.AdvanceTo(0.1)


def test_bad_arguments_raise(dut: TiltrotorMultibodyPlant) -> None:
    with pytest.raises(ValueError, match="params"):
        TiltrotorMultibodyPlant("table 1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="20"):
        dut.SetDissertationState(dut.CreateDefaultContext(), np.zeros(19))


# ----------------------------------------------------------------------------- SDF
def test_committed_sdf_is_generated_from_default_params() -> None:
    assert TILTROTOR_SDF_PATH.read_text(encoding="utf-8") == MakeTiltrotorSdf(TiltrotorParams()), (
        "tiltrotor.sdf is stale: run `python -m tiltrotor_drake.model`"
    )


def test_sdf_carries_table1_values() -> None:
    params = TiltrotorParams()
    root = ET.parse(TILTROTOR_SDF_PATH).getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    for name, mass, com, inertia in (
        ("body", params.m1, params.d1, params.I1), ("rotor_r", params.m2, (0, 0, 0), params.I2),
        ("rotor_l", params.m3, (0, 0, 0), params.I3), ("load", params.m4, (0, 0, 0), params.I4),
    ):
        inertial = links[name].find("inertial")
        assert float(inertial.find("mass").text) == mass
        assert [float(v) for v in inertial.find("pose").text.split()[:3]] == list(com)
        tensor = inertial.find("inertia")
        for tag, (i, j) in {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1), "ixz": (0, 2), "iyz": (1, 2)}.items():
            assert float(tensor.find(tag).text) == inertia[i][j]
    damping = {j.get("name"): float(j.find("axis/dynamics/damping").text) for j in root.iter("joint")}
    assert damping == {"alpha_r": params.friction[6], "alpha_l": params.friction[7],
                       "gamma_1": params.friction[8], "gamma_2": params.friction[9]}


def test_sdf_parsed_by_drake_has_the_twins_kinematics(dut: TiltrotorMultibodyPlant, caplog: pytest.LogCaptureFixture) -> None:
    """Drake parses the SDF to the twin's structure; only the (unphysical) inertias it must replace."""
    builder = DiagramBuilder()
    parsed, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    try:
        parser = Parser(parsed)
    except RuntimeError as err:  # DRAKE_ALLOW_NETWORK without package_map: no Parser at all
        pytest.skip(f"Drake's Parser cannot be constructed here: {err}")
    parser.AddModels(str(TILTROTOR_SDF_PATH))  # warns about Table 1 inertias
    parsed.AddJoint(RpyFloatingJoint("floating", parsed.world_frame(), parsed.GetBodyByName("body").body_frame()))
    parsed.Finalize()
    assert "rotor_r has invalid inertia" in caplog.text  # why the parsed twin carries its inertias itself
    twin = dut.get_multibody_plant()
    assert parsed.num_positions() == twin.num_positions() == 10
    # Same joints, damping and masses; the coordinates are mapped by name.
    for joint in MakeVehicleSpec().joints:
        a, b = parsed.GetJointByName(joint.name), twin.GetJointByName(joint.name)
        assert a.default_damping() == pytest.approx(b.default_damping())
    for link in MakeVehicleSpec().links:
        a, b = parsed.GetBodyByName(link.name), twin.GetBodyByName(link.name)
        assert a.default_mass() == pytest.approx(b.default_mass(), rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(a.default_com(), b.default_com(), atol=1e-14)
    rng = np.random.default_rng(2)
    parsed_context, twin_context = parsed.CreateDefaultContext(), twin.CreateDefaultContext()
    for _ in range(10):
        values = {"floating": rng.uniform(-0.5, 0.5, 6)}
        values.update({j.name: rng.uniform(-0.5, 0.5) for j in MakeVehicleSpec().joints})
        for plant, context in ((parsed, parsed_context), (twin, twin_context)):
            q = np.zeros(plant.num_positions())
            floating = plant.GetJointByName("floating")
            q[floating.position_start() : floating.position_start() + 6] = values["floating"]
            for joint in MakeVehicleSpec().joints:
                q[plant.GetJointByName(joint.name).position_start()] = values[joint.name]
            plant.SetPositions(context, q)
        for link in MakeVehicleSpec().links:
            X_a = parsed.EvalBodyPoseInWorld(parsed_context, parsed.GetBodyByName(link.name))
            X_b = twin.EvalBodyPoseInWorld(twin_context, twin.GetBodyByName(link.name))
            assert X_a.IsNearlyEqualTo(X_b, 1e-12), link.name
    # Every visual of the spec was parsed.
    inspector = scene_graph.model_inspector()
    n_visuals = sum(len(link.visuals) for link in MakeVehicleSpec().links)
    assert len(inspector.GetAllGeometryIds()) == n_visuals


# ----------------------------------------------------------------------------- the twin parsed from an SDF
#: A vehicle of the same layout with other masses, inertias (with products), offsets, β and l.
OTHER_VEHICLE = FULL_INERTIA_PARAMS.replace(
    m1=2.3, m2=0.34, m4=0.176, d1=(0.002, 0.001, -0.09), d2=(0.003, -0.3, 0.01), d3=(0.003, 0.3, 0.01),
    beta=0.12, cable_length=0.65, friction=(0.0,) * 6 + (0.3, 0.28, 0.004, 0.006))


def _sdf_of(params: TiltrotorParams, tmp_path) -> str:
    path = tmp_path / "vehicle.sdf"
    path.write_text(MakeTiltrotorSdf(params), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    "params, scale",
    [(TiltrotorParams(), 1.0), (OTHER_VEHICLE, 1.0), (RICH_PARAMS, 1.3), (OTHER_VEHICLE, 0.7)],
    ids=["table1", "other-vehicle", "drag+friction,+30%", "other-vehicle,-30%"],
)
def test_parsed_sdf_twin_equals_euler_lagrange(params: TiltrotorParams, scale: float, tmp_path) -> None:
    """The twin parsed from an SDF (Drake's Parser, RPY floating base) has the Euler–Lagrange derivatives on
    random states, also with the uncertainty's scaling applied to the file's masses and inertias."""
    from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf

    path = TILTROTOR_SDF_PATH if params == TiltrotorParams() else _sdf_of(params, tmp_path)
    read = ReadVehicleSdf(path, params).scaled(scale)
    assert read.source_sdf == str(path)
    dut = TiltrotorMultibodyPlant(read)
    plant = dut.get_multibody_plant()
    assert plant.HasBodyNamed("body_inertia") and plant.num_positions() == 10 and plant.num_actuators() == 2
    assert isinstance(plant.GetJointByName("floating"), RpyFloatingJoint)  # not the parser's quaternion base
    context = dut.CreateDefaultContext()
    rng = np.random.default_rng(20261222)
    worst = 0.0
    for _ in range(50):
        x, u, d = random_case(rng)
        dut.SetDissertationState(context, x)
        dut.get_control_input_port().FixValue(context, u)
        dut.get_disturbance_input_port().FixValue(context, d)
        xdot = dut.CalcDissertationStateDerivative(context)
        expected = dynamics.state_derivative(x, u, params.scaled(scale), d)
        worst = max(worst, np.max(np.abs(xdot[10:] - expected[10:])) / np.max(np.abs(expected[10:])))
    assert worst < 1e-12, worst  # measured ≤ 4.9e-15 (the file's numbers are written with repr)


def test_parsed_sdf_twin_poses_and_visuals_equal_the_code_twin(tmp_path) -> None:
    """Body poses (centres of mass) of the parsed twin are those of the twin built in code."""
    from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf

    read = ReadVehicleSdf(_sdf_of(OTHER_VEHICLE, tmp_path))
    parsed, code = TiltrotorMultibodyPlant(read), TiltrotorMultibodyPlant(OTHER_VEHICLE)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x, _, _ = random_case(rng)
        poses = []
        for dut in (parsed, code):
            context = dut.CreateDefaultContext()
            dut.SetDissertationState(context, x)
            poses.append(dut.get_body_poses_output_port().Eval(context))
        np.testing.assert_allclose(poses[0], poses[1], rtol=0, atol=1e-9)


def test_parsed_sdf_twin_refuses_another_geometry(tmp_path) -> None:
    """The parsed twin takes the file's geometry: a longer cable (uncertainty) is a clear error."""
    from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf

    read = ReadVehicleSdf(TILTROTOR_SDF_PATH)
    with pytest.raises(ValueError, match="cable_length"):
        TiltrotorMultibodyPlant(read.replace(cable_length=0.6))


def test_the_sdf_twin_parses_with_the_network_disabled():
    """DRAKE_ALLOW_NETWORK=none (Meshcat off, no downloads) must not stop a user's vehicle SDF from loading: Drake's
    Parser refuses to be constructed then, unless its package map may register its remote package."""
    from tests.conftest import run_python

    code = ("from tiltrotor_drake.model.params import TiltrotorParams\n"
            "from tiltrotor_drake.model.vehicle import TILTROTOR_SDF_PATH\n"
            "from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf\n"
            "import os\nread = ReadVehicleSdf(TILTROTOR_SDF_PATH, TiltrotorParams())\n"
            "print('ok', read.m1 > 0, os.environ['DRAKE_ALLOW_NETWORK'])\n")
    done = run_python(code, env={"DRAKE_ALLOW_NETWORK": "none"})
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ok True none" in done.stdout
