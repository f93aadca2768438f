"""Heading: every controller flies any heading reference.

The design premise is checked against the equations of motion themselves (invariance to a
rotation about the world z axis); the closed loops against that premise (a run at ψ_r is
the ψ_r = 0 run with the step disturbance rotated) and against absolute tracking bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.control import heading
from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium, reference_input
from tiltrotor_drake.model.trajectories import TrajectorySample

CONTROLLERS = ("lqr", "i_ssmpc", "ni_ssmpc")


def _rotate(x, angle):
    """The whole state rotated about the world z axis by ``angle`` (positions, velocities, ψ)."""
    out = heading.to_heading_frame(x, -angle)
    out[5] += angle
    return out


def test_wrap_angle_maps_to_minus_pi_exclusive_pi_inclusive_and_leaves_small_angles_exact():
    assert heading.wrap_angle(math.pi) == math.pi
    assert heading.wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert heading.wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert heading.wrap_angle(2 * math.pi + 0.25) == pytest.approx(0.25)
    assert heading.wrap_angle(-2 * math.pi - 0.25) == pytest.approx(-0.25)
    small = np.array([1e-17, -0.3, 0.123456789012345678])
    assert np.array_equal(heading.wrap_angle(small), small)  # bit-exact: ψ_r = 0 runs do not move


def test_equations_of_motion_are_invariant_to_a_rotation_about_world_z(params, rng):
    """f(R·x, u, R·F) = R·f(x, u, F): the premise of reusing the ψ = 0 error model."""
    x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.3, 0.3, 7), rng.uniform(-0.5, 0.5, 10)])
    u = np.array([10.0, 10.5, 0.1, -0.2])
    F = rng.uniform(-1, 1, 10)
    for angle in (1.0, -3.0, 2.5):
        F_rot = F.copy()
        F_rot[0:2] = heading.rotate_xy(F[0:2], angle)
        lhs = np.asarray(dynamics.state_derivative(_rotate(x, angle), u, params, F_rot), dtype=float)
        rhs = heading.to_heading_frame(np.asarray(dynamics.state_derivative(x, u, params, F), dtype=float), -angle)
        np.testing.assert_allclose(lhs, rhs, atol=1e-10)


def test_state_error_is_the_psi_zero_error_of_the_rotated_configuration():
    eq = hover_equilibrium()
    x_r0 = eq.state((1.0, 2.0, 1.5))
    x0 = x_r0 + np.r_[0.1, -0.2, 0.05, 0.01, 0.02, 0.03, 0, 0, 0.04, 0, 0.3, 0.1, 0, 0, 0, 0.2, 0, 0, 0, 0]
    for angle in (1.0, -1.0, 3.0, -3.0, 7.0):
        e = heading.state_error(_rotate(x0, angle), _rotate(x_r0, angle))
        np.testing.assert_allclose(e, heading.state_error(x0, x_r0), atol=1e-12)


def test_reference_input_is_heading_invariant_and_carries_the_yaw_acceleration(params):
    eq = hover_equilibrium(params)
    hover = reference_input(TrajectorySample(np.zeros(3), np.zeros(3), np.zeros(3), 0.0), eq, params)
    for yaw in (1.0, -3.0):
        rotated = reference_input(TrajectorySample(np.zeros(3), np.zeros(3), np.zeros(3), yaw), eq, params)
        np.testing.assert_allclose(rotated, hover, atol=1e-9)
    turning = reference_input(TrajectorySample(np.zeros(3), np.zeros(3), np.zeros(3), 0.5, 0.0, 0.4), eq, params)
    assert np.abs(turning - hover).max() > 1e-4  # ψ̈_r reaches u_r


def _hover(yaw, steps, duration=3.0, kind="lqr"):
    eq = hover_equilibrium()
    x0 = eq.state((0.0, 0.0, 1.5))
    x0[5] = yaw
    return scenario_from_dict({
        "duration": duration, "controller": {"kind": kind, "qp_solver": "daqp"},
        "trajectory": {"hover": {"position": [0.0, 0.0, 1.5], "yaw": yaw}},
        "initial": {"state": [float(v) for v in x0]},
        "disturbances": {"steps": steps}})


@pytest.mark.slow
@pytest.mark.parametrize("kind", CONTROLLERS)
@pytest.mark.parametrize("yaw", [1.0, -3.0])
def test_hover_at_any_heading_rejects_a_step_like_the_rotated_psi_zero_run(kind, yaw):
    """Hover at ψ_r with a 1 N step on x is, by the invariance, the ψ_r = 0 hover with the step
    rotated by −ψ_r: the position errors must agree (rotated), and both must be rejected. One heading
    of each sign, one small and one near ±π (where the heading error wraps)."""
    run = run_scenario(_hover(yaw, [{"dof": "x", "value": 1.0, "time": 0.5}], kind=kind))
    c, s = math.cos(yaw), math.sin(yaw)
    twin = run_scenario(_hover(0.0, [{"dof": "x", "value": c, "time": 0.5}, {"dof": "y", "value": -s, "time": 0.5}],
                               kind=kind))
    assert run.status == "ok" and twin.status == "ok", (run.reason, twin.reason)
    f, g = run.frame, twin.frame
    ex, ey = f.x - f.x_ref, f.y - f.y_ref
    np.testing.assert_allclose(c * ex + s * ey, g.x - g.x_ref, atol=2e-4)
    np.testing.assert_allclose(-s * ex + c * ey, g.y - g.y_ref, atol=2e-4)
    dpsi = np.asarray(heading.wrap_angle((f.psi - f.psi_ref).to_numpy()))
    assert np.abs(dpsi).max() < 0.05
    error = np.sqrt(ex**2 + ey**2 + (f.z - f.z_ref) ** 2)
    assert error.max() < 0.25 and error.iloc[-1] < 0.5 * error.max()  # bounded, and being rejected


@pytest.mark.slow
@pytest.mark.parametrize("kind", CONTROLLERS)
def test_heading_turn_is_tracked(kind):
    """Waypoints turning the heading 0 → 2.5 rad in 3 s (min-jerk, peak 1.25 rad/s)."""
    s = scenario_from_dict({
        "duration": 4.0, "controller": {"kind": kind, "qp_solver": "daqp"},
        "trajectory": {"waypoints": {"points": [[0, 0, 1.5], [0, 0, 1.5]], "durations": [3.0], "yaws": [0.0, 2.5]}},
        "initial": {"position": [0, 0, 1.5], "at_equilibrium": True}})
    r = run_scenario(s)
    assert r.status == "ok", r.reason
    f = r.frame
    assert abs(f.psi.iloc[-1] - 2.5) < 0.02
    assert np.abs(f.psi - f.psi_ref).max() < 0.1
    assert r.metrics["position_rmse_m"] < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("kind", CONTROLLERS)
def test_helix_facing_its_velocity_is_tracked(kind):
    """The helix with ``face_velocity`` (ψ_r = ωt + π/2, a continuous rotation), started on it."""
    w = 2 * math.pi / 30.0
    x0 = hover_equilibrium().state((1.5, 0.0, 1.0))
    x0[5], x0[11], x0[12], x0[15] = math.pi / 2, 1.5 * w, 0.05, w
    s = scenario_from_dict({
        "duration": 5.0, "controller": {"kind": kind, "qp_solver": "daqp"},
        "trajectory": {"helix": {"radius": 1.5, "period": 30.0, "z0": 1.0, "climb_rate": 0.05, "face_velocity": True}},
        "initial": {"state": [float(v) for v in x0]}})
    r = run_scenario(s)
    assert r.status == "ok", r.reason
    f = r.frame
    assert r.metrics["position_rmse_m"] < 0.01
    assert np.abs(np.asarray(heading.wrap_angle((f.psi - f.psi_ref).to_numpy()))).max() < 0.02


@pytest.mark.slow
def test_ni_ssmpc_follows_a_1_rad_heading_ramp_on_the_chapter_5_circle():
    """The Meshcat heading slider's ramp (0.5 rad/s) to 1 rad and to π rad on the circle: the
    viewer once saw the NI-SSMPC lose the vehicle at 1 rad (before the heading frame), which is
    why the slider stopped at ±0.5 rad. The turned runs track the position as well as the
    unturned one (the dynamics are invariant to a rotation about z)."""
    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.metrics import compute_metrics
    from tiltrotor_drake.experiments.scenarios import chapter5_scenario
    from tiltrotor_drake.experiments.simulate import input_bounds
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram, SetInitialConditions
    from tiltrotor_drake.systems.meshcat_scene import HeadingOffset

    d = chapter5_scenario("ni_ssmpc", 0.0, 6.0).to_dict()
    d["controller"]["qp_solver"] = "daqp"
    d["disturbances"] = {"steps": []}
    scenario = scenario_from_dict(d)
    rmse = {}
    for target in (0.0, 1.0, math.pi):
        trajectory = HeadingOffset(scenario.trajectory.build(), rate=0.5)
        trajectory.Retarget(0.5, target)
        loop = MakeClosedLoopDiagram(closed_loop_config(scenario), trajectory=trajectory)
        simulator = Simulator(loop.diagram)
        SetInitialConditions(closed_loop_config(scenario), loop, simulator.get_mutable_context())
        simulator.AdvanceTo(6.0)
        frame = loop.frame(simulator.get_context())
        yaw_error = frame["psi"].to_numpy()[-1] - frame["psi_ref"].to_numpy()[-1]
        assert abs(math.remainder(yaw_error, 2 * math.pi)) < 0.05, target
        rmse[target] = compute_metrics(frame, input_bounds(scenario))["position_rmse_m"]
    assert rmse[1.0] <= 1.2 * rmse[0.0] + 0.005 and rmse[math.pi] <= 1.2 * rmse[0.0] + 0.005, rmse
