"""The MPC's horizon reference: ``extrapolate_reference`` against closed forms and the trajectory evaluated
at the sample times, and the controller's sampled horizon against the trajectory."""

import numpy as np
import pytest

from tiltrotor_drake.model.equilibrium import hover_equilibrium, reference_state
from tiltrotor_drake.model.trajectories import Circle, Helix
from tiltrotor_drake.systems.mpc_controller import extrapolate_reference

TS, N = 0.012, 6


def test_constant_acceleration_is_extrapolated_exactly():
    rng = np.random.default_rng(1)
    x_r = rng.normal(size=20)
    a = np.array([0.3, -0.7, 1.1])
    out = extrapolate_reference(x_r, a, TS, N)
    assert out.shape == (N, 20)
    for i in range(1, N + 1):  # row i−1 is x_r(k+i), τ = i·t_s
        tau = i * TS
        expected = x_r.copy()
        expected[0:3] = x_r[0:3] + x_r[10:13] * tau + 0.5 * a * tau**2
        expected[10:13] = x_r[10:13] + a * tau
        expected[5] = x_r[5] + x_r[15] * tau
        np.testing.assert_allclose(out[i - 1], expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("trajectory", [Circle(radius=3.0, period=10.0), Helix(radius=1.5, period=8.0, face_velocity=True)],
                         ids=["circle", "helix-facing-velocity"])
def test_extrapolation_follows_the_trajectory_at_the_sample_times(trajectory):
    eq = hover_equilibrium()
    t = 1.7
    now = trajectory.evaluate(t)
    out = extrapolate_reference(reference_state(now, eq), np.asarray(now.acceleration), TS, N)
    # the extrapolation is the 2nd-order Taylor expansion: its error is bounded by |jerk|·τ³/6 (positions)
    # and |jerk|·τ²/2 (velocities); a one-sample shift would be off by |v|·t_s ≈ 1e-2 m
    h = 1e-3
    jerk = np.abs((np.asarray(trajectory.evaluate(t + h).acceleration) - np.asarray(trajectory.evaluate(t - h).acceleration)) / (2 * h))
    for i in range(1, N + 1):
        tau = i * TS
        truth = reference_state(trajectory.evaluate(t + tau), eq)
        np.testing.assert_allclose(out[i - 1, 0:3], truth[0:3], atol=1.5 * jerk.max() * tau**3 / 6 + 1e-15)
        np.testing.assert_allclose(out[i - 1, 10:13], truth[10:13], atol=1.5 * jerk.max() * tau**2 / 2 + 1e-15)
    assert np.abs(out[-1, 0:3] - reference_state(trajectory.evaluate(t + (N - 1) * TS), eq)[0:3]).max() > 1e-3


def test_controller_samples_the_trajectory_at_k_plus_i():
    """With a trajectory the MPC takes x_r(k+i), i = 1…N, and a_r(k+j), j = 0…N−1, from it."""
    from tiltrotor_drake.control import mpc
    from tiltrotor_drake.control.design import NominalDesign
    from tiltrotor_drake.systems.mpc_controller import MpcController

    design = NominalDesign.build(sample_time=TS)
    eq = design.equilibrium
    controller = mpc.make_mpc(design.mpc_design(mpc.ControllerKind.NI_SSMPC, mpc.TerminalWeight.STAGE),
                              mpc.NonIncrementalMpcSettings(prediction_horizon=N, control_horizon=2, sample_time=TS))
    trajectory = Circle(radius=3.0, period=10.0)
    system = MpcController(controller, trajectory=trajectory, equilibrium=eq)
    t = 0.84
    x_ref, acc = system._horizon_reference(t, reference_state(trajectory.evaluate(t), eq), np.zeros(3))
    for i in range(1, N + 1):
        np.testing.assert_allclose(x_ref[i - 1], reference_state(trajectory.evaluate(t + i * TS), eq), rtol=0, atol=1e-15)
        np.testing.assert_allclose(acc[i - 1], trajectory.evaluate(t + (i - 1) * TS).acceleration, rtol=0, atol=1e-15)
