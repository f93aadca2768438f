"""TiltrotorPlant as a Drake system: ports, scalar conversion, linearization, failures."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Linearize

from tests.conftest import run_python
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.systems.plant import NonFiniteValueError, TiltrotorPlant, TiltrotorPlant_


def test_ports_and_state(params):
    dut = TiltrotorPlant(params)
    assert dut.get_input_port(0).get_name() == "control" and dut.get_input_port(0).size() == 4
    assert dut.get_input_port(1).get_name() == "disturbance" and dut.get_input_port(1).size() == 10
    assert dut.GetOutputPort("state").size() == 20
    assert dut.GetOutputPort("body_poses").size() == 28
    ctx = dut.CreateDefaultContext()
    assert ctx.num_continuous_states() == 20
    x = np.arange(20) * 0.01
    dut.SetState(ctx, x)
    np.testing.assert_array_equal(dut.GetOutputPort("state").Eval(ctx), x)


def test_derivative_matches_math_with_and_without_disturbance(params, rng):
    dut = TiltrotorPlant(params)
    ctx = dut.CreateDefaultContext()
    x = rng.uniform(-0.5, 0.5, 20)
    u = rng.uniform(0, 15, 4)
    dut.get_input_port(0).FixValue(ctx, u)
    ctx.SetContinuousState(x)
    np.testing.assert_allclose(dut.EvalTimeDerivatives(ctx).CopyToVector(), dynamics.state_derivative(x, u, params), rtol=1e-12, atol=1e-12)
    f = rng.normal(size=10)
    dut.get_input_port(1).FixValue(ctx, f)
    np.testing.assert_allclose(dut.EvalTimeDerivatives(ctx).CopyToVector(), dynamics.state_derivative(x, u, params, f), rtol=1e-12, atol=1e-12)


def test_body_poses_output(params, rng):
    dut = TiltrotorPlant(params)
    ctx = dut.CreateDefaultContext()
    q = rng.uniform(-0.4, 0.4, 10)
    ctx.SetContinuousState(np.concatenate([q, np.zeros(10)]))
    poses = dut.GetOutputPort("body_poses").Eval(ctx).reshape(4, 7)
    np.testing.assert_allclose(np.linalg.norm(poses[:, :4], axis=1), 1.0)
    # load hangs at distance l from the origin of B
    assert np.linalg.norm(poses[3, 4:] - q[:3]) == pytest.approx(params.cable_length)
    # body centre of mass at ξ + R d1
    R = np.array(dynamics.rotation_body_to_world(q[3], q[4], q[5], dynamics.FLOAT_TRIG), dtype=float)
    np.testing.assert_allclose(poses[0, 4:], q[:3] + R @ np.array(params.d1))


def test_linearize_autodiff_matches_finite_differences(params):
    eq = hover_equilibrium(params)
    dut = TiltrotorPlant(params)
    assert dut.ToAutoDiffXd() is not None
    assert TiltrotorPlant_[float] is type(dut) or isinstance(dut, TiltrotorPlant_[float])
    ctx = dut.CreateDefaultContext()
    x0 = eq.state((0.0, 0.0, 2.0))
    ctx.SetContinuousState(x0)
    dut.get_input_port(0).FixValue(ctx, eq.u)
    dut.get_input_port(1).FixValue(ctx, np.zeros(10))
    lin = Linearize(dut, ctx, input_port_index=dut.get_input_port(0).get_index(), output_port_index=dut.GetOutputPort("state").get_index())
    h = 1e-6
    A_fd = np.empty((20, 20))
    for k in range(20):
        e = np.zeros(20)
        e[k] = h
        A_fd[:, k] = (dynamics.state_derivative(x0 + e, eq.u, params) - dynamics.state_derivative(x0 - e, eq.u, params)) / (2 * h)
    B_fd = np.empty((20, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        B_fd[:, k] = (dynamics.state_derivative(x0, eq.u + e, params) - dynamics.state_derivative(x0, eq.u - e, params)) / (2 * h)
    np.testing.assert_allclose(lin.A(), A_fd, atol=1e-6 * max(1, np.abs(A_fd).max()))
    np.testing.assert_allclose(lin.B(), B_fd, atol=1e-6 * max(1, np.abs(B_fd).max()))
    g = params.gravity
    assert lin.A()[10, 4] == pytest.approx(g, rel=0.02)  # ∂ẍ/∂θ ≈ +g
    assert lin.A()[11, 3] == pytest.approx(-g, rel=0.02)  # ∂ÿ/∂φ ≈ −g


def test_hover_simulation_stays_put(params):
    eq = hover_equilibrium(params)
    builder = DiagramBuilder()
    plant = builder.AddSystem(TiltrotorPlant(params))
    u = builder.AddSystem(ConstantVectorSource(eq.u))
    builder.Connect(u.get_output_port(), plant.get_input_port(0))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.get_mutable_integrator().set_target_accuracy(1e-12)  # the hover is open-loop unstable
    x0 = eq.state((0.0, 0.0, 1.0))
    plant.SetState(plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), x0)
    sim.AdvanceTo(1.0)
    x1 = plant.GetOutputPort("state").Eval(plant.GetMyContextFromRoot(sim.get_context()))
    assert np.abs(x1 - x0).max() < 1e-8


def test_nonfinite_control_raises(params):
    dut = TiltrotorPlant(params)
    ctx = dut.CreateDefaultContext()
    dut.get_input_port(0).FixValue(ctx, [math.nan, 0, 0, 0])
    with pytest.raises(NonFiniteValueError, match=r"control input at t = 0 s \(entries \[0\]\)"):
        dut.EvalTimeDerivatives(ctx)


def test_nonfinite_state_raises(params):
    dut = TiltrotorPlant(params)
    ctx = dut.CreateDefaultContext()
    dut.get_input_port(0).FixValue(ctx, np.zeros(4))
    x = np.zeros(20)
    x[13] = math.inf
    ctx.SetContinuousState(x)
    with pytest.raises(NonFiniteValueError, match="state"):
        dut.EvalTimeDerivatives(ctx)


def test_nan_in_simulation_raises_instead_of_hanging():
    """With Drake's default error-controlled integrator, a NaN input stops the run within a step."""
    code = """
import math
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from tiltrotor_drake.systems.plant import TiltrotorPlant, NonFiniteValueError
builder = DiagramBuilder()
plant = builder.AddSystem(TiltrotorPlant())
src = builder.AddSystem(ConstantVectorSource([10.0, math.nan, 0.0, 0.0]))
builder.Connect(src.get_output_port(), plant.get_input_port(0))
sim = Simulator(builder.Build())
try:
    sim.AdvanceTo(1.0)
except Exception as err:
    print("RAISED", type(err).__name__, err)
"""
    out = run_python(code, timeout=120)
    assert "RAISED" in out.stdout and "non-finite control input" in out.stdout, out.stdout + out.stderr


def test_bad_params_type_raises():
    with pytest.raises(ValueError, match="params"):
        TiltrotorPlant("default")


def test_mass_matrix_that_is_not_positive_definite_raises_naming_it(params):
    """The kernel's Cholesky factor reports a non-PD M (code 3): the plant raises, it does not return the
    half-written derivative. Negative masses make M indefinite with every input finite."""
    plant = TiltrotorPlant(params)
    context = plant.CreateDefaultContext()
    plant.SetState(context, hover_equilibrium(params).state((0.0, 0.0, 1.0)))
    plant.get_control_input_port().FixValue(context, np.ones(4))
    plant._p = plant._p.copy()
    plant._p[0:4] = -np.abs(plant._p[0:4])
    with pytest.raises(NonFiniteValueError, match="mass matrix is not positive definite"):
        plant.EvalTimeDerivatives(context)
