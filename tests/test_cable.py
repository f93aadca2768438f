"""The rod's force along the cable (model.cable): hover, free fall, the load's acceleration against finite
differences of its position, the tension against the multibody twin's joint reaction force, and a run's
column from the compiled derivative."""

import numpy as np
import pytest

from tiltrotor_drake.model import cable, dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams

PARAMS = TiltrotorParams()


def random_states(rng: np.random.Generator, n: int, eq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n states around hover (angles ±0.6 rad, rates ~1/s), inputs around hover and random disturbances."""
    x = np.array([eq.state((0.0, 0.0, 1.0)) for _ in range(n)])
    x[:, :10] += rng.uniform(-0.6, 0.6, (n, 10))
    x[:, 10:] += rng.normal(0.0, 1.0, (n, 10))
    u = eq.u + rng.normal(0.0, 1.0, (n, 4))
    f = rng.normal(0.0, 0.5, (n, 10))
    return x, u, f


@pytest.mark.parametrize("yaw", [0.0, 1.3, -2.7])
def test_hover_tension_is_the_load_weight(yaw):
    params = TiltrotorParams() if yaw == 0.0 else TiltrotorParams(m4=0.2)
    eq = hover_equilibrium(params, yaw=yaw)
    x = eq.state((0.5, -1.0, 2.0))
    x_dot = dynamics.state_derivative(x, eq.u, params)
    weight = params.m4 * params.gravity
    assert cable.cable_tension(params, x, x_dot) == pytest.approx(weight, rel=1e-9)
    np.testing.assert_allclose(cable.run_cable_tension(params, [x, x], [eq.u, eq.u]), weight, rtol=1e-9)
    np.testing.assert_allclose(cable.load_acceleration(params, x, x_dot), 0.0, atol=1e-9)


def test_free_fall_leaves_the_cable_slack():
    """Thrust off, at rest: vehicle and load fall together at g, so the rod carries nothing."""
    eq = hover_equilibrium(PARAMS)
    x = eq.state((0.0, 0.0, 3.0))
    tension = cable.run_cable_tension(PARAMS, x, np.zeros(4))
    assert abs(tension[0]) < 1e-12 * PARAMS.m4 * PARAMS.gravity + 1e-15


def test_swinging_load_pulls_harder_by_the_centripetal_force():
    """The load hanging straight down, the vehicle held still, the rod swinging at γ̇₂: T = m₄·(g + l·γ̇₂²)."""
    x, x_dot = np.zeros(20), np.zeros(20)
    x[19] = 2.0  # γ̇₂ [rad/s]; with q̈ = 0 the load moves on a circle about the hanging point
    expected = PARAMS.m4 * (PARAMS.gravity + PARAMS.cable_length * 2.0**2)
    assert cable.cable_tension(PARAMS, x, x_dot) == pytest.approx(expected, rel=1e-12)


def _load_position(q: np.ndarray) -> np.ndarray:
    return np.asarray(dynamics.body_poses(q, PARAMS)[3][1], dtype=float)


def test_load_acceleration_equals_finite_differences_of_the_load_position():
    """p̈ = d²/dt² p(q(t)) along q(t) = q + q̇·t + ½·q̈·t² (the body Jacobians' kinematics, not the chain's)."""
    rng = np.random.default_rng(7)
    eq = hover_equilibrium(PARAMS)
    x, u, f = random_states(rng, 12, eq)
    x_dot = np.array([dynamics.state_derivative(x[k], u[k], PARAMS, f[k]) for k in range(len(x))])
    p_ddot = cable.load_acceleration(PARAMS, x, x_dot)
    h = 2e-4  # q̈ reaches ~10³ rad/s² on these states: O(h⁴) ~ 1e-8
    for k in range(len(x)):
        q, qd, qdd = x[k, :10], x[k, 10:], x_dot[k, 10:]
        p = [_load_position(q + qd * t + 0.5 * qdd * t * t) for t in (-2 * h, -h, 0.0, h, 2 * h)]
        fd = (-p[0] + 16.0 * p[1] - 30.0 * p[2] + 16.0 * p[3] - p[4]) / (12.0 * h**2)  # O(h⁴)
        np.testing.assert_allclose(p_ddot[k], fd, rtol=0.0, atol=1e-6 * (1.0 + np.abs(fd).max()))


def test_tension_equals_the_multibody_twins_joint_reaction_force():
    """Drake's reaction force on the load at the γ₁ joint (the hanging point), along the rod, on random states."""
    from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant

    rng = np.random.default_rng(11)
    params = PARAMS.scaled(1.3)
    eq = hover_equilibrium(params)
    twin = TiltrotorMultibodyPlant(params)
    context = twin.CreateDefaultContext()
    plant = twin.get_multibody_plant()
    joint = twin.model.joints["gamma_1"]
    assert joint.child_body().name() == "load"
    np.testing.assert_allclose(joint.frame_on_child().GetFixedPoseInBodyFrame().translation(),
                               [0.0, 0.0, params.cable_length])
    x, u, f = random_states(rng, 8, eq)
    tension = cable.run_cable_tension(params, x, u, f)
    assert np.all(np.isfinite(tension)) and np.ptp(tension) > 0.1  # the states differ
    for k in range(len(x)):
        twin.SetDissertationState(context, x[k])
        twin.get_control_input_port().FixValue(context, u[k])
        twin.get_disturbance_input_port().FixValue(context, f[k])
        reactions = plant.get_reaction_forces_output_port().Eval(twin.GetSubsystemContext(plant, context))
        # F_CJc_Jc: on the load at the hanging point, in the joint's child frame (the load's axes: the rod is +z)
        along_rod = reactions[int(joint.index())].translational()[2]
        assert tension[k] == pytest.approx(along_rod, rel=1e-9, abs=1e-12)


def test_rows_are_independent_and_a_single_state_gives_a_float():
    rng = np.random.default_rng(3)
    eq = hover_equilibrium(PARAMS)
    x, u, f = random_states(rng, 5, eq)
    x_dot = np.array([dynamics.state_derivative(x[k], u[k], PARAMS, f[k]) for k in range(len(x))])
    batch = cable.cable_tension(PARAMS, x, x_dot)
    single = [cable.cable_tension(PARAMS, x[k], x_dot[k]) for k in range(len(x))]
    assert all(isinstance(t, float) for t in single)
    np.testing.assert_allclose(batch, single, rtol=1e-14)
    np.testing.assert_allclose(cable.run_cable_tension(PARAMS, x, u, f), batch, rtol=1e-12)
    assert cable.load_acceleration(PARAMS, x[0], x_dot[0]).shape == (3,)


def test_non_finite_rows_give_nan():
    eq = hover_equilibrium(PARAMS)
    x = np.array([eq.state(), eq.state(), eq.state()])
    x[1, 4] = np.nan
    u = np.array([eq.u, eq.u, eq.u])
    f = np.zeros((3, 10))
    f[2, 0] = np.inf
    tension = cable.run_cable_tension(PARAMS, x, u, f)
    assert tension[0] == pytest.approx(PARAMS.m4 * PARAMS.gravity, rel=1e-9)
    assert np.isnan(tension[1]) and np.isnan(tension[2])


def test_shapes_are_checked():
    with pytest.raises(ValueError, match="20 entries"):
        cable.cable_tension(PARAMS, np.zeros(19), np.zeros(19))
    with pytest.raises(ValueError, match="same shape"):
        cable.cable_tension(PARAMS, np.zeros((2, 20)), np.zeros((3, 20)))
    with pytest.raises(ValueError, match="as many rows"):
        cable.run_cable_tension(PARAMS, np.zeros((2, 20)), np.zeros((3, 4)))


def _short_run(initial: dict, duration: float = 0.3):
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    return run_scenario(scenario_from_dict({
        "name": "cable", "duration": duration, "controller": {"kind": "lqr"},
        "trajectory": {"hover": {"position": [0.0, 0.0, 1.5], "yaw": 0.0}},
        "initial": {"position": [0.0, 0.0, 1.5], "at_equilibrium": True, **initial}}))


def test_a_run_logs_the_tension_and_its_minimum():
    import warnings

    from tiltrotor_drake.experiments.simulate import CableSlackWarning

    with warnings.catch_warnings():
        warnings.simplefilter("error", CableSlackWarning)
        results = _short_run({})
    tension = results.frame["cable_tension"].to_numpy()
    assert len(tension) == len(results.frame) > 10
    np.testing.assert_allclose(tension, PARAMS.m4 * PARAMS.gravity, rtol=1e-6)  # hover: the load's weight
    assert results.metrics["min_cable_tension_n"] == pytest.approx(tension.min(), rel=1e-15)
    assert results.metrics["cable_slack"] is False


def test_a_load_above_the_rotor_plane_is_reported_slack():
    """The load tilted 2.2 rad from the vertical, at rest: the rod pushes it (T ≈ m₄·g·cos 2.2 ≈ −0.5 N)."""
    from tiltrotor_drake.experiments.simulate import CableSlackWarning

    with pytest.warns(CableSlackWarning, match=r"the cable would go slack at t = 0\.000 s: tension -0\.\d+ N \(smallest -"):
        results = _short_run({"load_offset": [0.0, 2.2]}, duration=0.05)
    assert results.metrics["cable_slack"] is True
    assert results.metrics["min_cable_tension_n"] <= results.frame["cable_tension"].iloc[0] < -0.3


def test_the_column_reads_the_logged_disturbance():
    """A 3 N downdraft on the vehicle (a generalized force on z) unloads the cable by about m₄·3 N / m."""
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario
    from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES

    results = run_scenario(scenario_from_dict({
        "name": "downdraft", "duration": 0.3, "controller": {"kind": "lqr"},
        "trajectory": {"hover": {"position": [0.0, 0.0, 1.5], "yaw": 0.0}},
        "initial": {"position": [0.0, 0.0, 1.5], "at_equilibrium": True},
        "disturbances": {"gusts": [{"dof": "z", "value": -3.0, "start": 0.0, "duration": 0.3}]}}))
    f = results.frame
    gust = f[[f"F_{c}" for c in COORDINATE_NAMES]].to_numpy()
    states, inputs = f[list(STATE_NAMES)].to_numpy(), f[list(INPUT_NAMES)].to_numpy()
    np.testing.assert_allclose(f["cable_tension"], cable.run_cable_tension(PARAMS, states, inputs, gust), rtol=1e-12)
    peak = int(np.argmin(gust[:, 2]))
    assert gust[peak, 2] < -2.5
    unloaded = cable.run_cable_tension(PARAMS, states, inputs)[peak] - f["cable_tension"].iloc[peak]
    assert unloaded == pytest.approx(PARAMS.m4 * -gust[peak, 2] / PARAMS.total_mass, rel=0.05)
