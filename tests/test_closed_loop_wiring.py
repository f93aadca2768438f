"""The closed-loop builder passes each scenario setting to the part that uses it: actuator bounds to the
saturation *and* the MPC's constraints, disturbances, the initial state, sensor, estimator and link settings."""

import math

import numpy as np
import pytest

from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import INPUT_NAMES
from tiltrotor_drake.systems.closed_loop import InitialState, MakeClosedLoopDiagram, MakeDisturbanceSource

#: Bounds tight around hover (10.28 N per rotor, 0 N·m) so that every input saturates.
TIGHT = {"thrust_min": 9.5, "thrust_max": 11.0, "torque_max": 0.05}
LOWER = np.array([9.5, 9.5, -0.05, -0.05])
UPPER = np.array([11.0, 11.0, 0.05, 0.05])
#: A hover with an offset start and two opposite z steps (4 N down at 0.4 s, then 10 N up from 1.2 s): the loop
#: asks for more and for less than the bounds on every input.
HARD_HOVER = {
    "actuators": TIGHT, "trajectory": {"hover": {"position": [0, 0, 1]}},
    "initial": {"position": [0.4, -0.3, 0.8], "at_equilibrium": True, "load_offset": [0.1, -0.1]},
    "disturbances": {"steps": [{"dof": "z", "value": -4.0, "time": 0.4}, {"dof": "z", "value": 14.0, "time": 1.2}]},
}


def _scenario(**changes):
    data = {"duration": 2.4, **HARD_HOVER}
    data.update(changes)
    return scenario_from_dict(data)


def test_saturation_clips_every_input_at_the_scenario_bounds():
    """LQR (no bounds of its own): each commanded input leaves the box on both sides; the applied one is the clip."""
    f = run_scenario(_scenario()).frame
    for i, u in enumerate(INPUT_NAMES):
        cmd = f[f"{u}_cmd"].to_numpy()
        assert (cmd > UPPER[i] + 1e-3).any() and (cmd < LOWER[i] - 1e-3).any(), u  # the test really saturates
        np.testing.assert_array_equal(f[u].to_numpy(), np.clip(cmd, LOWER[i], UPPER[i]), err_msg=u)


# The QP solvers meet the input rows to their tolerance (DAQP: ~1e-9 here); 1e-6 N (N·m) leaves room.
QP_TOL = 1e-6


def _plan_inputs(system, mpc, step, u_prev):
    """The inputs u(k+j), j < M, of the plan of ``step`` [N, N·m] (u_r constant on a hover)."""
    moves = step.plan.moves
    if system._incremental:
        return step.u - step.u_error + u_prev + np.cumsum(moves, axis=0)
    return (step.u - step.u_error) + moves


@pytest.mark.parametrize("kind", ["ni_ssmpc", "i_ssmpc"])
def test_mpc_plans_and_applies_inputs_within_the_scenario_bounds(kind):
    """The MPC's input constraints are the scenario's actuator bounds, not the 0–17 N / ±2 N·m default."""
    scenario = _scenario(controller={"kind": kind, "qp_solver": "daqp"})
    system = MakeClosedLoopDiagram(closed_loop_config(scenario)).controller
    mpc = system.mpc
    np.testing.assert_array_equal(mpc.settings.input_lower, LOWER)
    np.testing.assert_array_equal(mpc.settings.input_upper, UPPER)
    # the plan: a state 0.3 m below and 0.3 m beside the reference asks for far more than 11 N and 0.05 N·m
    eq = hover_equilibrium()
    x_r = eq.state([0.0, 0.0, 1.0])
    x_error = np.zeros(24)
    x_error[[0, 2]] = [0.3, -0.3]
    x_ref, acc = system._horizon_reference(0.0, x_r, np.zeros(3))
    if system._incremental:
        step = mpc.solve(x_error, np.zeros(4), eq.u, x_ref, acc, None)
    else:
        step = mpc.solve(x_error, eq.u, x_ref, acc, None)
    assert step.plan is not None and int(step.level) == 0, step.level  # the hard QP was solved
    plan = _plan_inputs(system, mpc, step, np.zeros(4))
    assert np.all(plan >= LOWER - QP_TOL) and np.all(plan <= UPPER + QP_TOL), plan
    assert np.any(np.isclose(plan, UPPER, atol=QP_TOL) | np.isclose(plan, LOWER, atol=QP_TOL))  # a bound is active
    # the closed loop: what the controller commands is already inside the bounds, and so is what is applied
    f = run_scenario(scenario).frame
    cmd = f[[f"{u}_cmd" for u in INPUT_NAMES]].to_numpy()
    applied = f[list(INPUT_NAMES)].to_numpy()
    assert np.all(cmd >= LOWER - QP_TOL) and np.all(cmd <= UPPER + QP_TOL), (cmd.min(axis=0), cmd.max(axis=0))
    assert np.all(applied >= LOWER) and np.all(applied <= UPPER)
    assert np.all(np.abs(cmd - applied) <= QP_TOL)  # the saturation has (almost) nothing left to do
    assert np.isclose(cmd[:, 0], UPPER[0], atol=QP_TOL).any() and np.isclose(cmd[:, 0], LOWER[0], atol=QP_TOL).any()


def test_disturbance_source_follows_the_scenario():
    s = scenario_from_dict({"disturbances": {
        "steps": [{"dof": "y", "value": 0.7, "time": 1.0}, {"dof": "y", "value": -0.2, "time": 2.0},
                  {"dof": "gamma_2", "value": 0.05, "time": 0.5}],
        "gusts": [{"dof": "z", "value": 1.5, "start": 0.5, "duration": 1.0}]}})
    source = MakeDisturbanceSource(closed_loop_config(s).disturbances)
    assert source.get_name() == "disturbances"
    y, z, g2 = 1, 2, 9
    by_hand = {  # t → (F_y, F_z, F_γ2); the gust is ½·peak·(1 − cos 2π(t − start)/duration)
        0.25: (0.0, 0.0, 0.0),
        0.75: (0.0, 0.75 * (1 - math.cos(math.pi / 2)), 0.05),
        1.0: (0.7, 1.5, 0.05),  # a step is on at its switch time
        1.5: (0.7, 0.0, 0.05),
        2.5: (0.5, 0.0, 0.05),  # steps on the same coordinate add up
    }
    for t, (fy, fz, fg) in by_hand.items():
        F = source.disturbance(t)
        np.testing.assert_allclose(F[[y, z, g2]], [fy, fz, fg], rtol=0, atol=1e-15, err_msg=f"t = {t}")
        assert np.count_nonzero(F) == np.count_nonzero([fy, fz, fg])
    assert MakeDisturbanceSource(closed_loop_config(scenario_from_dict({})).disturbances) is None


def test_initial_state_takes_position_velocity_and_load_offset():
    eq = hover_equilibrium()
    s = scenario_from_dict({"initial": {"position": [1, 2, 3], "velocity": [0.1, -0.2, 0.3],
                                        "load_offset": [0.05, -0.04], "at_equilibrium": True}})
    x0 = InitialState(closed_loop_config(s).initial, eq)
    expected = eq.state([1.0, 2.0, 3.0])
    expected[8:10] += [0.05, -0.04]
    expected[10:13] = [0.1, -0.2, 0.3]
    np.testing.assert_array_equal(x0, expected)
    state = [float(v) for v in np.linspace(0.1, 2.0, 20)]
    np.testing.assert_array_equal(InitialState(closed_loop_config(scenario_from_dict({"initial": {"state": state}})).initial,
                                               eq), state)


SENSORS = {"enabled": True,
           "imu": {"rate_hz": 200.0, "attitude_std": 0.011, "gyro_std": 0.012, "gyro_bias_std": 0.013},
           "sonar": {"rate_hz": 25.0, "noise_std": 0.021, "resolution": 0.022},
           "position": {"rate_hz": 50.0, "noise_std": 0.031},
           "encoders": {"rate_hz": 1 / 0.012, "resolution": 0.041, "velocity_std": 0.042, "lowpass_hz": 4.3},
           "camera": {"rate_hz": 12.0, "focal_px": 510.0, "noise_px": 0.51, "quantize": False}}
ESTIMATION = {"rate_hz": 250.0, "acceleration_psd": 0.101, "angular_acceleration_psd": 0.102,
              "servo_acceleration_psd": 0.103, "load_acceleration_psd": 0.104, "disturbance_walk": 0.201,
              "angular_disturbance_walk": 0.202, "load_disturbance_walk": 0.203, "gyro_bias_walk": 0.301}


def test_sensor_models_take_every_scenario_field():
    from tiltrotor_drake.systems.sensor_loop import sensor_models

    models = sensor_models(closed_loop_config(scenario_from_dict({"sensors": SENSORS})).sensor_loop.sensors)
    for group, fields in SENSORS.items():
        if group == "enabled":
            continue
        model = models["encoders" if group == "encoders" else group]
        for name, value in fields.items():
            assert getattr(model, name) == value, f"sensors.{group}.{name}"


def test_estimator_is_tuned_to_the_scenario():
    from tiltrotor_drake.sensing.estimation import camera_angle_variance
    from tiltrotor_drake.systems.sensor_loop import make_estimator

    s = scenario_from_dict({"sensors": SENSORS, "estimation": ESTIMATION})
    loop = closed_loop_config(s).sensor_loop
    st = make_estimator(loop.sensors, loop.estimator, hover_equilibrium()).settings
    assert st.period == pytest.approx(1 / 250.0, rel=1e-15)
    assert st.position_std == 0.031
    assert st.sonar_std == pytest.approx(math.sqrt(0.021**2 + 0.022**2 / 12), rel=1e-15)  # noise ⊕ quantization
    assert st.encoder_std == pytest.approx(0.041 / math.sqrt(12), rel=1e-15)
    assert st.camera_var == camera_angle_variance(510.0, 0.51, False)
    assert st.acceleration_psd == (0.101,) * 3 + (0.102,) * 3 + (0.103,) * 2 + (0.104,) * 2
    assert st.disturbance_walk == (0.201,) * 3 + (0.202,) * 5 + (0.203,) * 2
    assert st.rates == (200.0, 25.0, 50.0, 1 / 0.012, 12.0)
    a = st.attitude
    assert (a.attitude_std, a.gyro_std, a.gyro_rate, a.bias_std, a.bias_walk) == (0.011, 0.012, 200.0, 0.013, 0.301)


def test_link_settings_take_every_scenario_field():
    from tiltrotor_drake.experiments.diagram_config import link_settings
    from tiltrotor_drake.sensing.link import LossModel

    s = scenario_from_dict({"link": {"enabled": True, "period": 0.006, "loss_probability": 0.15,
                                     "loss_model": "gilbert_elliott", "burst_length": 3.0, "latency": 0.001,
                                     "jitter": 0.0015, "timeout": 0.004}})
    k = link_settings(s)
    assert (k.period, k.loss_probability, k.loss_model, k.burst_length, k.latency, k.jitter, k.timeout) == \
        (0.006, 0.15, LossModel.GILBERT_ELLIOTT, 3.0, 0.001, 0.0015, 0.004)
    assert link_settings(scenario_from_dict({"link": {"enabled": True}})).period == 0.012  # the controller's t_s


def test_metrics_count_violations_against_the_scenario_bounds():
    """Without the saturation block (actuators.enabled: false) the run's violation count is against its own bounds."""
    results = run_scenario(_scenario(actuators={**TIGHT, "enabled": False}))
    assert results.closed_loop.saturation is None
    u = results.frame[list(INPUT_NAMES)].to_numpy()
    np.testing.assert_array_equal(u, results.frame[[f"{n}_cmd" for n in INPUT_NAMES]].to_numpy())  # nothing clipped
    outside = (u > UPPER + 1e-9) | (u < LOWER - 1e-9)
    excess = np.maximum(u - UPPER, 0) + np.maximum(LOWER - u, 0)
    assert results.metrics["input_violation_count"] == int(outside.sum()) > 0
    assert results.metrics["input_violation_max"] == pytest.approx(excess.max(), abs=1e-8)


def test_the_default_scenario_maps_onto_the_default_config():
    """The systems layer's defaults are a default scenario's: the mapping changes nothing but the name."""
    from tiltrotor_drake.experiments.scenarios import Scenario
    from tiltrotor_drake.systems.config import ClosedLoopConfig

    assert closed_loop_config(Scenario()) == ClosedLoopConfig(name="scenario")


def test_the_builder_takes_its_config_not_a_scenario():
    with pytest.raises(TypeError, match="closed_loop_config"):
        MakeClosedLoopDiagram(scenario_from_dict({}))


def test_the_table3_boxes_reach_the_mpc():
    """The scenario's arena and state box are the MPC's, as the control layer's objects."""
    from tiltrotor_drake.control.constraints import Arena, StateBox

    scenario = scenario_from_dict({"arena": {"z": [0.5, 5.25]},  # the circle of (5.1) reaches 5 m
                                   "controller": {"kind": "ni_ssmpc", "qp_solver": "daqp", "integral_limit": "anti_windup",
                                                  "state_box": {"integral": 0.25, "velocity": 2.5}}})
    settings = MakeClosedLoopDiagram(closed_loop_config(scenario)).controller.mpc.settings
    assert settings.arena == Arena(z=(0.5, 5.25))
    assert settings.state_box == StateBox(integral=0.25, velocity=2.5)
    assert settings.integral_limit.value == "anti_windup"
