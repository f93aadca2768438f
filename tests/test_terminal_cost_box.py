"""The terminal cost's acceleration box from the trajectory: the box, the shipped design, the scenario field, errors."""

from __future__ import annotations

import pathlib
import warnings

import numpy as np
import pytest

from tiltrotor_drake.control import terminal_cost as tc
from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DEFAULT_ACCELERATION_BOX
from tiltrotor_drake.control.mpc import TerminalWeight
from tiltrotor_drake.errors import ConfigError, DesignError
from tiltrotor_drake.experiments.diagram_config import closed_loop_config, terminal_cost_box
from tiltrotor_drake.experiments.scenarios import load_scenario
from tiltrotor_drake.model.trajectories import evaluate_many

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FAST_EIGHT = ["trajectory.lemniscate.period=12"]
#: The box of the 12 s figure eight (peaks 0.548, 0.822, 0 m/s², +10 % / ≥ 0.05, rounded up to 0.05).
FAST_EIGHT_BOX = ((-0.65, 0.65), (-0.95, 0.95), (-0.05, 0.05))


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    # Never read or write the developer's cache; the committed package designs are still found.
    monkeypatch.setenv(tc.CACHE_ENV, str(tmp_path / "cache"))


def test_reference_box_is_symmetric_with_its_margin_and_rounded_up():
    a = np.array([[0.548, 0.3, 0.0], [-0.2, -0.822, 0.0]])
    assert tc.reference_box(a) == ((-0.65, 0.65), (-0.95, 0.95), (-0.05, 0.05))
    # 10 % above 0.5 m/s² (0.55), the 0.05 m/s² floor below 0.5 m/s² (0.2 -> 0.25), a peak on a step stays there.
    assert tc.reference_box([[0.5, 0.2, 1.0]]) == ((-0.55, 0.55), (-0.25, 0.25), (-1.1, 1.1))
    assert tc.reference_box([[0.45, 0.0, -0.0119]]) == ((-0.5, 0.5), (-0.05, 0.05), (-0.1, 0.1))
    for bad in (np.zeros((0, 3)), [[np.nan, 0.0, 0.0]]):
        with pytest.raises(ValueError, match="finite"):
            tc.reference_box(bad)


def test_design_box_keeps_the_shipped_box_when_it_covers():
    assert tc.design_box(((-0.5, 0.5), (-0.1, 0.1), (-0.05, 0.05))) == DEFAULT_ACCELERATION_BOX
    assert tc.design_box(DEFAULT_ACCELERATION_BOX) == DEFAULT_ACCELERATION_BOX
    assert tc.design_box(FAST_EIGHT_BOX) == FAST_EIGHT_BOX
    assert tc.design_box(((-0.5, 0.55), (-0.5, 0.5), (-0.5, 0.5))) == ((-0.5, 0.55), (-0.5, 0.5), (-0.5, 0.5))
    assert tc.box_covers(DEFAULT_ACCELERATION_BOX, ((0.0, 0.5), (-0.5, 0.0), (0.1, 0.2)))
    assert not tc.box_covers(DEFAULT_ACCELERATION_BOX, ((-0.51, 0.0), (0.0, 0.0), (0.0, 0.0)))
    assert tc.samples_outside(DEFAULT_ACCELERATION_BOX, [[0.1, -0.82, 0.0], [0.6, 0.3, 0.0]]) == [
        ("x", 0.6), ("y", -0.82)]
    assert tc.samples_outside(FAST_EIGHT_BOX, [[0.6, -0.9, 0.0]]) == []


@pytest.mark.parametrize("name", sorted(p.name for p in DIAGRAMS.glob("ch5_*ssmpc*.yaml")))
def test_chapter_5_mpc_runs_use_the_shipped_design(name):
    scenario = load_scenario(DIAGRAMS / name)
    t = np.linspace(0.0, scenario.duration, 5001)
    peak = np.abs(evaluate_many(scenario.trajectory.build(), t).acceleration).max(axis=0)
    assert np.all(peak < 0.02)  # the circle (5.1–5.2): 0.012 m/s², far inside ±0.5
    assert closed_loop_config(scenario).controller.acceleration_box == DEFAULT_ACCELERATION_BOX
    design = NominalDesign.cached(scenario.nominal_params(), scenario.controller.sample_time)
    kind = scenario.controller_kind()
    record = design.terminal_cost_record(kind, DEFAULT_ACCELERATION_BOX)
    assert record["source"] == "shipped" and record["acceleration_box"] == [[-0.5, 0.5]] * 3
    shipped = tc.solve_terminal_cost(settings=design.terminal_settings(kind), write_cache=False)
    assert shipped.from_cache.parent == tc.PACKAGE_DATA_DIR
    np.testing.assert_array_equal(design.mpc_design(kind, TerminalWeight.LMI, DEFAULT_ACCELERATION_BOX).terminal_weight,
                                  shipped.L)
    assert design.mpc_design(kind) is design.mpc_design(kind, TerminalWeight.LMI, DEFAULT_ACCELERATION_BOX)


def test_box_of_a_scenario():
    eight = load_scenario(DIAGRAMS / "figure_eight.yaml")  # 40 s: 0.049, 0.074 m/s²
    assert terminal_cost_box(eight) == DEFAULT_ACCELERATION_BOX
    assert terminal_cost_box(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT)) == FAST_EIGHT_BOX
    assert closed_loop_config(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT)).controller.acceleration_box \
        == FAST_EIGHT_BOX
    assert terminal_cost_box(load_scenario(DIAGRAMS / "ch5_lqr_nominal.yaml")) is None  # no LMI: no box
    assert terminal_cost_box(load_scenario(DIAGRAMS / "figure_eight.yaml", ["controller.terminal_cost=riccati"])) is None


def test_a_given_box_is_used_and_warns_when_the_reference_leaves_it():
    given = "controller.terminal_cost_box=[[-1, 1], [-1, 1], [-0.2, 0.2]]"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        box = terminal_cost_box(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT + [given]))
    assert box == ((-1.0, 1.0), (-1.0, 1.0), (-0.2, 0.2))
    dissertation = "controller.terminal_cost_box=[[-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5]]"
    with pytest.warns(tc.TerminalCostBoxWarning, match=r"ẍ_r reaches -0.548 m/s², ÿ_r reaches -0.822 m/s²"):
        box = terminal_cost_box(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT + [dissertation]))
    assert box == DEFAULT_ACCELERATION_BOX


@pytest.mark.parametrize("value, message", [
    ("[[0.5, -0.5], [-0.5, 0.5], [-0.5, 0.5]]", "lower < upper"),
    ("[[-0.5, 0.5], [-0.5, 0.5]]", "must have 3 entries"),
    ("[[-0.5, .inf], [-0.5, 0.5], [-0.5, 0.5]]", "finite"),
    ("[[-0.5, 0.5, 1.0], [-0.5, 0.5], [-0.5, 0.5]]", "must have 2 entries"),
])
def test_a_bad_box_is_refused_at_load(value, message):
    with pytest.raises(ConfigError, match=rf"controller\.terminal_cost_box.*{message}"):
        load_scenario(DIAGRAMS / "figure_eight.yaml", [f"controller.terminal_cost_box={value}"])


def test_a_box_without_a_solution_is_one_line_at_load(monkeypatch):
    from tiltrotor_drake.control import design as design_module
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram

    def infeasible(*args, **kwargs):
        raise tc.TerminalCostError("terminal-cost SDP not solved by cvxopt: status 'primal infeasible'")

    monkeypatch.setattr(design_module, "solve_terminal_cost", infeasible)
    monkeypatch.setattr(design_module, "_CACHE", {})
    config = closed_loop_config(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT))
    with pytest.raises(DesignError) as err:
        MakeClosedLoopDiagram(config)
    text = str(err.value)
    assert "\n" not in text and text.startswith("controller.terminal_cost_box: the terminal-cost LMI (3.47) has no")
    assert "[[-0.65, 0.65], [-0.95, 0.95], [-0.05, 0.05]] m/s²" in text and "primal infeasible" in text


def test_boxes_are_memoized_apart_and_ignored_without_the_lmi():
    design = NominalDesign.build()
    kind = ControllerKind.I_SSMPC
    a = design.mpc_design(kind, TerminalWeight.RICCATI)
    assert design.mpc_design(kind, TerminalWeight.RICCATI, FAST_EIGHT_BOX) is a  # no LMI: the box plays no part
    s = design.terminal_settings(kind, FAST_EIGHT_BOX)
    assert s.acceleration_box == FAST_EIGHT_BOX and s.kind is kind.model_kind
    assert tc.design_key(design.params, design.weights, s) != tc.design_key(
        design.params, design.weights, design.terminal_settings(kind))


@pytest.mark.slow
def test_a_new_box_is_solved_cached_and_recorded(tmp_path):
    """The 12 s figure eight's box for I-SSMPC: solved once, then loaded from the user cache."""
    kind = ControllerKind.I_SSMPC
    design = NominalDesign.build()
    solved = design.terminal_cost_record(kind, FAST_EIGHT_BOX)
    assert solved["source"] == "solved" and solved["acceleration_box"] == [list(r) for r in FAST_EIGHT_BOX]
    assert pathlib.Path(solved["file"]).parent == tc.cache_dir()
    lmi = design.mpc_design(kind, TerminalWeight.LMI, FAST_EIGHT_BOX)
    result = design.terminal_cost(kind, FAST_EIGHT_BOX)
    assert result.verification.ok and len(result.verification.spectral_radii) == 8
    np.testing.assert_array_equal(lmi.terminal_weight, result.L)
    assert not np.array_equal(lmi.terminal_weight, design.mpc_design(kind).terminal_weight)
    again = NominalDesign.build().terminal_cost_record(kind, FAST_EIGHT_BOX)
    assert again["source"] == "cache" and pathlib.Path(again["file"]).parent == tc.cache_dir()
    assert again["solve_time_s"] == solved["solve_time_s"]
    # The scenario's controller flies that design, and the loop records it.
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram

    loop = MakeClosedLoopDiagram(closed_loop_config(load_scenario(DIAGRAMS / "figure_eight.yaml", FAST_EIGHT)))
    np.testing.assert_array_equal(loop.controller.mpc.design.terminal_weight, result.L)
    assert loop.terminal_cost["source"] == "cache" and loop.terminal_cost["acceleration_box"] == solved["acceleration_box"]


def test_the_closed_loop_records_its_terminal_cost():
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram

    loop = MakeClosedLoopDiagram(closed_loop_config(load_scenario(DIAGRAMS / "figure_eight.yaml")))
    assert loop.terminal_cost["acceleration_box"] == [[-0.5, 0.5]] * 3 and loop.terminal_cost["source"] == "shipped"
    assert loop.terminal_cost["solve_time_s"] > 0 and pathlib.Path(loop.terminal_cost["file"]).is_file()
    lqr = MakeClosedLoopDiagram(closed_loop_config(load_scenario(DIAGRAMS / "figure_eight.yaml",
                                                                 ["controller.kind=lqr"])))
    assert lqr.terminal_cost is None
