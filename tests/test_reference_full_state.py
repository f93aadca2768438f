"""The full-state reference: the static balance of the model along the trajectory, its rates, and the switch.

``full_state`` solves φ_r, θ_r, α_r, α_l, γ₁, γ₂ and u_r from B(q)·u = M(q)·q̈ + C(q, q̇)·q̇ + μ·q̇ + G(q)
with x, y, z, ψ and their derivatives from the trajectory; ``dissertation`` is (2.60–2.61).
"""

from __future__ import annotations

import glob
import pathlib

import numpy as np
import pytest

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model import trajectories as traj
from tiltrotor_drake.model.equilibrium import (
    REFERENCE_KINDS,
    TABLE_2,
    hover_equilibrium,
    reference_input,
    reference_state,
    validate_reference_kind,
)
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.reference_grid import (
    REFERENCE_ACCELERATION,
    REFERENCE_INPUT,
    REFERENCE_STATE,
    ReferenceGrid,
    full_state_reference,
)
from tiltrotor_drake.systems.reference import ReferenceSource, reference_vector

PARAMS = TiltrotorParams()
ANGLES = [3, 4, 6, 7, 8, 9]  # φ, θ, α_r, α_l, γ₁, γ₂ in q
DIAGRAMS = pathlib.Path(__file__).parent.parent / "diagrams"


class ConstantAcceleration:
    """p(t) = p0 + v0·t + a·t²/2 at a constant heading ``yaw`` (an evaluate-only trajectory)."""

    def __init__(self, acceleration, velocity=(0.0, 0.0, 0.0), yaw=0.0, yaw_rate=0.0):
        self.a, self.v0 = np.asarray(acceleration, float), np.asarray(velocity, float)
        self.yaw, self.yaw_rate = yaw, yaw_rate

    def evaluate(self, t):
        return traj.TrajectorySample(np.array([0.0, 0.0, 2.0]) + self.v0 * t + 0.5 * self.a * t * t,
                                     self.v0 + self.a * t, self.a.copy(), self.yaw + self.yaw_rate * t,
                                     self.yaw_rate, 0.0)


def _balance_residual(row, acceleration, yaw_acceleration=0.0):
    """max |B·u − M·q̈ − C·q̇ − μ·q̇ − G| of a reference row, q̈ = the trajectory's on x, y, z, ψ."""
    q, qd, u = row[0:10], row[10:20], row[20:24]
    qdd = np.zeros(dynamics.NQ)
    qdd[0:3] = acceleration
    qdd[5] = yaw_acceleration
    terms = dynamics.model_terms(q, qd, PARAMS)
    return float(np.max(np.abs(terms.B @ u - (terms.M @ qdd + terms.Cqd + np.asarray(PARAMS.friction) * qd
                                               + terms.G))))


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_full_state_at_hover_is_the_equilibrium_of_table_2(yaw):
    eq = hover_equilibrium(PARAMS)
    rows = full_state_reference(traj.Hover((1.0, -2.0, 1.5), yaw), [0.0, 3.0, 40.0], PARAMS, eq)
    for row in rows:
        np.testing.assert_allclose(row[REFERENCE_STATE], eq.state((1.0, -2.0, 1.5)) + np.eye(20)[5] * yaw,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(row[20:24], eq.u, rtol=0, atol=1e-10)
    # the printed Table 2, to the tolerances of the equilibrium's own test
    for key, index in {"phi": 3, "theta": 4, "alpha_r": 6, "alpha_l": 7, "gamma_1": 8, "gamma_2": 9}.items():
        assert rows[0, index] == pytest.approx(TABLE_2[key], rel=5e-3), key
    assert rows[0, 20] == pytest.approx(TABLE_2["f_r"], rel=2e-3)
    assert rows[0, 21] == pytest.approx(TABLE_2["f_l"], rel=2e-3)


@pytest.mark.parametrize("acceleration, velocity, yaw", [
    ((0.8, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0),
    ((0.5, -0.3, 0.2), (0.4, 0.1, 0.0), 1.1),
    ((-1.5, 1.0, -0.5), (1.0, -2.0, 0.3), -2.0),
])
def test_constant_acceleration_reference_is_a_static_balance_of_the_model(acceleration, velocity, yaw):
    trajectory = ConstantAcceleration(acceleration, velocity, yaw)
    times = [0.5, 1.0, 2.5]
    rows = full_state_reference(trajectory, times, PARAMS)
    for row, t in zip(rows, times, strict=True):
        assert _balance_residual(row, acceleration) < 1e-9
        # a constant acceleration and heading: the angles hold, their rates vanish
        np.testing.assert_allclose(row[10 + np.array(ANGLES)], 0.0, atol=1e-7)
        np.testing.assert_array_equal(row[0:3], trajectory.evaluate(t).position)
        np.testing.assert_array_equal(row[10:13], trajectory.evaluate(t).velocity)
    np.testing.assert_allclose(rows[0, ANGLES], rows[-1, ANGLES], atol=1e-10)
    # the vehicle tilts into the acceleration: the collective thrust carries (m·(a + g)) in the world frame
    thrust = rows[0, 20] + rows[0, 21]
    need = PARAMS.total_mass * np.linalg.norm(np.asarray(acceleration) + [0.0, 0.0, PARAMS.gravity])
    assert thrust == pytest.approx(need / np.cos(PARAMS.beta), rel=0.02)
    assert abs(rows[0, 3]) + abs(rows[0, 4]) > 0.02  # not the hover angles of (2.60)


def test_full_state_rates_are_the_derivatives_of_the_angles_along_the_trajectory():
    trajectory = traj.Lemniscate(2.0, 1.5, 12.0, (0.0, 0.0), 2.0, 0.3)
    h = 1e-3
    t = np.linspace(0.5, 11.5, 23)
    rows = full_state_reference(trajectory, t, PARAMS)
    up, down = full_state_reference(trajectory, t + h, PARAMS), full_state_reference(trajectory, t - h, PARAMS)
    finite = (up[:, ANGLES] - down[:, ANGLES]) / (2 * h)
    np.testing.assert_allclose(rows[:, 10 + np.array(ANGLES)], finite, rtol=0, atol=1e-6)
    assert np.max(np.abs(finite[:, 0:2])) > 0.02  # the tilts move (this is not a vacuous check)
    for row, s in zip(rows, [trajectory.evaluate(x) for x in t], strict=True):
        np.testing.assert_array_equal(row[0:3], s.position)
        assert row[5] == s.yaw and row[15] == s.yaw_rate
        np.testing.assert_array_equal(row[10:13], s.velocity)


def test_full_state_on_a_yaw_spin_follows_the_heading():
    """A hover that spins at 1 rad/s: the balance holds with the centrifugal terms of the spin."""
    rows = full_state_reference(ConstantAcceleration((0.0, 0.0, 0.0), yaw_rate=1.0), [1.0, 2.0], PARAMS)
    for row in rows:
        assert _balance_residual(row, (0.0, 0.0, 0.0)) < 1e-9


def test_dissertation_rows_are_the_2_60_reference():
    eq = hover_equilibrium(PARAMS)
    trajectory = traj.Lemniscate(2.0, 1.5, 12.0, (0.0, 0.0), 2.0, 0.3)
    rng = np.random.default_rng(5)
    for t in rng.uniform(0.0, 30.0, 20):
        sample = trajectory.evaluate(t)
        vector = reference_vector(trajectory, t, PARAMS, eq, reference="dissertation")
        np.testing.assert_array_equal(vector[REFERENCE_STATE], reference_state(sample, eq))
        np.testing.assert_array_equal(vector[REFERENCE_INPUT], reference_input(sample, eq, PARAMS))
        np.testing.assert_array_equal(vector, reference_vector(trajectory, t, PARAMS, eq))  # the default


def test_grid_and_source_give_one_full_state_reference():
    """Grid rows (any chunking), the source off the grid and reference_vector: the same numbers."""
    eq = hover_equilibrium(PARAMS)
    trajectory = traj.Helix(1.5, 8.0, (0.0, 0.0), 1.0, 0.05, True)
    ts = 0.012
    a = ReferenceGrid(trajectory, PARAMS, eq, ts, chunk=7, reference="full_state")
    b = ReferenceGrid(trajectory, PARAMS, eq, ts, chunk=256, reference="full_state")
    rows = np.array([a.row(k).copy() for k in range(40)])
    np.testing.assert_array_equal(rows, b.rows(0, 40))
    source = ReferenceSource(trajectory, PARAMS, eq, reference="full_state")
    context = source.CreateDefaultContext()
    for k in (0, 13, 39):
        context.SetTime(k * ts)
        vector = source.get_reference_output_port().Eval(context)
        np.testing.assert_allclose(vector, rows[k], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(vector, reference_vector(trajectory, k * ts, PARAMS, eq, "full_state"))
        np.testing.assert_array_equal(source.GetOutputPort("reference_state").Eval(context), vector[0:20])
        np.testing.assert_array_equal(source.GetOutputPort("reference_input").Eval(context), vector[20:24])
        np.testing.assert_array_equal(vector[REFERENCE_ACCELERATION], trajectory.evaluate(k * ts).acceleration)
    dissertation = ReferenceGrid(trajectory, PARAMS, eq, ts).rows(0, 40)
    assert np.max(np.abs(dissertation[:, 3:5] - rows[:, 3:5])) > 1e-3  # the two references differ


def test_reference_kind_is_validated_everywhere():
    assert validate_reference_kind("full_state") == "full_state"
    with pytest.raises(ValueError, match="reference must be one of"):
        validate_reference_kind("hover")
    with pytest.raises(ValueError, match="reference must be one of"):
        ReferenceGrid(traj.Circle(), PARAMS, hover_equilibrium(PARAMS), 0.012, reference="fullstate")
    with pytest.raises(ValueError, match="reference must be one of"):
        ReferenceSource(traj.Circle(), PARAMS, reference="Dissertation")
    assert set(REFERENCE_KINDS) == {"full_state", "dissertation"}


def test_scenario_reference_field():
    base = chapter5_scenario().to_dict()
    assert base["trajectory"]["reference"] == "dissertation"  # the Chapter 5 protocol keeps (2.60)
    base["trajectory"] = {"lemniscate": {"period": 12.0}}
    assert scenario_from_dict(base).trajectory.reference == "full_state"  # the default elsewhere
    assert scenario_from_dict(base).trajectory.selected()[0] == "lemniscate"
    base["trajectory"]["reference"] = "nope"
    with pytest.raises(ConfigError, match="reference"):
        scenario_from_dict(base)


def test_every_chapter5_yaml_sets_the_dissertation_reference():
    files = sorted(glob.glob(str(DIAGRAMS / "ch5_*.yaml")))
    assert len(files) >= 13
    for path in files:
        assert load_scenario(path).trajectory.reference == "dissertation", path


def test_an_uncached_full_state_kernel_is_announced_once(monkeypatch, capsys):
    """A fresh install compiles the full-state reference kernel (about half a minute): one line says so, once."""
    from tiltrotor_drake.model import kernel, reference_grid

    monkeypatch.setattr(reference_grid, "_announced", False)
    monkeypatch.setattr(kernel, "has_cache_index", lambda dispatcher: False)
    assert reference_grid._announce_full_state_compile() and not reference_grid._announce_full_state_compile()
    assert capsys.readouterr().err.count(reference_grid.FULL_STATE_COMPILE_MESSAGE) == 1
    monkeypatch.setattr(reference_grid, "_announced", False)
    monkeypatch.setattr(kernel, "has_cache_index", lambda dispatcher: True)
    assert not reference_grid._announce_full_state_compile()
