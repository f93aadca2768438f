"""Hover equilibrium against Table 2 and the reference input (2.61)."""

import math

import numpy as np
import pytest

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import TABLE_2, hover_equilibrium, reference_input, reference_state
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle, Hover


def test_table_2_reproduced(params):
    eq = hover_equilibrium(params).as_dict()
    for key in ("phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2"):
        assert eq[key] == pytest.approx(TABLE_2[key], rel=5e-3), key
    for key in ("f_r", "f_l"):
        assert eq[key] == pytest.approx(TABLE_2[key], rel=2e-3), key
    assert abs(eq["tau_r"]) < 1e-12 and abs(eq["tau_l"]) < 1e-12


def test_load_hangs_vertically_and_thrust_carries_weight(params):
    eq = hover_equilibrium(params)
    assert eq.gamma_1 == pytest.approx(-eq.phi, rel=2e-3)
    assert eq.gamma_2 == pytest.approx(-eq.theta, rel=1e-6)
    vertical = (eq.f_r + eq.f_l) * math.cos(params.beta) * math.cos(eq.alpha_r + eq.theta)
    assert vertical == pytest.approx(params.total_mass * params.gravity, rel=1e-4)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_equilibrium_has_zero_acceleration(params, yaw):
    eq = hover_equilibrium(params, yaw=yaw)
    xdot = dynamics.state_derivative(eq.state((1.0, -2.0, 3.0)), eq.u, params)
    assert np.abs(xdot).max() < 1e-10


def test_scaled_params_scale_thrust(params):
    eq, heavy = hover_equilibrium(params), hover_equilibrium(params.scaled(1.3))
    assert heavy.f_r + heavy.f_l == pytest.approx(1.3 * (eq.f_r + eq.f_l), rel=1e-9)
    assert heavy.theta == pytest.approx(eq.theta, rel=1e-9)  # geometry unchanged


def test_reference_input_at_hover_equals_equilibrium(params):
    eq = hover_equilibrium(params)
    np.testing.assert_allclose(reference_input(Hover((0.0, 0.0, 2.0)).evaluate(3.0), eq, params), eq.u, atol=1e-12)


def test_reference_input_is_least_squares_solution_of_2_61(params):
    """On the circle, u_r solves (2.61) in the least-squares sense: with the tilt angles held at
    their equilibrium values only the vertical acceleration can be produced exactly, and the
    residual of the 10 equations is orthogonal to the columns of B (normal equations)."""
    eq = hover_equilibrium(params)
    traj = Circle()
    for t in (0.0, 13.0, 61.0):
        s = traj.evaluate(t)
        x_r = reference_state(s, eq)
        u_r = reference_input(s, eq, params)
        qdd = dynamics.state_derivative(x_r, u_r, params)[10:]
        assert qdd[2] == pytest.approx(s.acceleration[2], abs=1e-4)
        terms = dynamics.model_terms(x_r[:10], x_r[10:], params)
        qdd_r = np.zeros(10)
        qdd_r[:3] = s.acceleration
        rhs = terms.M @ qdd_r + terms.Cqd + np.asarray(params.friction) * x_r[10:] + terms.G
        np.testing.assert_allclose(terms.B.T @ (terms.B @ u_r - rhs), 0.0, atol=1e-10)
        assert np.allclose(x_r[[0, 1, 2, 5]], [*s.position, s.yaw]) and np.allclose(x_r[10:13], s.velocity)


def test_bad_yaw_raises(params):
    with pytest.raises(ValueError, match="yaw"):
        hover_equilibrium(params, yaw=float("nan"))


def test_equilibrium_with_drag_ratio():
    p = TiltrotorParams(drag_ratio=1e-3)
    eq = hover_equilibrium(p)
    assert np.abs(dynamics.state_derivative(eq.state(), eq.u, p)).max() < 1e-10
