"""LQR baseline: Riccati gain against theory, the sampled Drake controller, the Chapter 5 closed loop."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Saturation

from tiltrotor_drake.control.linearization import SAMPLE_TIME, Weights, default_weights
from tiltrotor_drake.control.lqr import (
    GainSchedule,
    LqrController,
    LqrGain,
    LqrSettings,
    appendix_a2_gain,
    discrete_lqr,
)
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle
from tiltrotor_drake.systems.controllers import LqrControllerSystem
from tiltrotor_drake.systems.disturbances import TABLE_4, StepDisturbanceSource
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import REFERENCE_SIZE, ReferenceSource


@pytest.fixture(scope="module")
def lqr() -> LqrController:
    return LqrController()


def test_gain_is_the_limit_of_the_riccati_recursion(lqr):
    # Independent computation: iterate the finite-horizon Riccati recursion to convergence.
    A, B = lqr.model.model(np.zeros(3))
    w = default_weights()
    Q, R = w.state_weight(), w.input_weight()
    P = Q.copy()
    for _ in range(200000):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_next = Q + A.T @ P @ (A - B @ K)
        if np.abs(P_next - P).max() < 1e-10 * np.abs(P).max():
            P = P_next
            break
        P = P_next
    np.testing.assert_allclose(lqr.P_hover, P, rtol=0, atol=1e-6 * np.abs(P).max())
    np.testing.assert_allclose(lqr.K_hover, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), atol=1e-6 * np.abs(lqr.K_hover).max())


def test_hover_gain_stabilizes_every_vertex_of_the_acceleration_box(lqr):
    A_list, B = lqr.model.vertices()
    radii = [np.max(np.abs(np.linalg.eigvals(A - B @ lqr.K_hover))) for A in A_list]
    assert max(radii) < 1.0


def test_scheduled_gain(lqr):
    sched = LqrController(settings=LqrSettings(schedule=GainSchedule.REFERENCE_ACCELERATION))
    np.testing.assert_allclose(sched.gain(np.zeros(3)), lqr.K_hover, atol=1e-9)
    a = np.array([0.4, -0.3, 0.2])
    K = sched.gain(a)
    assert np.abs(K - lqr.K_hover).max() > 1e-6
    A, B = sched.model.model(a)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K))) < 1.0
    x = np.linspace(-0.01, 0.01, 24)
    np.testing.assert_allclose(sched.compute(x, a), -K @ x)


def test_discrete_lqr_failures():
    with pytest.raises(ValueError, match="Q must have shape"):
        discrete_lqr(np.eye(2), np.ones((2, 1)), np.eye(3), np.eye(1))
    with pytest.raises(RuntimeError):
        discrete_lqr(np.diag([1.2, 0.5]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1))


def test_bad_input_raises_value_error(lqr):
    with pytest.raises(ValueError, match="x_error_aug must have 24 entries"):
        lqr.compute(np.zeros(20))
    with pytest.raises(ValueError, match="sample_time must be positive"):
        LqrSettings(sample_time=-0.01)
    with pytest.raises(ValueError, match="schedule must be a GainSchedule"):
        LqrSettings(schedule="hover")
    with pytest.raises(ValueError, match="weights must be a Weights"):
        LqrController(weights=np.eye(24))
    w = default_weights()
    with pytest.raises(ValueError, match="sigma_lambda must be positive definite"):
        Weights(np.diag(w.sigma_rho), -np.diag(w.sigma_lambda))
    with pytest.raises(ValueError, match="controller must be an LqrController"):
        LqrControllerSystem(controller="lqr")


# ----------------------------------------------------------------------------- the Drake controller
def test_controller_ports_sampling_and_integral_state():
    dut = LqrControllerSystem()
    dut.set_name("lqr")
    assert dut.GetInputPort("state").size() == 20
    assert dut.GetInputPort("reference").size() == REFERENCE_SIZE
    assert dut.GetOutputPort("control").size() == 4
    eq = hover_equilibrium(TiltrotorParams())
    x_r = eq.state((0.0, 0.0, 1.0))
    error = np.zeros(20)
    error[[0, 1, 2, 5]] = [0.1, -0.2, 0.05, 0.02]
    builder = DiagramBuilder()
    builder.AddSystem(dut)
    state = builder.AddSystem(ConstantVectorSource(x_r + error))
    ref = builder.AddSystem(ConstantVectorSource(np.concatenate([x_r, eq.u, np.zeros(3)])))
    builder.Connect(state.get_output_port(), dut.GetInputPort("state"))
    builder.Connect(ref.get_output_port(), dut.GetInputPort("reference"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    dctx = dut.GetMyContextFromRoot(ctx)
    sim.AdvanceTo(0.5 * SAMPLE_TIME)  # the update at t = 0 has run
    u0 = dut.GetOutputPort("control").Eval(dctx).copy()
    K = dut.controller.K_hover
    np.testing.assert_allclose(u0, eq.u - K @ np.r_[error, np.zeros(4)], atol=1e-12)
    sim.AdvanceTo(0.99 * SAMPLE_TIME)
    np.testing.assert_array_equal(dut.GetOutputPort("control").Eval(dctx), u0)  # held
    sim.AdvanceTo(1.5 * SAMPLE_TIME)
    xi = dut.GetOutputPort("integral").Eval(dctx)
    np.testing.assert_allclose(xi, 2 * SAMPLE_TIME * error[[0, 1, 2, 5]], atol=1e-15)  # two samples done
    u1 = dut.GetOutputPort("control").Eval(dctx)
    np.testing.assert_allclose(u1, eq.u - K @ np.r_[error, SAMPLE_TIME * error[[0, 1, 2, 5]]], atol=1e-12)


def _closed_loop(disturbed: bool, duration: float = 100.0, controller: LqrController | None = None):
    builder = DiagramBuilder()
    plant = builder.AddSystem(TiltrotorPlant())
    plant.set_name("plant")
    reference = builder.AddSystem(ReferenceSource(Circle()))
    reference.set_name("reference")
    controller = builder.AddSystem(LqrControllerSystem(controller))
    controller.set_name("lqr")
    saturation = builder.AddSystem(Saturation([0.0, 0.0, -2.0, -2.0], [17.0, 17.0, 2.0, 2.0]))
    builder.Connect(controller.GetOutputPort("control"), saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), plant.GetInputPort("control"))
    builder.Connect(plant.GetOutputPort("state"), controller.GetInputPort("state"))
    builder.Connect(reference.GetOutputPort("reference"), controller.GetInputPort("reference"))
    if disturbed:
        disturbance = builder.AddSystem(StepDisturbanceSource(TABLE_4))
        builder.Connect(disturbance.GetOutputPort("disturbance"), plant.GetInputPort("disturbance"))
    x_log = LogVectorOutput(plant.GetOutputPort("state"), builder, publish_period=SAMPLE_TIME)
    r_log = LogVectorOutput(reference.GetOutputPort("reference_state"), builder, publish_period=SAMPLE_TIME)
    u_log = LogVectorOutput(saturation.get_output_port(), builder, publish_period=SAMPLE_TIME)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    x0 = np.zeros(20)
    x0[[0, 2]] = [3.0, 1.0]  # q(0) = [3, 0, 1, 0, …], q̇(0) = 0
    plant.SetState(plant.GetMyMutableContextFromRoot(ctx), x0)
    sim.AdvanceTo(duration)
    X, R, U = (log.FindLog(ctx).data() for log in (x_log, r_log, u_log))
    return X, R, U


@pytest.mark.slow
# Disturbed: the Chapter 5 LQR run itself (circle, Table 4, q(0) = [3, 0, 1, …], 100 s), so its MSE must be no
# worse than the dissertation's Table 6 LQR column (x, y, z); measured 6.0e-4, 7.8e-5, 4.0e-5 m². Undisturbed:
# ~2–4× the measured 1.2e-7, 1.3e-5, 2.7e-9 m² (the old 1e-3 bound was 77× above the largest), so a loop that
# tracks twice as badly fails.
@pytest.mark.parametrize("disturbed, bound", [(True, (0.001327, 0.000267, 0.000043)), (False, (3e-7, 3e-5, 1e-8))])
def test_lqr_tracks_the_circle_of_chapter_5(disturbed, bound):
    X, R, _ = _closed_loop(disturbed)
    assert np.all(np.isfinite(X))
    err = X[:10] - R[:10]
    mse = (err**2).mean(axis=1)
    assert np.all(mse[:3] < np.array(bound)), (mse[:3], bound)
    assert np.abs(err[3:]).max() < 0.5236, np.abs(err[3:]).max()  # all angles stay within ±30° of the reference
    assert np.all(np.abs(X[10:]).max(axis=1) < 3.0)  # Section 4.3.4 rate limits
    # the integral action removes the steady error of the constant disturbances by the end
    assert np.abs(err[:3, -1]).max() < 0.01


@pytest.mark.slow
def test_scheduled_lqr_tracks_the_circle():
    scheduled = LqrController(settings=LqrSettings(schedule=GainSchedule.REFERENCE_ACCELERATION, schedule_resolution=0.02))
    X, R, _ = _closed_loop(False, duration=30.0, controller=scheduled)
    mse = ((X[:3] - R[:3]) ** 2).mean(axis=1)
    assert np.all(mse < np.array([1e-6, 1e-4, 3e-8])), mse  # ~2–3× the measured 3.4e-7, 4.3e-5, 9.2e-9 m²
    assert len(scheduled._memo) > 1  # the gain was really re-computed along the circle


# ----------------------------------------------------------------------------- Appendix A.2's gain
#: The dissertation's text (converted from its PDF), where a copy is at hand: set TILTROTOR_DISSERTATION_TEXT
#: to its path to check the shipped gain against the printed (A.3); the repository does not carry it.
_SEED_TEXT = pathlib.Path(os.environ.get("TILTROTOR_DISSERTATION_TEXT") or "/nonexistent/dissertation.txt")


def _printed_a2_from_text(text: str) -> np.ndarray:
    """(A.3) as printed in the seed text: the 24 rows of the array after "K e^{T}"."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if "K e^{T}" in line and "begin{array}" in line)
    rows = [line.replace(r"\tag{A.3}", "").replace("\\\\", "").split("&") for line in lines[start + 1 : start + 25]]
    return np.array([[float(v) for v in row] for row in rows])


@pytest.mark.skipif(not _SEED_TEXT.exists(), reason="the dissertation's text is not available here")
def test_appendix_a2_data_is_the_printed_matrix():
    printed = _printed_a2_from_text(_SEED_TEXT.read_text())
    assert printed.shape == (24, 4)
    np.testing.assert_array_equal(appendix_a2_gain(), printed.T / 1000.0)


def test_appendix_a2_gain_stabilizes_the_model_with_the_plus_sign_only():
    # The dissertation applies ũ = +K_e·x̃: A_z + B_z·K_A2 must be Schur on the hover model, A_z − B_z·K_A2 not.
    K = appendix_a2_gain()
    assert K.shape == (4, 24)
    A, B = LqrController().model.model(np.zeros(3))
    plus = np.max(np.abs(np.linalg.eigvals(A + B @ K)))
    minus = np.max(np.abs(np.linalg.eigvals(A - B @ K)))
    assert plus < 0.995 and minus > 1.5, (plus, minus)


def test_lqr_controller_with_the_appendix_a2_gain():
    a2 = LqrController(settings=LqrSettings(gain=LqrGain.APPENDIX_A2))
    x = np.linspace(-0.02, 0.03, 24)
    np.testing.assert_allclose(a2.compute(x), appendix_a2_gain() @ x)  # ũ = +K_A2·x̃
    # P_hover is its cost-to-go for the weights: x̃ᵀPx̃ equals the summed stage costs along the closed loop.
    A, B = a2.model.model(np.zeros(3))
    w = default_weights()
    Q, R = w.state_weight(), w.input_weight()
    z, cost = x.copy(), 0.0
    for _ in range(20000):
        u = a2.compute(z)
        cost += z @ Q @ z + u @ R @ u
        z = A @ z + B @ u
    assert cost == pytest.approx(x @ a2.P_hover @ x, rel=1e-6)
    with pytest.raises(ValueError, match="schedule"):
        LqrSettings(gain=LqrGain.APPENDIX_A2, schedule=GainSchedule.REFERENCE_ACCELERATION)
    with pytest.raises(ValueError, match="sample_time"):
        LqrSettings(gain=LqrGain.APPENDIX_A2, sample_time=0.01)
    with pytest.raises(ValueError, match="gain"):
        LqrSettings(gain="appendix_a2")
