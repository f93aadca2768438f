"""The terminal cost robust to the ±30 % mass and inertia uncertainty (TerminalCostSettings.uncertainty).

The decrease condition (3.45) is checked here with numpy on vertex models built independently of
the module: the scenario language's own scaling (UncertaintyConfig.apply) at the 2³ corners of the
(mass, inertia, load) factors, times the 8 corners of the acceleration box (4.48).
"""

import itertools
import json
import math

import numpy as np
import pytest

import tiltrotor_drake.control.terminal_cost as tc
from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DiscreteErrorModel, ModelKind, default_weights
from tiltrotor_drake.control.mpc import TerminalWeight
from tiltrotor_drake.control.terminal_cost import (
    TerminalCostProblem,
    TerminalCostSettings,
    build_problem,
    design_key,
    formulate_terminal_cost_program,
    solve_program,
    solve_terminal_cost,
)
from tiltrotor_drake.errors import ConfigError, UsageError
from tiltrotor_drake.experiments.scenarios import UncertaintyConfig, chapter5_scenario
from tiltrotor_drake.model.params import TiltrotorParams

CORNERS = list(itertools.product((0.7, 1.3), repeat=3))  # (mass, inertia, load) of ±30 %
ACCELERATIONS = list(itertools.product((-0.5, 0.5), repeat=3))  # the box (4.48)


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    # Never read or write the developer's cache; the committed package designs are still found.
    monkeypatch.setenv(tc.CACHE_ENV, str(tmp_path / "cache"))


def _decrease(A, B, K, L, Q, R):
    """λ_max of (A+BK)ᵀL(A+BK) − L + Q + KᵀRK, and the spectral radius of A+BK."""
    Acl = A + B @ K
    D = Acl.T @ L @ Acl - L + Q + K.T @ R @ K
    return float(np.linalg.eigvalsh(0.5 * (D + D.T)).max()), float(np.abs(np.linalg.eigvals(Acl)).max())


def _independent_vertices(kind):
    """(A, B) of the 64 vertices, from UncertaintyConfig.apply and the error model at each acceleration corner."""
    out = []
    for mass, inertia, load in CORNERS:
        plant = UncertaintyConfig(mass_scale=mass, inertia_scale=inertia, load_mass_scale=load).apply(TiltrotorParams())
        model = DiscreteErrorModel.build(plant)
        out += [model.model(np.array(a), kind) for a in ACCELERATIONS]
    return out


@pytest.mark.parametrize("kind", list(ModelKind))
def test_the_shipped_robust_design_decreases_on_every_vertex_and_the_nominal_one_does_not(kind):
    robust = solve_terminal_cost(settings=TerminalCostSettings(kind=kind, uncertainty=0.3), write_cache=False)
    assert robust.from_cache is not None and robust.from_cache.parent == tc.PACKAGE_DATA_DIR
    nominal = solve_terminal_cost(settings=TerminalCostSettings(kind=kind), write_cache=False)
    weights = default_weights()
    Q, R = weights.state_weight(kind), weights.input_weight()
    vertices = _independent_vertices(kind)
    assert len(vertices) == 64
    robust_checks = [_decrease(A, B, robust.K, robust.L, Q, R) for A, B in vertices]
    assert max(d for d, _ in robust_checks) < 0
    assert max(rho for _, rho in robust_checks) < 1
    nominal_decrease = [_decrease(A, B, nominal.K, nominal.L, Q, R)[0] for A, B in vertices]
    assert max(nominal_decrease) > 0  # the nominal design is no Lyapunov function of the ±30 % plants
    assert robust.verification.vertex_count == 64
    np.testing.assert_allclose(sorted(robust.verification.decrease_max_eigenvalues),
                               sorted(d for d, _ in robust_checks), rtol=1e-6, atol=1e-9)


def test_the_robust_problem_is_the_product_of_the_two_vertex_sets():
    params, weights = TiltrotorParams(), default_weights()
    problem = build_problem(params, weights, TerminalCostSettings(uncertainty=0.3))
    assert problem.num_vertices == 64 and len(problem.B_vertices) == 64
    rows = {(tuple(a), tuple(s)) for a, s in zip(problem.vertices, problem.parameter_scales)}
    assert rows == {(a, s) for a in ACCELERATIONS for s in CORNERS}
    # the masses scale B: the heavier plant's B differs from the lighter one's
    heavy = problem.B_vertices[int(np.flatnonzero(problem.parameter_scales[:, 0] == 1.3)[0])]
    light = problem.B_vertices[int(np.flatnonzero(problem.parameter_scales[:, 0] == 0.7)[0])]
    assert not np.allclose(heavy, light)
    nominal = build_problem(params, weights, TerminalCostSettings())
    assert nominal.num_vertices == 8 and nominal.B_vertices is None and nominal.parameter_scales is None


def _small_problem(scales):
    """A double integrator (t_s = 0.1 s) with two A vertices and B times each of ``scales``."""
    A0 = np.array([[1.0, 0.1], [0.0, 1.0]])
    B0 = np.array([[0.005], [0.1]])
    As = [A0 + np.array([[0.0, 0.0], [c, 0.0]]) for c in (-0.05, 0.05)]
    pairs = [(A, s * B0) for s in scales for A in As]
    return TerminalCostProblem(tuple(A for A, _ in pairs), pairs[0][1], np.eye(2), np.eye(1), np.ones(2), 1e-6,
                               B_vertices=tuple(B for _, B in pairs))


def test_a_program_with_one_B_per_vertex_is_solved_and_verified_on_each():
    pytest.importorskip("cvxopt")
    robust = _small_problem((0.5, 1.5))
    result = solve_program(formulate_terminal_cost_program(robust))
    checks = [_decrease(A, B, result.K, result.L, robust.Q, robust.R) for A, B in robust.vertex_models()]
    assert max(d for d, _ in checks) < 0 and max(rho for _, rho in checks) < 1
    nominal_problem = _small_problem((1.0,))
    nominal = solve_program(formulate_terminal_cost_program(nominal_problem))
    assert max(_decrease(A, B, nominal.K, nominal.L, robust.Q, robust.R)[0] for A, B in robust.vertex_models()) > 0
    # the single-B API: without B_vertices every vertex has B
    single = TerminalCostProblem(nominal_problem.A_vertices, nominal_problem.B, np.eye(2), np.eye(1), np.ones(2), 1e-6)
    assert all(B is single.B for _, B in single.vertex_models())


@pytest.mark.parametrize("bad", [-0.1, 1.0, 1.5, math.nan, math.inf, "0.3"])
def test_the_uncertainty_must_be_in_zero_one(bad):
    with pytest.raises(ValueError, match="uncertainty must be in"):
        TerminalCostSettings(uncertainty=bad)


@pytest.mark.parametrize("bad", ["-0.1", "1", "nan", "abc"])
def test_the_cli_refuses_a_bad_uncertainty_in_one_line(bad):
    with pytest.raises(UsageError, match=r"--uncertainty: must be a number in \[0, 1\)") as err:
        tc.cli_main(["--uncertainty", bad])
    assert "\n" not in str(err.value)


def test_the_cli_reports_the_vertices_and_the_largest_decrease(capsys):
    assert tc.cli_main(["--uncertainty", "0.3", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["uncertainty"] == 0.3 and summary["vertex_count"] == 64
    assert summary["largest_decrease"] <= 0 and summary["largest_decrease"] == max(summary["decrease_max_eigenvalues"])
    assert summary["margins"]["min"] == -summary["largest_decrease"]
    assert summary["solve_time_s"] > 0


def test_the_cache_key_names_the_uncertainty_only_when_there_is_one():
    params, weights = TiltrotorParams(), default_weights()
    nominal = TerminalCostSettings()
    keys = {u: design_key(params, weights, TerminalCostSettings(uncertainty=u)) for u in (0.0, 0.2, 0.3)}
    assert len(set(keys.values())) == 3
    assert (tc.PACKAGE_DATA_DIR / tc.cache_filename(nominal, keys[0.0])).is_file()  # the shipped key is kept


def test_lmi_robust_flies_the_robust_design_and_the_run_records_it():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.systems.closed_loop import MakeNominalDesign, TerminalCostRecord

    scenario = scenario_from_dict(chapter5_scenario("ni_ssmpc", 0.3).to_dict(), ["controller.terminal_cost=lmi_robust"])
    config = closed_loop_config(scenario)
    assert config.controller.terminal_cost is TerminalWeight.LMI_ROBUST
    design = MakeNominalDesign(config)
    record = TerminalCostRecord(config, design)
    assert record["uncertainty"] == 0.3 and record["vertex_count"] == 64 and record["source"] == "shipped"
    assert record["largest_decrease"] <= 0
    robust = solve_terminal_cost(settings=TerminalCostSettings(uncertainty=0.3), write_cache=False)
    flown = design.mpc_design(ControllerKind.NI_SSMPC, TerminalWeight.LMI_ROBUST)
    np.testing.assert_array_equal(flown.terminal_weight, robust.L)
    np.testing.assert_array_equal(flown.terminal_gain, robust.K)
    nominal = design.mpc_design(ControllerKind.NI_SSMPC, TerminalWeight.LMI)
    assert not np.allclose(nominal.terminal_weight, flown.terminal_weight)
    with pytest.raises(ConfigError, match="terminal_cost"):
        scenario_from_dict(scenario.to_dict(), ["controller.terminal_cost=robust"])


def test_a_nominal_design_with_its_own_weights_keeps_lmi_and_lmi_robust_apart():
    design = NominalDesign.cached(TiltrotorParams())
    record = design.terminal_cost_record(ControllerKind.I_SSMPC)
    assert "uncertainty" not in record and record["source"] == "shipped"
    robust = design.terminal_cost_record(ControllerKind.I_SSMPC, None, 0.3)
    assert robust["uncertainty"] == 0.3 and robust["file"] != record["file"]


@pytest.mark.parametrize("corner", CORNERS)
def test_the_design_scales_the_plant_as_the_scenario_uncertainty_does(corner):
    mass, inertia, load = corner
    scenario = UncertaintyConfig(mass_scale=mass, inertia_scale=inertia, load_mass_scale=load).apply(TiltrotorParams())
    assert tc.scaled_params(TiltrotorParams(), mass, inertia, load) == scenario
    assert corner in {tuple(row) for row in tc.scaling_vertices(0.3)}
