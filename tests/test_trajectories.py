"""Trajectories: analytic derivatives against central finite differences."""

import math

import numpy as np
import pytest

from tiltrotor_drake.model.trajectories import (
    Circle,
    Helix,
    Hover,
    Lemniscate,
    Trajectory,
    Waypoints,
    sample_trajectory,
)

TRAJECTORIES = [
    Circle(),
    Helix(face_velocity=True),
    Helix(),
    Lemniscate(),
    Hover((1.0, 2.0, 3.0), yaw=0.3),
    Waypoints(((0, 0, 1), (1, 0, 1.5), (1, 2, 1), (0, 0, 1)), (4.0, 3.0, 5.0), yaws=(0.0, 0.5, -0.5, 0.0)),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_derivatives_match_finite_differences(traj):
    assert isinstance(traj, Trajectory)
    h = 1e-5
    for t in np.linspace(0.3, 11.7, 17):
        s, sp, sm = traj.evaluate(t), traj.evaluate(t + h), traj.evaluate(t - h)
        np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h), atol=1e-6)
        assert s.yaw_rate == pytest.approx((sp.yaw - sm.yaw) / (2 * h), abs=1e-6)
        assert s.yaw_acceleration == pytest.approx((sp.yaw_rate - sm.yaw_rate) / (2 * h), abs=1e-6)


def test_circle_is_equation_5_1():
    s = Circle().evaluate(25.0)
    w = math.pi / 50
    np.testing.assert_allclose(s.position, [3 * math.cos(w * 25), 3 * math.sin(w * 25), 3 - 2 * math.cos(w * 25)])
    assert s.yaw == 0.0
    np.testing.assert_allclose(Circle().evaluate(0.0).position, [3.0, 0.0, 1.0])


def test_waypoints_pass_through_points_at_rest():
    wp = Waypoints(((0, 0, 1), (2, 0, 1), (2, 2, 2)), (2.0, 4.0))
    for t, p in ((0.0, (0, 0, 1)), (2.0, (2, 0, 1)), (6.0, (2, 2, 2)), (9.0, (2, 2, 2))):
        s = wp.evaluate(t)
        np.testing.assert_allclose(s.position, p, atol=1e-12)
        np.testing.assert_allclose(s.velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-12)
    assert wp.duration == 6.0


def test_sample_trajectory_shapes():
    out = sample_trajectory(Circle(), np.linspace(0, 10, 11))
    assert out["position"].shape == (11, 3) and out["yaw"].shape == (11,)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: Circle(radius=-1.0), "radius"),
        (lambda: Circle(period=0.0), "period"),
        (lambda: Hover((0.0, float("nan"), 1.0)), "position"),
        (lambda: Waypoints(((0, 0, 0),), ()), "points"),
        (lambda: Waypoints(((0, 0, 0), (1, 1, 1)), (1.0, 2.0)), "durations"),
        (lambda: Waypoints(((0, 0, 0), (1, 1, 1)), (-1.0,)), "durations"),
        (lambda: Lemniscate(a=0.0), "a"),
    ],
)
def test_bad_trajectories_raise(make, field):
    with pytest.raises(ValueError, match=field):
        make()
