"""The error model along the full-state reference, the weights by group and actuator capability, and the
design choices that follow them (the terminal cost's reference, the vehicle's thrust and torque, the initial
heading)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import (
    INPUT_WEIGHT_GROUPS,
    SAMPLE_TIME,
    STATE_WEIGHT_GROUPS,
    AffineErrorModel,
    DiscreteErrorModel,
    ModelKind,
    Weights,
    box_vertices,
    default_weights,
    output_matrix,
    reference_linearization,
)
from tiltrotor_drake.control.terminal_cost import TerminalCostSettings, design_key
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.reference_grid import full_state_reference
from tiltrotor_drake.model.trajectories import TrajectorySample

BOX = ((-0.65, 0.65), (-0.95, 0.95), (-0.05, 0.05))
PARAMS = TiltrotorParams()


class _Constant:
    """From rest at the origin with constant acceleration (the test's own trajectory)."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)

    def evaluate(self, t):
        return TrajectorySample(0.5 * self.a * t * t, self.a * t, self.a.copy(), 0.0)


def _point(a):
    row = full_state_reference(_Constant(a), [0.0], PARAMS)[0]
    return row[:20], row[20:]


def _finite_difference_A(x, u, h=1e-6):
    A = np.zeros((20, 20))
    for i in range(20):
        e = np.zeros(20)
        e[i] = h
        A[:, i] = (dynamics.state_derivative(x + e, u, PARAMS) - dynamics.state_derivative(x - e, u, PARAMS)) / (2 * h)
    return A


@pytest.fixture(scope="module")
def full_state_model():
    return AffineErrorModel.build(PARAMS, reference="full_state", box=BOX)


@pytest.fixture(scope="module")
def dissertation_model():
    return AffineErrorModel.build(PARAMS)


@pytest.mark.parametrize("a", [(0.6, 0.0, 0.0), (0.0, -0.9, 0.0), (0.4, 0.5, 0.05)])
def test_the_full_state_point_holds_the_acceleration_and_its_jacobian_matches_finite_differences(a):
    x, u = _point(a)
    xdot = dynamics.state_derivative(x, u, PARAMS)
    np.testing.assert_allclose(xdot[10:13], a, atol=1e-8)  # the vehicle accelerates with the reference
    np.testing.assert_allclose(xdot[13:20], 0.0, atol=1e-8)  # and holds its angles
    A, _ = reference_linearization(PARAMS, a, reference="full_state")
    np.testing.assert_allclose(A, _finite_difference_A(x, u), rtol=1e-5, atol=1e-5)


def test_both_references_are_the_hover_jacobian_at_rest(full_state_model, dissertation_model):
    np.testing.assert_allclose(full_state_model.A0, dissertation_model.A0, atol=1e-10)
    np.testing.assert_allclose(full_state_model.B, dissertation_model.B, atol=1e-12)
    assert dissertation_model.fit_residual == 0.0 and dissertation_model.vertex_A is None


def test_the_fitted_basis_is_closer_to_the_full_state_jacobian_than_the_dissertation_basis(
        full_state_model, dissertation_model):
    rng = np.random.default_rng(3)
    for _ in range(3):
        a = rng.uniform([lo for lo, _ in BOX], [hi for _, hi in BOX])
        exact = _finite_difference_A(*_point(a))
        fitted = np.abs(full_state_model.A(a) - exact).max()
        printed = np.abs(dissertation_model.A(a) - exact).max()
        assert fitted < 0.5 * printed, (a, fitted, printed)
        assert fitted <= full_state_model.fit_residual * 1.5 + 1e-6


def test_the_vertices_are_the_exact_linearizations_at_the_box_corners():
    model = DiscreteErrorModel.build(PARAMS, reference="full_state", box=BOX)
    A_list, B = model.vertices(BOX, ModelKind.NONINCREMENTAL)
    C = output_matrix()
    for a, Az in zip(box_vertices(BOX), A_list):
        Aa = np.zeros((24, 24))
        Aa[:20, :20] = _finite_difference_A(*_point(a))
        Aa[20:, :20] = C
        np.testing.assert_allclose(Az, np.eye(24) + SAMPLE_TIME * Aa, atol=1e-6)
    np.testing.assert_allclose(B[:20], SAMPLE_TIME * model.affine.B)
    with pytest.raises(ValueError, match="fitted over"):
        model.vertices(((-0.5, 0.5),) * 3)


def test_each_vertex_has_its_own_input_matrix_along_the_full_state_only():
    fs = DiscreteErrorModel.build(PARAMS, reference="full_state", box=BOX)
    _, Bs = fs.vertex_models(BOX)
    spread = max(np.abs(B - Bs[0]).max() for B in Bs)
    assert spread > 1e-4  # the rotors tilt with the lateral acceleration
    _, Bd = DiscreteErrorModel.build(PARAMS).vertex_models(BOX)
    assert all(np.array_equal(B, Bd[0]) for B in Bd)


def test_the_hover_lqr_is_stable_at_every_exact_full_state_vertex():
    """A physical property of the vertex models the LMI is imposed on (the fitted basis fails it)."""
    from tiltrotor_drake.control.lqr import discrete_lqr

    model = DiscreteErrorModel.build(PARAMS, reference="full_state", box=BOX)
    w = default_weights(PARAMS)
    A0, B0 = model.model(np.zeros(3))
    K, _ = discrete_lqr(A0, B0, w.state_weight(), w.input_weight())
    A_list, Bs = model.vertex_models(BOX)
    for A, B in zip(A_list, Bs):
        assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0


# ----------------------------------------------------------------------------- weights
def test_weights_scale_by_group():
    w = default_weights(PARAMS)
    groups = {"position": 4.0, "load": 0.25, "thrust": 9.0}
    s = w.scaled(groups)
    rho = np.ones(24)
    lam = np.ones(4)
    rho[[0, 1, 2]], rho[[8, 9]], lam[[0, 1]] = 4.0, 0.25, 9.0
    np.testing.assert_allclose(np.diag(s.sigma_rho), rho * np.diag(w.sigma_rho))
    np.testing.assert_allclose(np.diag(s.sigma_lambda), lam * np.diag(w.sigma_lambda))
    full = Weights(np.eye(24) + 0.1 * np.ones((24, 24)), np.eye(4))
    scaled = full.scaled({"position": 4.0})
    assert scaled.sigma_rho[0, 3] == pytest.approx(2.0 * 0.1)  # rows and columns by √4
    assert scaled.sigma_rho[0, 1] == pytest.approx(4.0 * 0.1)
    np.testing.assert_array_equal(w.scaled({}).sigma_rho, w.sigma_rho)
    covered = sorted(i for g in STATE_WEIGHT_GROUPS.values() for i in g)
    assert covered == list(range(24)) and sorted(i for g in INPUT_WEIGHT_GROUPS.values() for i in g) == [0, 1, 2, 3]


@pytest.mark.parametrize("groups, message", [({"speed": 2.0}, "unknown weight group 'speed'"),
                                             ({"position": 0.0}, "positive and finite"),
                                             ({"torque": math.nan}, "positive and finite")])
def test_bad_weight_groups_are_refused(groups, message):
    with pytest.raises(ValueError, match=message):
        default_weights(PARAMS).scaled(groups)


def test_the_input_weights_follow_the_vehicles_actuator_capability():
    strong = PARAMS.replace(thrust_max=25.5, torque_max=3.0)
    eq = hover_equilibrium(strong)
    lam = np.diag(default_weights(strong).sigma_lambda)
    np.testing.assert_allclose(lam, [1 / (25.5 - eq.f_r) ** 2, 1 / (25.5 - eq.f_l) ** 2, 1 / 9.0, 1 / 9.0])
    assert PARAMS.thrust_max == 17.0 and PARAMS.torque_max == 2.0  # (4.43)
    with pytest.raises(ValueError, match="cannot hover"):
        Weights.dissertation(eq, thrust_max=eq.f_r)
    with pytest.raises(ValueError, match="thrust_max must be positive"):
        PARAMS.replace(thrust_max=-1.0)


# ----------------------------------------------------------------------------- the nominal design
def test_the_terminal_cost_reference_is_its_own_choice():
    d = NominalDesign.build(PARAMS, reference="full_state")
    assert d.terminal_settings(ControllerKind.I_SSMPC).reference == "dissertation"
    d2 = NominalDesign.build(PARAMS, reference="full_state", terminal_reference="full_state")
    s1, s2 = d.terminal_settings(ControllerKind.I_SSMPC, BOX), d2.terminal_settings(ControllerKind.I_SSMPC, BOX)
    assert s2.reference == "full_state"
    assert design_key(PARAMS, d.weights, s1) != design_key(PARAMS, d.weights, s2)
    with pytest.raises(ValueError, match="reference must be one of"):
        NominalDesign.build(PARAMS, terminal_reference="hover")
    with pytest.raises(ValueError, match="reference"):
        TerminalCostSettings(reference="hover")


def test_the_prediction_model_is_fitted_over_the_mpcs_own_box():
    d = NominalDesign.build(PARAMS, reference="full_state")
    m = d.prediction_model(BOX)
    assert m.affine.box == BOX and m is d.prediction_model(BOX)  # memoized
    assert d.prediction_model(None) is d.error_model
    printed = NominalDesign.build(PARAMS)
    assert printed.prediction_model(BOX) is printed.error_model  # exact for any box


def test_a_scenarios_vehicle_capability_reaches_the_weights_and_the_terminal_reference_its_settings():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.systems.closed_loop import MakeNominalDesign

    scenario = scenario_from_dict({"vehicle": {"m1": 2.0, "thrust_max": 30.0, "torque_max": 2.5},
                                   "controller": {"kind": "lqr", "terminal_cost_reference": "full_state"}})
    config = closed_loop_config(scenario)
    assert config.controller.terminal_cost_reference == "full_state"
    design = MakeNominalDesign(config)
    eq = hover_equilibrium(PARAMS.replace(m1=2.0))
    np.testing.assert_allclose(np.diag(design.weights.sigma_lambda),
                               [1 / (30.0 - eq.f_r) ** 2, 1 / (30.0 - eq.f_l) ** 2, 1 / 6.25, 1 / 6.25])
    assert design.terminal_reference == "full_state"


def test_the_initial_heading_reaches_the_builder():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.systems.closed_loop import InitialState

    scenario = scenario_from_dict({"initial": {"position": [1.0, 2.0, 3.0], "at_equilibrium": True, "yaw": 2.5,
                                               "yaw_rate": -0.3, "velocity": [0.1, 0.0, 0.0]},
                                   "vehicle": {"m4": 0.2}})
    config = closed_loop_config(scenario)
    assert config.initial.state is None and config.initial.yaw == 2.5 and config.initial.yaw_rate == -0.3
    eq = hover_equilibrium(PARAMS.replace(m4=0.2))
    x0 = InitialState(config.initial, eq)
    expected = eq.state((1.0, 2.0, 3.0))
    expected[5], expected[15], expected[10] = 2.5, -0.3, 0.1
    np.testing.assert_array_equal(x0, expected)


def test_the_envelope_starts_from_the_scenarios_own_vehicle():
    from tiltrotor_drake.experiments import envelope
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import apply_overrides, scenario_from_dict
    from tiltrotor_drake.systems.closed_loop import InitialState

    heavy = PARAMS.replace(m1=2.5, m4=0.176)
    eq = hover_equilibrium(heavy)
    case = envelope.envelope_cases(0.1)[6]  # a hover start off the reference
    scenario = scenario_from_dict(apply_overrides(case["scenario"], ["vehicle.m1=2.5", "vehicle.m4=0.176"]))
    config = closed_loop_config(scenario)
    x0 = InitialState(config.initial, eq)
    assert x0[4] == pytest.approx(eq.theta, abs=1e-15) and x0[9] == pytest.approx(eq.gamma_2, abs=1e-15)
    assert abs(eq.theta - hover_equilibrium(PARAMS).theta) > 1e-5  # the heavy vehicle hovers differently


def test_the_mpcs_horizon_off_the_grid_follows_the_full_state_reference():
    """Off the sample grid (a live heading offset, or no grid) the horizon is the full-state reference too: the
    per-call path equals the grid's rows at grid times, and full_state_reference at t + i·t_s elsewhere."""
    from tiltrotor_drake.control import mpc
    from tiltrotor_drake.model.reference_grid import ReferenceGrid
    from tiltrotor_drake.model.trajectories import Lemniscate
    from tiltrotor_drake.systems.mpc_controller import MpcController

    ts = SAMPLE_TIME
    trajectory = Lemniscate(a=2.0, b=1.5, period=12.0, z=2.0, face_velocity=True)
    design = NominalDesign.build(PARAMS)
    controller = mpc.make_mpc(design.mpc_design(mpc.ControllerKind.NI_SSMPC, mpc.TerminalWeight.STAGE),
                              mpc.NonIncrementalMpcSettings(prediction_horizon=4, control_horizon=2, sample_time=ts))
    eq = design.equilibrium
    grid = ReferenceGrid(trajectory, PARAMS, eq, ts, chunk=16, reference="full_state")
    on_grid = MpcController(controller, reference_grid=grid)
    assert on_grid._reference == "full_state"
    per_call = MpcController(controller, trajectory=trajectory, equilibrium=eq, reference="full_state")
    printed = MpcController(controller, trajectory=trajectory, equilibrium=eq)
    z20, z3 = np.zeros(20), np.zeros(3)
    for k in (5, 6, 40):
        states, accs = per_call._horizon_reference(k * ts, z20, z3)
        grid_states, grid_accs = grid.horizon(k, controller.N)
        np.testing.assert_allclose(states, grid_states, atol=1e-9)
        np.testing.assert_allclose(accs, grid_accs, atol=1e-12)
    t = 7.5 * ts
    states, _ = on_grid._horizon_reference(t, z20, z3)
    expected = full_state_reference(trajectory, t + ts * np.arange(1, controller.N + 1), PARAMS, eq)[:, :20]
    np.testing.assert_allclose(states, expected, atol=1e-12)
    dissertation_states, _ = printed._horizon_reference(t, z20, z3)
    assert np.abs(states[:, 3] - dissertation_states[:, 3]).max() > 1e-3  # the full state rolls into the turn
    with pytest.raises(ValueError, match="reference must be one of"):
        MpcController(controller, trajectory=trajectory, reference="hover")
