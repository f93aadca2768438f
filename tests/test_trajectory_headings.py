"""Heading modes (face_velocity, yaw_offset) on every trajectory and fly-through waypoints."""

import math

import numpy as np
import pytest

from tiltrotor_drake.model.trajectories import Circle, Helix, Lemniscate, Waypoints, evaluate_many

SQUARE = ((0.0, 0.0, 1.0), (2.0, 0.0, 1.5), (2.0, 2.0, 1.0), (0.0, 1.0, 1.0))  # turns 3 times, never doubles back
FACING = [
    Circle(face_velocity=True, yaw_offset=0.4, period=20.0),
    Helix(face_velocity=True, yaw_offset=-1.0),
    Lemniscate(face_velocity=True, period=12.0),
    Lemniscate(face_velocity=True, a=1.0, b=3.0, period=9.0, yaw_offset=math.pi),
    Waypoints(SQUARE, (4.0, 3.0, 5.0), face_velocity=True),
    Waypoints(SQUARE, (4.0, 3.0, 5.0), fly_through=True, face_velocity=True, yaw_offset=0.2),
    Waypoints(((0, 0, 1), (2, 0, 1), (0, 0.01, 1)), (3.0, 3.0), face_velocity=True),  # a reversal: a π turn
]
IDS = ["circle", "helix", "lemniscate", "lemniscate_tall", "waypoints", "fly_through", "reversal"]


def _fd(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("traj", FACING, ids=IDS)
def test_face_velocity_rates_are_those_of_the_heading(traj):
    """ψ̇ and ψ̈ against central differences of ψ (and of ψ̇), at times spread over the path and past its ends."""
    times = np.concatenate([np.linspace(0.05, 12.95, 211), [-0.5, 13.5, 30.0]])
    yaw = lambda t: evaluate_many(traj, t).yaw  # noqa: E731
    rate = lambda t: evaluate_many(traj, t).yaw_rate  # noqa: E731
    s = evaluate_many(traj, times)
    np.testing.assert_allclose(s.yaw_rate, _fd(yaw, times), atol=1e-6)
    np.testing.assert_allclose(s.yaw_acceleration, _fd(rate, times), atol=1e-4)  # 1e-4: ψ⃛ jumps at the blends' joints


@pytest.mark.parametrize("traj", FACING, ids=IDS)
def test_face_velocity_heading_is_continuous_and_faces_the_velocity(traj):
    """No jump of 2π anywhere (unwrapped), and ψ − yaw_offset is the velocity's direction wherever it moves fast."""
    t = np.linspace(-1.0, 40.0, 41001)
    s = evaluate_many(traj, t)
    assert np.max(np.abs(np.diff(s.yaw))) < 0.05
    speed = np.hypot(s.velocity[:, 0], s.velocity[:, 1])
    fast = speed > 0.8 * speed.max()  # waypoints at rest turn within a quarter segment of a stop (≤ 56 % of its top speed)
    direction = np.arctan2(s.velocity[fast, 1], s.velocity[fast, 0])
    off = np.angle(np.exp(1j * (s.yaw[fast] - traj.yaw_offset - direction)))
    assert fast.sum() > 500 and np.max(np.abs(off)) < 1e-9


@pytest.mark.parametrize("traj", FACING, ids=IDS)
def test_evaluate_is_evaluate_many(traj):
    times = np.linspace(-0.5, 14.0, 57)
    many = evaluate_many(traj, times)
    for i, t in enumerate(times):
        one = traj.evaluate(float(t))
        np.testing.assert_allclose(one.position, many.position[i], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose([one.yaw, one.yaw_rate, one.yaw_acceleration],
                                   [many.yaw[i], many.yaw_rate[i], many.yaw_acceleration[i]], rtol=1e-13, atol=1e-13)


def test_lemniscate_heading_runs_through_pi_without_a_jump():
    """The figure eight's direction crosses ±π twice a period: the wrapped heading jumps there, ψ_r does not,
    and it repeats every period (the turning of one lobe is undone by the other)."""
    traj = Lemniscate(face_velocity=True, period=12.0)
    t = np.linspace(0.0, 36.0, 36001)
    s = evaluate_many(traj, t)
    wrapped = np.angle(np.exp(1j * s.yaw))
    assert np.max(np.abs(np.diff(wrapped))) > 6.0  # atan2's jump across ±π is there …
    assert np.max(np.abs(np.diff(s.yaw))) < 0.01  # … and not in ψ_r
    assert s.yaw.min() < -math.pi
    np.testing.assert_allclose(evaluate_many(traj, t + 12.0).yaw, s.yaw, atol=1e-9)
    crossing = float(t[np.argmax(np.abs(np.diff(wrapped)))])
    h = 1e-5
    np.testing.assert_allclose(traj.evaluate(crossing).yaw_rate,
                               (traj.evaluate(crossing + h).yaw - traj.evaluate(crossing - h).yaw) / (2 * h), atol=1e-6)


def test_circle_and_helix_face_velocity_are_the_direction_of_travel():
    w = 2 * math.pi / 20.0
    s = Circle(face_velocity=True, period=20.0).evaluate(3.0)
    assert s.yaw == pytest.approx(w * 3.0 + math.pi / 2) and s.yaw_rate == pytest.approx(w) and s.yaw_acceleration == 0
    assert Circle(face_velocity=True, period=20.0).evaluate(60.0).yaw == pytest.approx(3 * 2 * math.pi + math.pi / 2)
    assert Helix(face_velocity=True, yaw_offset=0.5).evaluate(0.0).yaw == pytest.approx(math.pi / 2 + 0.5)


def test_rest_to_rest_waypoints_hold_each_segment_direction_and_turn_at_the_stops():
    traj = FACING[4]
    np.testing.assert_allclose([traj.evaluate(t).yaw for t in (0.0, 2.0, 5.5, 9.5, 12.0, 20.0)],
                               [0.0, 0.0, math.pi / 2, math.pi + math.atan2(1, 2), math.pi + math.atan2(1, 2),
                                math.pi + math.atan2(1, 2)], atol=1e-12)
    at_stop = traj.evaluate(4.0)  # part way through the turn, at rest
    assert 0.0 < at_stop.yaw < math.pi / 2 and np.allclose(at_stop.velocity, 0.0)
    for t in (0.0, 12.0, 13.0, -1.0):
        s = traj.evaluate(t)
        assert s.yaw_rate == pytest.approx(0.0, abs=1e-12) and s.yaw_acceleration == pytest.approx(0.0, abs=1e-12)


def test_fly_through_face_velocity_holds_at_the_ends():
    traj = FACING[5]
    for t in (-1.0, 0.0, 12.0, 15.0):
        s = traj.evaluate(t)
        assert s.yaw_rate == pytest.approx(0.0, abs=1e-12) and s.yaw_acceleration == pytest.approx(0.0, abs=1e-12)
    assert traj.evaluate(-1.0).yaw == traj.evaluate(0.0).yaw and traj.evaluate(15.0).yaw == traj.evaluate(12.0).yaw


# ----------------------------------------------------------------------------- fly-through waypoints
FLY = Waypoints(SQUARE, (4.0, 3.0, 5.0), fly_through=True)


def test_fly_through_passes_every_point_at_its_time():
    assert FLY.knot_times == (0.0, 4.0, 7.0, 12.0)
    for t, p in zip(FLY.knot_times, SQUARE):
        np.testing.assert_allclose(FLY.evaluate(t).position, p, atol=1e-12)


def test_fly_through_is_c2_at_the_knots():
    """Position, velocity and acceleration agree on both sides of every inner knot (C², here C⁴)."""
    h = 1e-7
    for t in FLY.knot_times[1:-1]:
        left, right = FLY.evaluate(t - h), FLY.evaluate(t + h)
        for a, b in ((left.position, right.position), (left.velocity, right.velocity),
                     (left.acceleration, right.acceleration)):
            np.testing.assert_allclose(a, b, atol=1e-5)
        jerk_left = (FLY.evaluate(t - h).acceleration - FLY.evaluate(t - 2 * h).acceleration) / h
        jerk_right = (FLY.evaluate(t + 2 * h).acceleration - FLY.evaluate(t + h).acceleration) / h
        np.testing.assert_allclose(jerk_left, jerk_right, atol=1e-3)


def test_fly_through_starts_and_ends_at_rest_and_never_stops_between():
    for t in (0.0, 12.0, -3.0, 20.0):
        s = FLY.evaluate(t)
        np.testing.assert_allclose(s.velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-12)
    np.testing.assert_allclose(FLY.evaluate(20.0).position, SQUARE[-1], atol=1e-12)
    t = np.linspace(0.0, 12.0, 12001)[1:-1]
    speed = np.linalg.norm(evaluate_many(FLY, t).velocity, axis=1)
    assert speed.min() > 0.0 and np.linalg.norm(evaluate_many(FLY, [4.0, 7.0]).velocity, axis=1).min() > 0.3
    s = evaluate_many(FLY, np.linspace(0.0, 12.0, 121))
    h = 1e-5  # the derivatives are the spline's: against central differences
    np.testing.assert_allclose(s.velocity, (evaluate_many(FLY, s_t := np.linspace(0.0, 12.0, 121) + h).position
                                            - evaluate_many(FLY, s_t - 2 * h).position) / (2 * h), atol=1e-6)


def test_fly_through_with_two_points_and_with_yaws():
    two = Waypoints(((0, 0, 1), (2, 0, 1.5)), (4.0,), fly_through=True)
    np.testing.assert_allclose(two.evaluate(4.0).position, (2, 0, 1.5), atol=1e-12)
    assert np.linalg.norm(two.evaluate(2.0).velocity) > 0
    yawed = Waypoints(SQUARE, (4.0, 3.0, 5.0), yaws=(0.0, 1.0, 2.0, 0.5), fly_through=True)
    assert [yawed.evaluate(t).yaw for t in yawed.knot_times] == pytest.approx([0.0, 1.0, 2.0, 0.5], abs=1e-12)
    assert yawed.evaluate(0.0).yaw_rate == pytest.approx(0.0, abs=1e-12)
    h = 1e-5
    for t in (1.0, 4.0, 9.0):
        assert yawed.evaluate(t).yaw_rate == pytest.approx(
            (yawed.evaluate(t + h).yaw - yawed.evaluate(t - h).yaw) / (2 * h), abs=1e-6)


@pytest.mark.parametrize("make, match", [
    (lambda: Circle(yaw=1.0, face_velocity=True), r"^Circle\.face_velocity: "),
    (lambda: Lemniscate(yaw_offset=0.3), r"^Lemniscate\.yaw_offset: applies with face_velocity"),
    (lambda: Helix(face_velocity=True, yaw_offset=math.nan), r"^Helix\.yaw_offset must be finite"),
    (lambda: Waypoints(SQUARE, (1, 1, 1), yaws=(0, 0, 0, 0), face_velocity=True), r"^Waypoints\.face_velocity: "),
    (lambda: Waypoints(((0, 0, 1), (0, 0, 2)), (3.0,), face_velocity=True), r"no segment moves horizontally"),
    (lambda: Waypoints(((0, 0, 1), (0, 0, 2), (0, 0, 3)), (3.0, 3.0), fly_through=True, face_velocity=True),
     r"^Waypoints\.face_velocity: the path's horizontal speed is"),
])
def test_bad_heading_modes_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()
